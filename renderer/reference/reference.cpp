// The reference ray caster: per-pixel rays, midpoint sampling with exact step lengths, trilinear
// interpolation, post-classification, opacity correction, channels, shading, projections,
// iso-surfaces and clipping (renderer/sample), threads over rows. Depends on: core, volume, sample.
#include "renderer/reference/reference.h"

#include <algorithm>
#include <atomic>
#include <cassert>
#include <chrono>
#include <cmath>
#include <functional>
#include <span>
#include <thread>
#include <type_traits>
#include <vector>

#include "renderer/sample/sample.h"

namespace ivie {

namespace {

// A field's samples read where they lie (uint8, uint16 and float32 are exact as doubles) with
// trilinear lookup in world coordinates; positions outside the grid clamp to its faces, which is
// what makes a dimension of 1 a constant slab. Nothing is copied, so a few rays (target::estimate)
// cost only their samples.
class Grid {
 public:
  // `voxels`, when set, gives the samples on demand (point-based chain evaluation); `f` then
  // gives only the grid.
  explicit Grid(const Field& f, const RenderInput* lazy = nullptr)
      : type_(f.type), raw_(f.bytes.data()) {
    for (int a = 0; a < 3; ++a) {
      n_[a] = f.dims[a];
      inv_spacing_[a] = 1.0 / f.spacing[a];
    }
    if (lazy && lazy->voxels) voxels_ = &lazy->voxels;
    // The contract for any data (issue 10): +-Inf voxels are clamped to the finite range
    // before interpolation, as every method uploads them (Inf * 0 would spread NaN).
    clamp_inf_ = f.type == SampleType::float32 && f.nonfinite.pos_inf + f.nonfinite.neg_inf > 0;
    lo_ = f.range[0], hi_ = f.range[1];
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
    const std::int64_t first = i0[0] + i0[1] * stride[1] + i0[2] * stride[2];
    switch (type_) {
      case SampleType::uint8:
        return blend(static_cast<const std::uint8_t*>(raw_) + first, step, f);
      case SampleType::uint16:
        return blend(static_cast<const std::uint16_t*>(raw_) + first, step, f);
      case SampleType::float32:
        break;
    }
    return blend(static_cast<const float*>(raw_) + first, step, f);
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

  template <class T>
  double blend(const T* c, const std::int64_t step[3], const double f[3]) const {
    auto at = [&](const T* q) {
      const double v = *q;
      if constexpr (std::is_floating_point_v<T>)
        if (clamp_inf_ && std::isinf(v)) return v > 0 ? hi_ : lo_;
      return v;
    };
    auto lerp = [](double a, double b, double t) { return a + t * (b - a); };
    auto row = [&](const T* r) { return lerp(at(r), at(r + step[0]), f[0]); };
    auto plane = [&](const T* q) { return lerp(row(q), row(q + step[1]), f[1]); };
    return lerp(plane(c), plane(c + step[2]), f[2]);
  }

  std::int64_t n_[3];
  double inv_spacing_[3];
  SampleType type_;
  const void* raw_;
  bool clamp_inf_ = false;
  double lo_ = 0, hi_ = 0;
  const std::function<float(std::int64_t, std::int64_t, std::int64_t)>* voxels_ = nullptr;
};

// One channel as the rays see it: its samples, its classification and its shading floor.
struct Channel {
  std::unique_ptr<Grid> grid;
  const ColorMap* colormap;
  const PointMap* point_map;
  Spacing spacing;
  double floor;      // sample::gradient_floor
  double iso_width;  // sample::iso_width (iso mode)
  // The chain output point_map(trilinear field) at x.
  double value(const glm::dvec3& x) const { return (*point_map)((*grid)(x)); }
  glm::dvec3 gradient(const glm::dvec3& x) const {
    return sample::central_gradient([&](const glm::dvec3& y) { return value(y); }, x, spacing);
  }
};

// Everything one ray needs, shared read-only by the render threads.
struct RayCaster {
  const RenderParams& p;
  const std::vector<Channel>& channels;
  const Grid* gradient;  // boundary mode only
  Box box;
  double unit;
  double dt;                        // world step
  sample::BoundaryFactor boundary;  // boundary mode
  Shading surface_shading;          // isosurface mode

