// A frame's GL work drawn in pieces that can stop: RenderParams::cancelled is polled between
// them, so an abandoned or over-long frame frees its render thread. Depends on: renderer/gl/api.
#pragma once
#include <cstddef>
#include <functional>

#include "renderer/gl/api.h"

namespace ivie::gl {

// About how many fragment (or ray) samples one piece holds: on llvmpipe (2 cores) tens of
// milliseconds, so a frame stops within about one piece of being cancelled; a GPU draws one in
// well under a millisecond, and a frame of fewer samples is a single piece (no flush added).
inline constexpr double kPieceSamples = 1 << 25;

// How many pieces `samples` of work are cut into: about kPieceSamples each, at least one, and at
// most `items` (a piece holds at least one item).
int piece_count(double samples, std::size_t items);

// Draws items [0, n) as `pieces` consecutive runs, each a multiple of `granule` items (but the
// last), by draw(first, count), in order: a blend that depends on the order stays the same.
// After each run is flushed the run before it is waited for (one run keeps the device busy
// while the CPU asks), then `cancelled` is asked; true stops it. Returns false when it stopped
// before the last run (the frame is then incomplete and is discarded). An empty `cancelled`
// draws everything as one run.
bool draw_in_pieces(const Api& gl, std::size_t n, int pieces, std::size_t granule,
                    const std::function<bool()>& cancelled,
                    const std::function<void(std::size_t first, std::size_t count)>& draw);

}  // namespace ivie::gl
