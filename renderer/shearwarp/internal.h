// Shear-warp's private declarations: the plain loop's frame and the entry points between files.
// Depends on: renderer/core, renderer/volume, renderer/sample, renderer/shearwarp (factor, skip).
#pragma once
#include <chrono>
#include <cstdint>
#include <span>
#include <vector>

#include "renderer/core/render.h"
#include "renderer/sample/sample.h"
#include "renderer/shearwarp/factor.h"
#include "renderer/shearwarp/skip.h"

namespace ivie::shearwarp::detail {

using Clock = std::chrono::steady_clock;

// Slack (in pixels) when mapping a run's voxel interval to pixels: the sampler clamps anyway.
constexpr double kPixelSlack = 1e-6;

// Everything the compositing threads share for one frame.
struct Frame {
  const View* view = nullptr;
  const shearwarp::Runs* runs = nullptr;  // null: no empty-space skipping
  shearwarp::Quantizer q;
  Mode mode = Mode::composite;
  std::vector<const float*> plane_table;  // orthographic: per plane, opacity corrected
  const float* log_rgba = nullptr;        // perspective
  const float* mapped = nullptr;          // mip with a point map: mapped value per index
  // boundary: the permuted gradient magnitude, the uncorrected table, and the factor (in float).
  const float* gradient = nullptr;
  const float* rgba = nullptr;
  sample::BoundaryFactor boundary;
  float threshold = 1.0f;               // early termination (> 1: never)
  std::vector<float>* image = nullptr;  // intermediate RGBA (mip: max value, -, -, hit)
  // Pre-integrated composite (seg_n > 0): the segment between a pixel's samples on consecutive
  // planes is classified whole from a segment table of seg_n x seg_n entries, read at (previous
  // sample, this sample). Orthographic: per plane, (r, g, b, opacity) for the length of the
  // segment ending there (null: none ends there). Perspective: one table of (r, g, b, ln
  // transmittance per unit) and per plane the segment's length in voxels of w. Where a ray enters
  // or leaves the box between two planes (through a side), the sample inside stands for half its
  // segment, as in the trapezoid rule: seg_half holds the tables for half of each plane's length.
  int seg_n = 0;
  float seg_scale = 0, seg_offset = 0;  // sample value -> entry position
  // Entry positions outside [seg_lo, seg_hi] are transparent: a segment with both ends below
  // seg_lo (or both above seg_hi) is transparent along its whole length.
  float seg_lo = 0, seg_hi = 0;
  std::vector<const float*> seg_table, seg_half;
  const float* seg_log = nullptr;  // ln transmittance per unit (segments cut at the ends)
  float seg_kappa = 0;             // orthographic: ray length per voxel of w
  std::vector<float> seg_length;
};

// Composites one band of intermediate rows [y0, y1) through every plane, front to back, from the
// permuted samples of a field of type `type` (plain.cpp); returns the samples visited.
std::int64_t composite_band(const Frame& f, std::span<const std::byte> samples, SampleType type,
                            int y0, int y1);

}  // namespace ivie::shearwarp::detail
