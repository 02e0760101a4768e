// The operators on float32 working data over regions of a volume (the whole volume, a slab of
// slices, a brick): one implementation shared by the volume-, slice- and point-based
// integrations. Border handling everywhere: nearest (replicate) at the volume's faces.
// Depends on: renderer/filters (chain), renderer/volume (Dims, Spacing).
#pragma once
#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "renderer/filters/chain.h"
#include "renderer/volume/volume.h"

namespace ivie::filters {

using Index3 = std::array<std::int64_t, 3>;

// A box of voxels, [lo, hi) per axis, in the coordinates of the whole volume.
struct Region {
  Index3 lo{0, 0, 0};
  Index3 hi{0, 0, 0};
  std::int64_t extent(int axis) const { return hi[axis] - lo[axis]; }
  std::int64_t count() const { return extent(0) * extent(1) * extent(2); }
  bool contains(const Region& r) const;
  bool operator==(const Region&) const = default;
};

// The whole volume as a region.
Region whole_region(const Dims& dims);
// `r` grown by `halo` voxels per axis, clipped to the volume.
Region grow(const Region& r, const Index3& halo, const Dims& dims);

// Read-only dense samples over `region` (x fastest within the region).
struct BlockView {
  const float* data = nullptr;
  Region region;
};

// Statistics a point operation takes from its whole input: gamma's range, equalize's CDF.
struct PointStats {
  double lo = 0, hi = 0;
  std::vector<double> cdf;  // equalize: CDF at the bins' edges (bins + 1 values, from 0 to 1)
};

// A validated stage bound to the geometry of its input (and, for the operators that need them,
// statistics of the whole input). Evaluation dispatches once per call, never per voxel.
class Operator {
 public:
  // `index` is the stage's place in the chain: errors found here (a physical sigma that is
  // too large for this volume's spacing) name "transfer.chain[index].field".
  Operator(const Stage& stage, std::size_t index, const Dims& dims, const Spacing& spacing);
  const std::string& op() const { return op_; }
  // True when the output depends on statistics of the whole input (gamma, equalize,
  // bleach_correction): call prepare() with the whole input before apply().
  bool needs_whole_input() const;
  void prepare(std::span<const float> whole_input);
  // How far (voxels, per axis) an output voxel's value reaches into the input.
  Index3 halo() const { return halo_; }
  // Computes the output over `out` into `dst` (dense over `out`) from `in`, which must contain
  // grow(out, halo()). Runs on all cores, split over z.
  void apply(const BlockView& in, const Region& out, float* dst) const;

 private:
  std::string op_;
  Stage stage_;
  Dims dims_;
  Spacing spacing_;
  Index3 halo_{0, 0, 0};
  std::array<std::vector<float>, 3> kernels_;  // separable kernels per axis (gaussian, mean, unsharp)
  std::vector<float> mask_;                    // convolve: flipped mask (applied as a correlation)
  PointStats point_stats_;
  std::vector<double> slice_gain_;  // bleach_correction: gain per z slice
  double background_ = 0;           // bleach_correction: offset kept unscaled
  bool prepared_ = false;
};

// Applies a point operation to `values` in place, taking its statistics from the values
// themselves, each weighted by `weights` (empty: each counts once). Used to fold point
// operations into a PointMap table (weights = the field's histogram on the table's samples).
void apply_point_op(const Stage& stage, std::span<float> values, std::span<const double> weights);

// Normalised sampled Gaussian, radius ceil(4 sigma) (sigma in voxels; 0 gives [1]).
std::vector<float> gaussian_kernel(double sigma);

// bleach_correction's estimate: per-slice gains (index z) and the background level they leave
// unscaled, from the whole input (see docs/filters.md).
std::vector<double> bleach_gains(std::span<const float> samples, const Dims& dims, double& background);

// Otsu's threshold of `samples` (256 bins over their range).
double otsu_threshold(std::span<const float> samples);

}  // namespace ivie::filters
