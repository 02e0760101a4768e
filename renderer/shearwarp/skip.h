// Empty-space skipping for shear-warp: the volume permuted so a principal axis is slowest, the
// min-max of each block of cells in look-up-table units, and the runs of blocks that can be
// visible under a given classification. Depends on: renderer/volume.
#pragma once
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "renderer/volume/volume.h"

namespace ivie::shearwarp {

// Cells per block along u: a run starts and ends on block boundaries.
constexpr std::int64_t kBlock = 8;

// Maps a data value to its index in an n-entry look-up table over [lo, hi] (nearest entry).
struct Quantizer {
  double lo = 0, scale = 0;  // index = (v - lo) * scale, rounded
  int n = 1;
  int operator()(double v) const;
};
// The quantizer of an n-entry table over the field's range.
Quantizer make_quantizer(const Field& field, int n);

// The field's samples reordered so that volume axis perm[0] is fastest and perm[2] slowest,
// in the field's own sample type (raw bytes).
std::vector<std::byte> permute_samples(const Field& field, const std::array<int, 3>& perm);
// The same reordering with the samples converted to float (the general path's channels, the
// gradient of boundary mode), ±Inf clamped to the field's finite range (NaN kept).
std::vector<float> permute_as_float(const Field& field, const std::array<int, 3>& perm);

// For slice k, row j and block b, the lowest and highest table index of the voxels
// u in [b kBlock, (b+1) kBlock], v in {j, j+1}, w in {k, k+1} (clamped to the volume): every
// bilinear or trilinear sample whose cell lies there has an index in that range.
struct BlockRanges {
  std::int64_t nu = 0, nv = 0, nw = 0, nb = 0;
  std::vector<std::uint16_t> lo, hi;  // [(k * nv + j) * nb + b]
};
// `samples` is the permuted volume of type `type` with permuted dims n.
BlockRanges block_ranges(std::span<const std::byte> samples, SampleType type,
                         const std::array<std::int64_t, 3>& n, const Quantizer& q);

// The ranges widened over every cell within dk slices, dj rows and db blocks of each: all a ray
// segment between two planes up to dk slices apart (and dj rows, db blocks across) can meet, so
// that pre-integrated classification, which classifies whole segments, finds both ends of every
// segment that can be visible inside the runs. Written into `out`, whose storage is reused (fresh
// pages for a 256^3 volume's ranges cost more than the dilation).
void dilate(const BlockRanges& ranges, int dk, int dj, int db, BlockRanges& out);

// Runs of blocks that may be visible, per (slice k, row j): blocks [first, last).
struct Runs {
  std::int64_t nv = 0;
  std::vector<std::uint32_t> offsets;          // (k * nv + j) -> first run; one more at the end
  std::vector<std::array<std::int32_t, 2>> runs;
  std::span<const std::array<std::int32_t, 2>> at(std::int64_t k, std::int64_t j) const {
    const auto c = static_cast<std::size_t>(k * nv + j);
    return {runs.data() + offsets[c], runs.data() + offsets[c + 1]};
  }
};
// The runs under `visible` (per table index: can a sample of that index contribute?).
Runs build_runs(const BlockRanges& ranges, const std::vector<std::uint8_t>& visible);

}  // namespace ivie::shearwarp
