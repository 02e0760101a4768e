// The reference ray caster: per-pixel rays, midpoint sampling with exact step lengths, trilinear
// interpolation, post-classification, opacity correction, threads over rows. Depends on: core, volume.
#include "renderer/reference/reference.h"

#include <algorithm>
#include <atomic>
#include <cassert>
#include <chrono>
#include <cmath>
#include <functional>
#include <span>
#include <thread>
#include <vector>

namespace ivie {

namespace {

// A field's samples as floats (exact for uint8, uint16 and float32) with trilinear lookup in world
// coordinates; positions outside the grid clamp to its faces, which is what makes a dimension of 1
// a constant slab.
class Grid {
 public:
  // `voxels`, when set, gives the samples on demand (point-based chain evaluation); `f` then
  // gives only the grid.
  explicit Grid(const Field& f, const RenderInput* lazy = nullptr) {
    for (int a = 0; a < 3; ++a) {
      n_[a] = f.dims[a];
      inv_spacing_[a] = 1.0 / f.spacing[a];
    }
    if (lazy && lazy->voxels) {
      voxels_ = &lazy->voxels;
    } else if (f.type == SampleType::float32) {
      data_ = f.samples<float>();
    } else {
      copy_.resize(static_cast<std::size_t>(f.voxel_count()));
      if (f.type == SampleType::uint8)
        std::copy(f.samples<std::uint8_t>().begin(), f.samples<std::uint8_t>().end(), copy_.begin());
      else
        std::copy(f.samples<std::uint16_t>().begin(), f.samples<std::uint16_t>().end(), copy_.begin());
      data_ = copy_;
    }
  }
  Grid(const Grid&) = delete;
  Grid& operator=(const Grid&) = delete;

  double operator()(const glm::dvec3& p) const {
    std::int64_t i0[3], step[3];
    double f[3];
    const std::int64_t stride[3] = {1, n_[0], n_[0] * n_[1]};
    for (int a = 0; a < 3; ++a) {
      const double x = std::clamp(p[a] * inv_spacing_[a], 0.0, static_cast<double>(n_[a] - 1));
      i0[a] = std::min(static_cast<std::int64_t>(x), std::max<std::int64_t>(n_[a] - 2, 0));
      f[a] = x - static_cast<double>(i0[a]);
      step[a] = n_[a] > 1 ? stride[a] : 0;
    }
    if (voxels_) return on_demand(i0, f);
    const float* c = data_.data() + i0[0] + i0[1] * stride[1] + i0[2] * stride[2];
    auto lerp = [](double a, double b, double t) { return a + t * (b - a); };
    auto row = [&](const float* r) { return lerp(r[0], r[step[0]], f[0]); };
    auto plane = [&](const float* q) { return lerp(row(q), row(q + step[1]), f[1]); };
    return lerp(plane(c), plane(c + step[2]), f[2]);
  }

 private:
  // The same trilinear blend with the eight corners computed on demand, in the same order.
  double on_demand(const std::int64_t i0[3], const double f[3]) const {
    auto at = [&](int di, int dj, int dk) -> double {
      return (*voxels_)(std::min(i0[0] + di, n_[0] - 1), std::min(i0[1] + dj, n_[1] - 1),
                        std::min(i0[2] + dk, n_[2] - 1));
    };
    auto lerp = [](double a, double b, double t) { return a + t * (b - a); };
    auto row = [&](int dj, int dk) { return lerp(at(0, dj, dk), at(1, dj, dk), f[0]); };
    auto plane = [&](int dk) { return lerp(row(0, dk), row(1, dk), f[1]); };
    return lerp(plane(0), plane(1), f[2]);
  }

  std::int64_t n_[3];
  double inv_spacing_[3];
  std::vector<float> copy_;
  std::span<const float> data_;
  const std::function<float(std::int64_t, std::int64_t, std::int64_t)>* voxels_ = nullptr;
};

// Clips a ray to a box: the parameter interval [t0, t1] inside it, false when it misses.
bool clip_to_box(const Box& b, const Ray& r, double& t0, double& t1) {
  t0 = -HUGE_VAL;
  t1 = HUGE_VAL;
  for (int a = 0; a < 3; ++a) {
    if (r.dir[a] == 0.0) {
      // Parallel to the slab: inside it everywhere or nowhere (avoids 0 * inf).
      if (r.origin[a] < b.lo[a] || r.origin[a] > b.hi[a]) return false;
      continue;
    }
    double ta = (b.lo[a] - r.origin[a]) / r.dir[a], tb = (b.hi[a] - r.origin[a]) / r.dir[a];
    if (ta > tb) std::swap(ta, tb);
    t0 = std::max(t0, ta);
    t1 = std::min(t1, tb);
  }
  return t1 > t0;
}

// Everything one ray needs, shared read-only by the render threads.
struct RayCaster {
  const RenderParams& p;
  const Grid& field;
  const Grid* gradient;  // boundary mode only
  Box box;
  double unit;
  double dt;             // world step
  double iso_width;      // iso mode
  double boundary_scale; // boundary mode

  // Opacity per unit distance of a sample with point-mapped value v at position x, and its colour.
  glm::dvec4 classify(double v, const glm::dvec3& x) const {
    glm::dvec4 c = p.colormap.at(v);
    if (p.mode == Mode::iso) {
      double band = 0.0;
      for (double iso : p.iso.values) band = std::max(band, 1.0 - std::abs(v - iso) / iso_width);
      c.a *= band;
    } else if (p.mode == Mode::boundary) {
      const double g = (*gradient)(x);
      c.a *= boundary_scale > 0 ? std::clamp((g - p.boundary.threshold) / boundary_scale, 0.0, 1.0)
                                : (g > p.boundary.threshold ? 1.0 : 0.0);
    }
    return c;
  }