  // Opacity per unit distance of a sample with point-mapped value v at position x, and its colour.
  glm::dvec4 classify(const Channel& ch, double raw, const glm::dvec3& x) const {
    glm::dvec4 c = sample::classify(*ch.colormap, *ch.point_map, raw);
    if (p.mode == Mode::iso) {
      c.a *= sample::iso_band(p.iso, ch.iso_width, (*ch.point_map)(raw));
    } else if (p.mode == Mode::boundary) {
      c.a *= boundary((*gradient)(x));
    }
    return c;
  }

  // mip, minip, average: one value per channel along [t0, t1], then the channels added.
  glm::dvec3 project(const Ray& r, double t0, double t1, std::int64_t n) const {
    std::vector<sample::RayValue> values(channels.size(), sample::RayValue{p.mode});
    for (std::int64_t i = 0; i < n; ++i) {
      const double a = t0 + static_cast<double>(i) * dt, b = std::min(a + dt, t1);
      const glm::dvec3 x = r.origin + 0.5 * (a + b) * r.dir;
      for (std::size_t c = 0; c < channels.size(); ++c) values[c].add(channels[c].value(x), b - a);
    }
    std::vector<glm::dvec4> rgba;
    for (std::size_t c = 0; c < channels.size(); ++c)
      if (!values[c].empty()) rgba.push_back(channels[c].colormap->at(values[c].result()));
    return sample::combine_projection(rgba, p.background);
  }

  // isosurface mode: the first crossing of each surface along [t0, t1] (sampled every dt, then
  // sample::iso_crossings on the trilinear field), shaded there, composited in ray order.
  glm::dvec3 surfaces(const Ray& r, double t0, double t1, std::int64_t n) const {
    const Channel& ch = channels.front();
    auto f = [&](double t) { return ch.value(r.origin + t * r.dir); };
    std::vector<std::uint8_t> hit(p.surfaces.size(), 0);
    glm::dvec3 color(0.0);
    double transmit = 1.0;
    double ta = t0, fa = f(t0);
    std::vector<std::pair<double, std::size_t>> found;
    for (std::int64_t i = 1; i <= n && transmit >= kReferenceTermination; ++i) {
      const double tb = std::min(t0 + static_cast<double>(i) * dt, t1), fb = f(tb);
      sample::iso_crossings([&](double u) { return f(ta + u * (tb - ta)); }, fa, fb, p.surfaces,
                            hit, found);
      for (const auto& [u, k] : found) {
        const IsoSurface& s = p.surfaces[k];
        const glm::dvec3 x = r.origin + (ta + u * (tb - ta)) * r.dir;
        const glm::dvec3 c = sample::shade(s.color, ch.gradient(x), sample::to_eye(p.camera, x),
                                           surface_shading, ch.floor);
        const double a = sample::iso_opacity(s);
        color += transmit * a * c;
        transmit *= 1.0 - a;
      }
      ta = tb, fa = fb;
    }
    return color + transmit * p.background;
  }

  // The pixel's linear RGB; `samples` gets the number of samples taken.
  glm::dvec3 shade(const Ray& r, int& samples) const {
    double t0 = -HUGE_VAL, t1 = HUGE_VAL;
    samples = 0;
    if (!sample::clip_to_box(box, r, t0, t1)) return p.background;
    t0 = std::max(t0, 0.0);  // the camera clips what lies behind it (camera inside the volume)
    // Clipping narrows the interval analytically: exact at the clip boundary.
    if (t1 <= t0 || !sample::clip_ray(p.clip, r, t0, t1)) return p.background;
    const auto n = static_cast<std::int64_t>(std::ceil((t1 - t0) / dt));
    samples = static_cast<int>(n);
    if (sample::is_projection(p.mode)) return project(r, t0, t1, n);
    if (p.mode == Mode::isosurface) return surfaces(r, t0, t1, n);
    glm::dvec3 color(0.0);
    double transmit = 1.0;  // 1 - A
    for (std::int64_t i = 0; i < n && transmit >= kReferenceTermination; ++i) {
      // Midpoint of each step, the last one cut exactly at the exit: unbiased wherever the ray
      // enters, and the opacity corrected for the step's true length.
      const double a = t0 + static_cast<double>(i) * dt, b = std::min(a + dt, t1);
      const glm::dvec3 x = r.origin + 0.5 * (a + b) * r.dir;
      sample::Mixer mix;
      for (const Channel& ch : channels) {
        const glm::dvec4 c = classify(ch, (*ch.grid)(x), x);
        if (!(c.a > 0.0)) continue;
        const glm::dvec3 rgb = p.shading.enabled
                                   ? sample::shade(glm::dvec3(c), ch.gradient(x),
                                                   sample::to_eye(p.camera, x), p.shading, ch.floor)
                                   : glm::dvec3(c);
        mix.add(rgb, sample::corrected_opacity(c.a, (b - a) / unit));
      }
      const glm::dvec4 m = mix.result();
      if (!(m.a > 0.0)) continue;
      color += transmit * m.a * glm::dvec3(m);
      transmit *= 1.0 - m.a;
    }
    return color + transmit * p.background;
  }
};

}  // namespace

ReferenceRenderer::ReferenceRenderer(int threads)
    : threads_(threads > 0 ? threads
                           : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()))) {}

