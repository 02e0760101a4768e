// Scenes of the microscopy sample model the GL method tests share (channels, shading,
// projections, iso-surfaces, clipping, non-finite and wide-range data), rendered by a method and
// by the reference. Depends on: renderer/volume (synthetic fields), renderer/core.
#pragma once
#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "renderer/core/render.h"
#include "renderer/volume/synthetic.h"
#include "renderer/volume/volume.h"

namespace ivie::test {

// Smooth Gaussian spots (centres and radii as fractions of the box) over a dim background, so
// gradients, crossings and mixing are smooth and the comparison measures the method, not noise.
inline std::shared_ptr<const Field> spots(Dims dims, Spacing spacing, SampleType type,
                                          std::vector<glm::dvec4> blobs) {
  const double peak = type == SampleType::uint8 ? 250.0 : 60000.0;
  glm::dvec3 size;
  for (int a = 0; a < 3; ++a) size[a] = static_cast<double>(dims[a] - 1) * spacing[a];
  return sampled_field(dims, spacing, type, [=](const glm::dvec3& x) {
    const glm::dvec3 u = x / glm::max(size, glm::dvec3(1e-9));
    double v = 0.04 * peak;
    for (const glm::dvec4& b : blobs) {
      const glm::dvec3 d = u - glm::dvec3(b);
      v += 0.9 * peak * std::exp(-glm::dot(d, d) / (2 * b.w * b.w));
    }
    return std::min(v, peak);
  });
}

// Two channels of one grid: spots that overlap in part, so occlusion between them shows.
struct TwoChannels {
  std::shared_ptr<const Field> a, b;
  RenderInput input;
  RenderParams params;
};

// Green and magenta channels (maps over each field's range), perspective view az 30 el 20.
inline TwoChannels two_channels(int size = 64, SampleType type = SampleType::uint8) {
  TwoChannels t;
  const Dims dims{40, 36, 28};
  t.a = spots(dims, {1, 1, 1}, type, {{0.35, 0.4, 0.5, 0.18}, {0.7, 0.65, 0.4, 0.1}});
  t.b = spots(dims, {1, 1, 1}, type, {{0.6, 0.45, 0.55, 0.16}, {0.3, 0.7, 0.3, 0.1}});
  t.input = RenderInput(t.a);
  t.input.channels = {t.a, t.b};
  RenderParams& p = t.params;
  p.camera = orbit_camera(render_box(*t.a), 30, 20, 1.0, Projection::perspective);
  p.width = p.height = size;
  const double top = t.a->range[1];
  ChannelParams ga, gb;
  ga.colormap.points = {{0.15 * top, 0, 1, 0, 0}, {top, 0.2, 1, 0.2, 0.35}};
  gb.colormap.points = {{0.15 * top, 1, 0, 1, 0}, {top, 1, 0.3, 1, 0.35}};
  p.channels = {ga, gb};
  p.colormap = ga.colormap;
  return t;
}

// A float field with NaN and ±Inf voxels scattered over smooth spots (about 0.2% each).
inline std::shared_ptr<const Field> nonfinite_spots(Dims dims) {
  auto base = spots(dims, {1, 1, 1}, SampleType::float32, {{0.5, 0.5, 0.5, 0.2}});
  Field f = make_field(dims, {1, 1, 1}, SampleType::float32);
  std::vector<float> src(base->samples<float>().begin(), base->samples<float>().end());
  auto out = f.samples_mut<float>();
  for (std::size_t i = 0; i < out.size(); ++i) {
    const std::size_t h = (i * 2654435761u) % 1000;
    out[i] = h < 2   ? std::numeric_limits<float>::quiet_NaN()
             : h < 3 ? std::numeric_limits<float>::infinity()
             : h < 4 ? -std::numeric_limits<float>::infinity()
                     : src[i];
  }
  finish_field(f);
  return std::make_shared<const Field>(std::move(f));
}

// A copy of float field `f` with ±Inf clamped to its finite range (NaN kept): what a method that
// clamps infinite voxels renders.
inline std::shared_ptr<const Field> clamp_infinities(const Field& f) {
  float lo = HUGE_VALF, hi = -HUGE_VALF;
  for (float v : f.samples<float>())
    if (std::isfinite(v)) lo = std::min(lo, v), hi = std::max(hi, v);
  Field g = make_field(f.dims, f.spacing, SampleType::float32);
  auto out = g.samples_mut<float>();
  const auto in = f.samples<float>();
  for (std::size_t i = 0; i < out.size(); ++i)
    out[i] = std::isinf(in[i]) ? (in[i] > 0 ? hi : lo) : in[i];
  finish_field(g);
  return std::make_shared<const Field>(std::move(g));
}

// Values spanning 1e-30 .. 1e30 (log-spaced along a spot profile): a map over [1e-30, 1e-10]
// must still be resolved by the tables.
inline std::shared_ptr<const Field> wide_range_spots(Dims dims) {
  auto base = spots(dims, {1, 1, 1}, SampleType::float32, {{0.5, 0.5, 0.5, 0.25}});
  Field f = make_field(dims, {1, 1, 1}, SampleType::float32);
  const auto src = base->samples<float>();
  const double top = base->range[1];
  auto out = f.samples_mut<float>();
  for (std::size_t i = 0; i < out.size(); ++i)
    out[i] = static_cast<float>(std::pow(10.0, -30.0 + 60.0 * src[i] / top));
  finish_field(f);
  return std::make_shared<const Field>(std::move(f));
}

// The six clip planes (RenderParams::clip.planes) that keep what box `b` keeps: x - lo >= 0 and
// hi - x >= 0 per axis, which decide exactly as the box's own test.
inline std::vector<glm::dvec4> box_planes(const Box& b) {
  return {{1, 0, 0, -b.lo.x}, {-1, 0, 0, b.hi.x}, {0, 1, 0, -b.lo.y},
          {0, -1, 0, b.hi.y}, {0, 0, 1, -b.lo.z}, {0, 0, -1, b.hi.z}};
}

}  // namespace ivie::test