  // The pixel's linear RGB; `samples` gets the number of samples taken.
  glm::dvec3 shade(const Ray& r, int& samples) const {
    double t0, t1;
    samples = 0;
    if (!clip_to_box(box, r, t0, t1)) return p.background;
    t0 = std::max(t0, 0.0);  // the camera clips what lies behind it (camera inside the volume)
    if (t1 <= t0) return p.background;
    const auto n = static_cast<std::int64_t>(std::ceil((t1 - t0) / dt));
    samples = static_cast<int>(n);
    if (p.mode == Mode::mip) {
      double vmax = -HUGE_VAL;
      for (std::int64_t i = 0; i < n; ++i) {
        const double a = t0 + static_cast<double>(i) * dt, b = std::min(a + dt, t1);
        vmax = std::max(vmax, p.point_map(field(r.origin + 0.5 * (a + b) * r.dir)));
      }
      const glm::dvec4 c = p.colormap.at(vmax);
      const double alpha = std::clamp(c.a, 0.0, 1.0);
      return alpha * glm::dvec3(c) + (1.0 - alpha) * p.background;
    }
    glm::dvec3 color(0.0);
    double transmit = 1.0;  // 1 - A
    for (std::int64_t i = 0; i < n && transmit >= kReferenceTermination; ++i) {
      // Midpoint of each step, the last one cut exactly at the exit: unbiased wherever the ray
      // enters, and the opacity corrected for the step's true length.
      const double a = t0 + static_cast<double>(i) * dt, b = std::min(a + dt, t1);
      const glm::dvec3 x = r.origin + 0.5 * (a + b) * r.dir;
      const glm::dvec4 c = classify(p.point_map(field(x)), x);
      if (c.a <= 0.0) continue;
      const double alpha = corrected_opacity(c.a, (b - a) / unit);
      color += transmit * alpha * glm::dvec3(c);
      transmit *= 1.0 - alpha;
    }
    return color + transmit * p.background;
  }
};

// The range of the point-mapped field: where the iso band's default width comes from.
std::array<double, 2> mapped_range(const Field& f, const PointMap& m) {
  if (m.identity()) return f.range;
  const auto [lo, hi] = std::minmax_element(m.table.begin(), m.table.end());
  return {*lo, *hi};
}

}  // namespace

ReferenceRenderer::ReferenceRenderer(int threads)
    : threads_(threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()))) {}

std::string ReferenceRenderer::device() const {
  return "CPU (" + std::to_string(threads_) + " threads)";
}

ReferenceImage ReferenceRenderer::render_linear(const RenderInput& input, const RenderParams& p) const {
  assert(input.field && input.field->voxel_count() > 0 && "ReferenceRenderer::render_linear(): no field");
  assert(p.width > 0 && p.height > 0 && "ReferenceRenderer::render_linear(): empty image");
  assert((p.mode != Mode::boundary ||
          (input.gradient && input.gradient->dims == input.field->dims)) &&
         "ReferenceRenderer::render_linear(): boundary mode needs a gradient of the field's dims");
  const Field& f = *input.field;
  const Grid field(f, &input);
  std::unique_ptr<Grid> gradient;
  if (p.mode == Mode::boundary) gradient = std::make_unique<Grid>(*input.gradient);

  const auto range = mapped_range(f, p.point_map);
  const double iso_width = p.iso.width > 0 ? p.iso.width : 0.02 * (range[1] - range[0]);
  const double step = p.step > 0 ? p.step : kReferenceDefaultStep;
  const RayCaster caster{p,
                         field,
                         gradient.get(),
                         render_box(f),
                         f.unit(),
                         step * f.unit(),
                         // A constant field has no range: any positive width shows exact matches.
                         iso_width > 0 ? iso_width : 1.0,
                         p.boundary.scale > 0 || !gradient ? p.boundary.scale
                                                           : input.gradient->range[1] - p.boundary.threshold};
  const CameraRays rays(p.camera, p.width, p.height);

  ReferenceImage out{ImageF(p.width, p.height), 0};
  std::atomic<int> next_row{0};
  std::vector<int> longest(static_cast<std::size_t>(threads_), 0);
  auto work = [&](int t) {
    for (int y = next_row++; y < p.height; y = next_row++) {
      for (int x = 0; x < p.width; ++x) {
        int samples = 0;
        const glm::dvec3 c = caster.shade(rays.ray(x, y), samples);
        longest[static_cast<std::size_t>(t)] = std::max(longest[static_cast<std::size_t>(t)], samples);
        float* px = out.linear.pixel(x, y);
        for (int k = 0; k < 3; ++k) px[k] = static_cast<float>(c[k]);
        px[3] = 1.0f;
      }
    }
  };
  {
    std::vector<std::jthread> pool;
    for (int t = 0; t < threads_; ++t) pool.emplace_back(work, t);
  }
  out.samples_longest = *std::max_element(longest.begin(), longest.end());
  return out;
}

RenderResult ReferenceRenderer::render(const RenderInput& input, const RenderParams& params) {
  const auto start = std::chrono::steady_clock::now();
  ReferenceImage r = render_linear(input, params);
  RenderResult result;
  result.image = to_image8(r.linear);
  result.slices = r.samples_longest;
  result.render_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return result;
}

}  // namespace ivie
