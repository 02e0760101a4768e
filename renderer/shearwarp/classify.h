// The classification of the plain (one-channel, unshaded, unclipped) shear-warp loops: the sample
// model's table (sample::make_tables, so its interval is the colour map's active range, not the
// data's) in the form the loops read, with the quantiser that indexes it.
// Depends on: renderer/sample (tables), renderer/shearwarp/skip.h (Quantizer).
#pragma once
#include <cstdint>
#include <vector>

#include "renderer/core/render.h"
#include "renderer/shearwarp/skip.h"

namespace ivie::shearwarp {

// The classification of one frame: colour and opacity per table index.
struct Table {
  Quantizer q;                        // raw value -> index (clamped at both ends)
  std::vector<float> rgba;            // n x (r, g, b, opacity per unit distance, clamped to [0, 1])
  std::vector<float> mapped;          // point-mapped value per index (mip; empty: identity)
  std::vector<std::uint8_t> visible;  // opacity > 0
};

// The table of `p` (its colormap, point map and mode) for `field`, n entries.
Table make_table(const Field& field, const RenderParams& p, int n);

// Per index of `skip` (a quantiser over the field's range, which the block ranges use), whether
// a raw value rounding to it can be visible under `table`: blocks are skipped on this.
std::vector<std::uint8_t> visible_per_index(const Table& table, const Quantizer& skip);

}  // namespace ivie::shearwarp
