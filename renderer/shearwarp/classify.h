// Classification tables over a field's value range, as the contract orders it (point map, colour
// map, iso band): what the CPU shear-warp and the GL ray caster look samples up in.
// Depends on: renderer/core (render params), renderer/shearwarp/skip.h (Quantizer).
#pragma once
#include <cstdint>
#include <vector>

#include "renderer/core/render.h"
#include "renderer/shearwarp/skip.h"

namespace ivie::shearwarp {

// The classification of one frame: colour and opacity per table index.
struct Table {
  std::vector<float> rgba;            // n x (r, g, b, opacity per unit distance, clamped to [0, 1])
  std::vector<float> mapped;          // point-mapped value per index (mip)
  std::vector<std::uint8_t> visible;  // opacity > 0
};

// The table of `p` for values quantised by `q` (boundary mode's factor is not in it: it needs
// the gradient at the sample).
Table make_table(const Field& field, const RenderParams& p, const Quantizer& q);

}  // namespace ivie::shearwarp
