// Internal: the region kernels behind Operator::apply (separable passes, 6-neighbour stencils,
// convolution, median, diffusion). Every kernel reads `in` with replicate borders at the
// volume's faces and writes `dst` dense over `out`. Depends on: renderer/filters (ops).
#pragma once
#include <span>

#include "renderer/filters/ops.h"

namespace ivie::filters::detail {

enum class Reduce { sum, max, min };

// Copies `out` (inside in.region) into dst.
void copy_region(const BlockView& in, const Region& out, float* dst);
// Three 1-D passes (x, y, z); kernels[a] has odd length 2r+1. sum: weighted sum; max/min:
// the extreme over the window (weights ignored).
void separable(const BlockView& in, const Dims& dims, const Region& out, float* dst,
               const std::array<std::vector<float>, 3>& kernels, Reduce reduce);
// 6-neighbour discrete Laplacian in voxel units; `sharpen` gives g - lap(g) instead.
void laplacian(const BlockView& in, const Dims& dims, const Region& out, float* dst, bool sharpen);
// |grad g| by central differences in physical units; threshold >= 0 keeps g where |grad g| >
// threshold (0 elsewhere) instead of writing the magnitude.
void gradient(const BlockView& in, const Dims& dims, const Spacing& spacing, const Region& out,
              float* dst, double threshold = -1);
// Correlation with a size^3 mask (x fastest).
void correlate(const BlockView& in, const Dims& dims, const Region& out, float* dst,
               std::span<const float> mask, int size);
// Median over a size^3 window.
void median(const BlockView& in, const Dims& dims, const Region& out, float* dst, int size);
// Perona-Malik diffusion; exact on `out` when in.region holds out grown by `iterations`.
void diffusion(const BlockView& in, const Dims& dims, const Region& out, float* dst, double kappa,
               int iterations, double step);

}  // namespace ivie::filters::detail
