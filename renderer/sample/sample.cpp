// The sample: classification, mixing, shading, clipping and classification tables.
// Depends on: renderer/core, renderer/volume.
#include "renderer/sample/sample.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <mutex>

namespace ivie::sample {

glm::dvec4 classify(const ColorMap& map, const PointMap& point_map, double v) {
  if (std::isnan(v)) return glm::dvec4(0.0);
  glm::dvec4 c = map.at(point_map(v));
  c.a = std::clamp(c.a, 0.0, 1.0);
  return c;
}

std::array<double, 2> finite_range(const Field& f) {
  if (f.type != SampleType::float32 ||
      (std::isfinite(f.range[0]) && std::isfinite(f.range[1]) && f.range[0] <= f.range[1]))
    return f.range;
  // A NaN anywhere makes minmax_element's answer arbitrary, so the check above only trusts
  // finite ends; a float field whose ends are not finite is scanned (once per content).
  static std::mutex mutex;
  static std::map<std::uint64_t, std::array<double, 2>> cache;
  {
    const std::lock_guard lock(mutex);
    if (auto it = cache.find(f.id); it != cache.end()) return it->second;
  }
  double lo = HUGE_VAL, hi = -HUGE_VAL;
  for (const float v : f.samples<float>())
    if (std::isfinite(v))
      lo = std::min(lo, static_cast<double>(v)), hi = std::max(hi, static_cast<double>(v));
  const std::array<double, 2> r =
      lo <= hi ? std::array<double, 2>{lo, hi} : std::array<double, 2>{0, 0};
  const std::lock_guard lock(mutex);
  if (cache.size() > 64) cache.clear();
  cache[f.id] = r;
  return r;
}

std::array<double, 2> finite_mapped_range(const Field& f, const PointMap& point_map) {
  const auto r = finite_range(f);
  if (point_map.identity()) return r;
  // The map is piecewise linear between its table's entries: its extremes over [r0, r1] are at
  // the ends or at entries inside.
  double lo = std::min(point_map(r[0]), point_map(r[1])),
         hi = std::max(point_map(r[0]), point_map(r[1]));
  const auto n = point_map.table.size();
  for (std::size_t i = 0; i < n; ++i) {
    const double x = n > 1 ? point_map.lo + (point_map.hi - point_map.lo) * static_cast<double>(i) /
                                                static_cast<double>(n - 1)
                           : point_map.lo;
    if (x < r[0] || x > r[1]) continue;
    lo = std::min(lo, point_map.table[i]);
    hi = std::max(hi, point_map.table[i]);
  }
  return {lo, hi};
}

std::array<double, 2> mapped_range(const Field& f, const PointMap& point_map) {
  if (point_map.identity()) return f.range;
  const auto [lo, hi] = std::minmax_element(point_map.table.begin(), point_map.table.end());
  return {*lo, *hi};
}

double iso_width(const IsoParams& iso, const Field& f, const PointMap& point_map) {
  if (iso.width > 0) return iso.width;
  const auto r = finite_mapped_range(f, point_map);
  const double width = 0.02 * (r[1] - r[0]);
  return width > 0 ? width : 1.0;
}

double iso_band(const IsoParams& iso, double width, double v) {
  double band = 0.0;
  for (const double value : iso.values) band = std::max(band, 1.0 - std::abs(v - value) / width);
  return band;
}

BoundaryFactor boundary_factor(const BoundaryParams& boundary, const Field& gradient) {
  const double scale = boundary.scale > 0 ? boundary.scale : gradient.range[1] - boundary.threshold;
  return {boundary.threshold, scale > 0 ? 1.0 / scale : 0.0};
}

bool is_projection(Mode m) { return m == Mode::mip || m == Mode::minip || m == Mode::average; }

void RayValue::add(double v, double d) { ray_value_add(mode, value, length, v, d); }

glm::dvec3 combine_projection(std::span<const glm::dvec4> rgba_per_channel,
                              const glm::dvec3& background) {
  glm::dvec3 sum(0.0);
  double transmit = 1.0;
  for (const glm::dvec4& c : rgba_per_channel) {
    const double a = std::clamp(c.a, 0.0, 1.0);
    sum += a * glm::dvec3(c);
    transmit *= 1.0 - a;
  }
  return glm::min(sum + transmit * background, glm::dvec3(1.0));
}

glm::dvec3 to_eye(const Camera& camera, const glm::dvec3& x) {
  if (camera.projection == Projection::orthographic)
    return glm::normalize(camera.eye - camera.center);
  const glm::dvec3 d = camera.eye - x;
  const double len = glm::length(d);
  return len > 0 ? d / len : glm::normalize(camera.eye - camera.center);
}

double gradient_floor(const Field& f, const PointMap& point_map) {
  const auto r = finite_mapped_range(f, point_map);
  const double floor = 1e-6 * (r[1] - r[0]) / f.unit();
  return floor > 0 ? floor : std::numeric_limits<double>::min();
}

glm::dvec3 shade(const glm::dvec3& c, const glm::dvec3& g, const glm::dvec3& l, const Shading& s,
                 double floor) {
  if (!s.enabled) return c;
  const double len = glm::length(g);
  if (!(len >= floor) || !std::isfinite(len)) return c;
  const double nl = std::abs(glm::dot(g, l)) / len;
  const double spec = s.specular * std::pow(nl, s.shininess);
  return glm::clamp(c * (s.ambient + s.diffuse * nl) + spec, 0.0, 1.0);
}

Shading surface_shading(const Shading& s) {
  Shading out = s.enabled ? s : Shading{};
  out.enabled = true;
  return out;
}

bool clip_to_box(const Box& b, const Ray& r, double& t0, double& t1) {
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

bool clip_ray(const Clip& clip, const Ray& r, double& t0, double& t1) {
  if (clip.box && !clip_to_box(*clip.box, r, t0, t1)) return false;
  for (const glm::dvec4& p : clip.planes) {
    // n·(o + t d) + w >= 0  <=>  t (n·d) >= -(n·o + w).
    const glm::dvec3 n(p);
    const double at0 = glm::dot(n, r.origin) + p.w, slope = glm::dot(n, r.dir);
    if (slope == 0.0) {
      if (at0 < 0) return false;
      continue;
    }
    const double t = -at0 / slope;
    if (slope > 0)
      t0 = std::max(t0, t);
    else
      t1 = std::min(t1, t);
  }
  return t1 > t0;
}

double Table::position(double v) const {
  if (std::isnan(v)) return std::nan("");
  if (n <= 1 || !(hi > lo)) return 0.0;
  const double x = (std::clamp(v, lo, hi) - lo) / (hi - lo) * (n - 1);
  return std::clamp(x, 0.0, static_cast<double>(n - 1));
}

float Table::at(double v, int k) const {
  const double x = position(v);
  if (std::isnan(x) || n == 0) return 0.0f;
  const auto i = std::min(static_cast<int>(x), std::max(n - 2, 0));
  const auto t = static_cast<float>(x - i);
  const float a = values[static_cast<std::size_t>(i * components + k)];
  if (n == 1) return a;
  const float b = values[static_cast<std::size_t>((i + 1) * components + k)];
  return a + t * (b - a);
}

glm::vec4 Table::rgba(double v) const {
  // One position for the four components: the shear-warp general path calls this per sample.
  const double x = position(v);
  if (std::isnan(x) || n == 0) return glm::vec4(0.0f);
  const auto i = std::min(static_cast<int>(x), std::max(n - 2, 0));
  const float* a = values.data() + static_cast<std::size_t>(i) * 4;
  if (n == 1) return {a[0], a[1], a[2], a[3]};
  const auto t = static_cast<float>(x - i);
  return glm::mix(glm::vec4(a[0], a[1], a[2], a[3]), glm::vec4(a[4], a[5], a[6], a[7]), t);
}

double Table::tex_scale() const { return n > 1 && hi > lo ? (n - 1) / ((hi - lo) * n) : 0.0; }

double Table::tex_offset() const { return n > 0 ? 0.5 / n : 0.0; }

namespace {

// A table of `n` entries of f over [lo, hi] (lo > hi: the single point lo).
template <class F>
Table tabulate(int n, int components, double lo, double hi, F&& f) {
  Table t;
  if (!(hi > lo)) hi = lo, n = 1;
  t.n = n, t.components = components, t.lo = lo, t.hi = hi;
  t.values.resize(static_cast<std::size_t>(n * components));
  for (int i = 0; i < n; ++i) {
    const double v = n > 1 ? lo + (hi - lo) * i / (n - 1) : lo;
    f(v, t.values.data() + static_cast<std::size_t>(i * components));
  }
  return t;
}

// [a0, a1] ∩ [r0, r1]; when they do not meet, the point of [r0, r1] nearest to [a0, a1] (every
// value then classifies as that end of the maps, a constant).
std::array<double, 2> intersect(double a0, double a1, double r0, double r1) {
  const double lo = std::max(a0, r0), hi = std::min(a1, r1);
  if (lo <= hi) return {lo, hi};
  const double p = r1 < a0 ? r1 : r0;
  return {p, p};
}

}  // namespace

ChannelTables make_tables(const ChannelView& ch, const RenderParams& p, int n) {
  const Field& f = *ch.field;
  const ColorMap& map = *ch.colormap;
  const PointMap& pm = *ch.point_map;
  const auto range = finite_range(f);
  const auto mrange = finite_mapped_range(f, pm);
  // The map's control points bound where it changes; clamped beyond.
  const double c0 = map.points.empty() ? 0.0 : map.points.front()[0];
  const double c1 = map.points.empty() ? 0.0 : map.points.back()[0];
  const bool band = p.mode == Mode::iso;
  const double width = iso_width(p.iso, f, pm);

  ChannelTables t;
  std::array<double, 2> span;
  if (pm.identity()) {
    double a0 = c0, a1 = c1;
    if (band)
      for (double v : p.iso.values) a0 = std::min(a0, v - width), a1 = std::max(a1, v + width);
    span = intersect(a0, a1, range[0], range[1]);
  } else {
    span = intersect(pm.lo, pm.hi, range[0], range[1]);
    t.mapped = tabulate(n, 1, span[0], span[1],
                        [&](double v, float* out) { *out = static_cast<float>(pm(v)); });
  }
  t.classified = tabulate(n, 4, span[0], span[1], [&](double v, float* out) {
    glm::dvec4 c = classify(map, pm, v);
    if (band) c.a *= iso_band(p.iso, width, pm(v));
    for (int k = 0; k < 4; ++k) out[k] = static_cast<float>(c[k]);
  });
  const auto cspan = intersect(c0, c1, mrange[0], mrange[1]);
  t.colors = tabulate(n, 4, cspan[0], cspan[1], [&](double v, float* out) {
    glm::dvec4 c = map.at(v);
    c.a = std::clamp(c.a, 0.0, 1.0);
    for (int k = 0; k < 4; ++k) out[k] = static_cast<float>(c[k]);
  });
  t.gradient_floor = gradient_floor(f, pm);
  return t;
}

double sharp_fraction(const Field& f, const ColorMap& map, const PointMap& point_map) {
  struct Entry {
    std::uint64_t id;
    ColorMap map;
    PointMap point_map;
    double fraction;
  };
  static std::mutex mutex;
  static std::vector<Entry> cache;
  {
    const std::lock_guard lock(mutex);
    for (const Entry& e : cache)
      if (e.id == f.id && e.map == map && e.point_map == point_map) return e.fraction;
  }
  // The classified table of the channel (over the map's active interval: a narrow map on wide
  // data is resolved), read at each voxel.
  RenderParams composite;
  const Table t = make_tables({&f, &map, &point_map}, composite, 1024).classified;
  const auto opacity = [&](double v) { return std::isnan(v) ? -1.0 : static_cast<double>(t.at(v, 3)); };
  // A grid of about 2^16 voxels, each paired with its next neighbour along every axis.
  const double voxels = static_cast<double>(f.voxel_count());
  const auto stride = static_cast<std::int64_t>(std::max(1.0, std::floor(std::cbrt(voxels / 65536.0))));
  std::int64_t pairs = 0, sharp = 0;
  for (std::int64_t z = 0; z < f.dims[2]; z += stride)
    for (std::int64_t y = 0; y < f.dims[1]; y += stride)
      for (std::int64_t x = 0; x < f.dims[0]; x += stride) {
        const double a = opacity(f.at(x, y, z));
        if (a < 0) continue;
        const std::int64_t next[3][3] = {{x + 1, y, z}, {x, y + 1, z}, {x, y, z + 1}};
        for (int k = 0; k < 3; ++k) {
          if (next[k][k] >= f.dims[static_cast<std::size_t>(k)]) continue;
          const double b = opacity(f.at(next[k][0], next[k][1], next[k][2]));
          if (b < 0 || !(std::max(a, b) > 0)) continue;
          ++pairs;
          if (std::abs(a - b) > kSharpStep) ++sharp;
        }
      }
  const double fraction = pairs > 0 ? static_cast<double>(sharp) / static_cast<double>(pairs) : 0.0;
  const std::lock_guard lock(mutex);
  if (cache.size() >= 32) cache.erase(cache.begin());
  cache.push_back({f.id, map, point_map, fraction});
  return fraction;
}

bool sharp_scene(const RenderInput& input, const RenderParams& p) {
  if (p.mode != Mode::composite) return false;
  for (const ChannelView& c : channel_views(input, p))
    if (sharp_fraction(*c.field, *c.colormap, *c.point_map) > kSharpFraction) return true;
  return false;
}

}  // namespace ivie::sample
