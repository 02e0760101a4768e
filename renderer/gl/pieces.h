// A frame's GL work drawn in pieces that can stop: RenderParams::cancelled is polled between
// them, so an abandoned or over-long frame frees its render thread. Depends on: renderer/gl/api.
#pragma once
#include <cstddef>
#include <functional>

#include "renderer/core/image.h"
#include "renderer/gl/api.h"

namespace ivie::gl {

// A frame's first piece holds about this many samples (fragments or ray steps): a third of a
// second of llvmpipe's costliest shader (the lit two-channel sample model, ~1.3e7 fragments/s
// on 2 cores), well under a millisecond on a GPU. A frame of fewer samples is one draw.
inline constexpr double kFirstPieceSamples = 1 << 22;
// Each later piece is sized from the time the one before it took, to take about this long: a
// frame stops within about this of being cancelled, and a flush between pieces (llvmpipe writes
// its tiles back) costs a few percent of it.
inline constexpr double kPieceMs = 100;

// Draws items [0, n), about `samples` samples in all, as consecutive runs, each a multiple of
// `granule` items (but the last), by draw(first, count), in order: a blend that depends on the
// order stays the same. After each run is flushed the run before it is waited for (one run keeps
// the device busy while the CPU asks), its time sizes the next, and `cancelled` is asked; true
// stops it. Returns false when it stopped before the last run (the frame is then incomplete and
// is discarded). An empty `cancelled` draws everything as one run.
bool draw_in_pieces(const Api& gl, std::size_t n, double samples, std::size_t granule,
                    const std::function<bool()>& cancelled,
                    const std::function<void(std::size_t first, std::size_t count)>& draw);

// The end of a frame drawn in pieces: waits for the device, then reads a whole frame (`whole`)
// back into `image` and returns the readback's milliseconds; a frame cut short reads nothing
// and gets a blank image of its size, which the caller discards (0 ms). Binds the default
// framebuffer after.
double end_frame(const Api& gl, bool whole, int width, int height, Image& image,
                 const char* where);

}  // namespace ivie::gl