std::string ReferenceRenderer::device() const {
  return "CPU (" + std::to_string(threads_) + " threads)";
}

namespace {
// What the rays of one frame share: the channels' grids, the gradient's, the caster and the
// camera's rays.
struct Frame {
  std::vector<Channel> channels;
  std::unique_ptr<Grid> gradient;
  std::unique_ptr<RayCaster> caster;
  std::unique_ptr<CameraRays> rays;

  Frame(const RenderInput& input, const RenderParams& p) {
    assert(input.field && input.field->voxel_count() > 0 && "ReferenceRenderer: no field");
    assert(p.width > 0 && p.height > 0 && "ReferenceRenderer: empty image");
    assert((p.mode != Mode::boundary ||
            (input.gradient && input.gradient->dims == input.field->dims)) &&
           "ReferenceRenderer: boundary mode needs a gradient of the field's dims");
    const Field& f = *input.field;
    for (const ChannelView& v : channel_views(input, p)) {
      assert(v.field->dims == f.dims && "ReferenceRenderer: channels differ in dims");
      // Point-based evaluation (RenderInput::voxels) reads the first channel's samples.
      channels.push_back({std::make_unique<Grid>(*v.field, channels.empty() ? &input : nullptr),
                          v.colormap, v.point_map, v.field->spacing,
                          sample::gradient_floor(*v.field, *v.point_map),
                          sample::iso_width(p.iso, *v.field, *v.point_map)});
    }
    if (p.mode == Mode::boundary) gradient = std::make_unique<Grid>(*input.gradient);
    const double step = p.step > 0 ? p.step : kReferenceDefaultStep;
    const sample::BoundaryFactor boundary =
        gradient ? sample::boundary_factor(p.boundary, *input.gradient) : sample::BoundaryFactor{};
    caster = std::make_unique<RayCaster>(RayCaster{p, channels, gradient.get(), render_box(f),
                                                   f.unit(), step * f.unit(), boundary,
                                                   sample::surface_shading(p.shading)});
    rays = std::make_unique<CameraRays>(p.camera, p.width, p.height);
  }
};
}  // namespace

ReferenceImage ReferenceRenderer::render_linear(const RenderInput& input,
                                                const RenderParams& p) const {
  const Frame frame(input, p);
  ReferenceImage out{ImageF(p.width, p.height), 0};
  std::atomic<int> next_row{0};
  std::vector<int> longest(static_cast<std::size_t>(threads_), 0);
  auto work = [&](int t) {
    for (int y = next_row++; y < p.height; y = next_row++) {
      if (p.cancelled && p.cancelled()) return;
      for (int x = 0; x < p.width; ++x) {
        int samples = 0;
        const glm::dvec3 c = frame.caster->shade(frame.rays->ray(x, y), samples);
        longest[static_cast<std::size_t>(t)] =
            std::max(longest[static_cast<std::size_t>(t)], samples);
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

std::vector<glm::dvec3> ReferenceRenderer::render_pixels(const RenderInput& input,
                                                         const RenderParams& p,
                                                         std::span<const Pixel> pixels) const {
  const Frame frame(input, p);
  std::vector<glm::dvec3> out(pixels.size());
  std::atomic<std::size_t> next{0};
  constexpr std::size_t kChunk = 16;
  auto work = [&] {
    for (std::size_t i = next.fetch_add(kChunk); i < pixels.size(); i = next.fetch_add(kChunk)) {
      if (p.cancelled && p.cancelled()) return;
      for (std::size_t j = i; j < std::min(i + kChunk, pixels.size()); ++j) {
        int samples = 0;
        out[j] = frame.caster->shade(frame.rays->ray(pixels[j].x, pixels[j].y), samples);
      }
    }
  };
  const int threads =
      std::min(threads_, static_cast<int>((pixels.size() + kChunk - 1) / kChunk));
  {
    std::vector<std::jthread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(work);
    work();
  }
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
