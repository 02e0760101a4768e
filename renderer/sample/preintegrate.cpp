// Pre-integrated segment tables. Depends on: renderer/sample.
#include "renderer/sample/preintegrate.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace ivie::sample {

double SegmentTable::position(double v) const {
  if (std::isnan(v)) return std::nan("");
  if (n <= 1 || !(hi > lo)) return 0.0;
  const double x = (std::clamp(v, lo, hi) - lo) / (hi - lo) * (n - 1);
  return std::clamp(x, 0.0, static_cast<double>(n - 1));
}

glm::vec4 SegmentTable::entry(double f, double b) const {
  assert(n >= 2 && "sample::SegmentTable::entry(): the table is not built");
  glm::vec4 e;
  segment_entry(values.data(), n, position(f), position(b), &e[0]);
  return e;
}

glm::dvec4 SegmentTable::segment(double f, double b, double d) const {
  if (std::isnan(f) || std::isnan(b) || n == 0) return glm::dvec4(0.0);
  // Entry positions, unclamped (the cut needs where the segment leaves the table) but finite:
  // ±Inf and huge values stay far beyond the ends.
  const double top = n - 1, far = 1e30;
  const double scale = hi > lo ? top / (hi - lo) : 0.0;
  auto at = [&](double v) { return std::clamp((v - lo) * scale, -far, far); };
  double pieces[3][3];
  const int count = cut_segment(at(f), at(b), top, pieces);
  glm::dvec3 color(0.0), fallback(0.0);
  double transmit = 1.0;
  for (int k = 0; k < count; ++k) {
    glm::vec4 e;
    segment_entry(values.data(), n, pieces[k][0], pieces[k][1], &e[0]);
    const double a = segment_opacity(e.a, pieces[k][2] * d);
    color += transmit * a * glm::dvec3(e);
    transmit *= 1.0 - a;
    if (k == 0 || a > 0) fallback = glm::dvec3(e);
  }
  const double alpha = 1.0 - transmit;
  return {alpha > 0 ? color / alpha : fallback, alpha};
}

std::shared_ptr<const SegmentTable> SegmentCache::get(const Table& classified, double length,
                                                      double tolerance) {
  auto best = entries_.end();
  double best_ratio = HUGE_VAL;
  for (auto it = entries_.begin(); it != entries_.end(); ++it) {
    const double ratio = std::max(it->second->length / length, length / it->second->length);
    if (ratio <= tolerance * (1 + 1e-12) && ratio < best_ratio && it->first == classified)
      best = it, best_ratio = ratio;
  }
  if (best != entries_.end()) {
    std::rotate(best, best + 1, entries_.end());  // most recent last
    return entries_.back().second;
  }
  if (entries_.size() >= capacity_) entries_.erase(entries_.begin());
  entries_.emplace_back(classified,
                        std::make_shared<const SegmentTable>(pre_integrate(classified, length)));
  return entries_.back().second;
}

glm::dvec4 mix_segment(std::span<const SegmentChannel> channels, double units, const glm::dvec3& l,
                       const Shading& shading) {
  Mixer mix;
  for (const SegmentChannel& c : channels) {
    const glm::dvec4 s = c.segments->segment(c.front, c.back, units);
    if (!(s.a > 0)) continue;
    glm::dvec3 rgb(s);
    if (shading.enabled) {
      const double af = c.classified->at(c.front, 3), ab = c.classified->at(c.back, 3);
      const double wf = af + ab > 0 ? af / (af + ab) : 0.5;
      rgb = wf * shade(rgb, c.g_front, l, shading, c.gradient_floor) +
            (1 - wf) * shade(rgb, c.g_back, l, shading, c.gradient_floor);
    }
    mix.add(rgb, s.a);
  }
  return mix.result();
}

namespace {

// The classification table as functions of its fractional entry index x: the extinction s(x)
// and the emission s(x)·c(x) (linear between entries), with their integrals from 0 to x.
class Integrals {
 public:
  explicit Integrals(const Table& t) : n_(static_cast<std::size_t>(std::max(t.n, 1))) {
    s_.resize(n_);
    sc_.resize(n_);
    for (std::size_t i = 0; i < n_; ++i) {
      const float* e = t.values.data() + i * 4;
      const double s = std::min(-transmittance_log(static_cast<double>(e[3])), kMaxExtinction);
      s_[i] = s;
      sc_[i] = glm::dvec3(e[0], e[1], e[2]);
    }
    // Prefix integrals per entry interval: s linear, s·c the product of two linear functions
    // (Simpson's rule is exact for it).
    ps_.assign(n_, 0.0);
    psc_.assign(n_, glm::dvec3(0.0));
    for (std::size_t k = 1; k < n_; ++k) {
      ps_[k] = ps_[k - 1] + 0.5 * (s_[k - 1] + s_[k]);
      psc_[k] = psc_[k - 1] + interval_emission(k - 1, 1.0);
    }
  }
  double extinction(double x) const {
    const auto [i, t] = split(x);
    return i + 1 < n_ ? s_[i] + t * (s_[i + 1] - s_[i]) : s_[i];
  }
  glm::dvec3 colour(double x) const {
    const auto [i, t] = split(x);
    return i + 1 < n_ ? glm::mix(sc_[i], sc_[i + 1], t) : sc_[i];
  }
  glm::dvec3 emission(double x) const { return extinction(x) * colour(x); }
  double integral_extinction(double x) const {
    const auto [i, t] = split(x);
    if (i + 1 >= n_) return ps_[i];
    return ps_[i] + s_[i] * t + 0.5 * (s_[i + 1] - s_[i]) * t * t;
  }
  glm::dvec3 integral_emission(double x) const {
    const auto [i, t] = split(x);
    if (i + 1 >= n_) return psc_[i];
    return psc_[i] + interval_emission(i, t);
  }

 private:
  // ∫_0^t s(i + u)·c(i + u) du for t in [0, 1].
  glm::dvec3 interval_emission(std::size_t k, double t) const {
    const double s0 = s_[k], ds = s_[k + 1] - s_[k];
    const glm::dvec3 c0 = sc_[k], dc = sc_[k + 1] - sc_[k];
    return s0 * c0 * t + (s0 * dc + ds * c0) * (t * t / 2) + ds * dc * (t * t * t / 3);
  }
  std::pair<std::size_t, double> split(double x) const {
    x = std::clamp(x, 0.0, static_cast<double>(n_ - 1));
    const auto i = std::min(static_cast<std::size_t>(x), n_ - 1);
    return {i, x - static_cast<double>(i)};
  }
  std::size_t n_;
  std::vector<double> s_, ps_;
  std::vector<glm::dvec3> sc_, psc_;  // sc_ holds the colour c; psc_ the prefix of s·c
};

}  // namespace

SegmentTable pre_integrate(const Table& classified, double length, int n) {
  SegmentTable t;
  // At least 2 x 2 entries, so that a reader can always interpolate; a table of one value
  // (constant classification) gives equal entries and position() 0.
  const bool spans = classified.n > 1 && classified.hi > classified.lo;
  t.n = std::max(n, 2);
  t.lo = classified.lo, t.hi = spans ? classified.hi : classified.lo;
  t.length = length;
  t.values.resize(static_cast<std::size_t>(t.n) * t.n * 4);
  if (classified.n == 0) return t;
  const Integrals in(classified);
  // Entry i of this table is fractional entry i·scale of the classification table.
  const double scale = spans ? (classified.n - 1) / static_cast<double>(t.n - 1) : 0.0;
  for (int bi = 0; bi < t.n; ++bi)
    for (int fi = 0; fi < t.n; ++fi) {
      const double xf = fi * scale, xb = bi * scale;
      // The segment's optical depth: the mean extinction times the length.
      const double mean_s =
          std::abs(xb - xf) > 1e-9
              ? (in.integral_extinction(xb) - in.integral_extinction(xf)) / (xb - xf)
              : in.extinction(xf);
      // Sub-segments, each with its exact mean extinction and emission, composited front to
      // back: enough that the attenuation inside the segment orders its colours (16 per unit of
      // optical depth), no more than a quarter of the entries the segment crosses.
      const int crossed = std::abs(bi - fi);
      const int k_sub = std::clamp(static_cast<int>(std::ceil(16.0 * mean_s * length)), 1,
                                   std::min(64, 1 + crossed / 4));
      glm::dvec3 color(0.0), emitted(0.0);
      double transmit = 1.0, sum_s = 0.0;
      const double dx = (xb - xf) / k_sub;
      const bool flat = std::abs(dx) <= 1e-9;
      double s0 = flat ? 0.0 : in.integral_extinction(xf);
      glm::dvec3 e0 = flat ? glm::dvec3(0.0) : in.integral_emission(xf);
      for (int k = 0; k < k_sub; ++k) {
        double s;
        glm::dvec3 sc;
        if (flat) {
          s = in.extinction(xf);
          sc = in.emission(xf);
        } else {
          const double x1 = xf + dx * (k + 1);
          const double s1 = in.integral_extinction(x1);
          const glm::dvec3 e1 = in.integral_emission(x1);
          s = (s1 - s0) / dx, sc = (e1 - e0) / dx;
          s0 = s1, e0 = e1;
        }
        const double a = segment_opacity(s, length / k_sub);
        if (s > 0) color += transmit * a * (sc / s);
        emitted += sc;
        sum_s += s;
        transmit *= 1.0 - a;
      }
      const double alpha = 1.0 - transmit;
      // The colour per unit of opacity; where the opacity underflows, the emission-weighted
      // colour (its limit); where nothing is emitted, the colour at the segment's middle (so that
      // interpolating toward a visible entry does not darken it).
      const glm::dvec3 c = alpha > 1e-12 ? color / alpha
                           : sum_s > 0   ? emitted / sum_s
                                         : in.colour(0.5 * (xf + xb));
      float* e = t.values.data() + (static_cast<std::size_t>(bi) * t.n + fi) * 4;
      for (int q = 0; q < 3; ++q) e[q] = static_cast<float>(std::clamp(c[q], 0.0, 1.0));
      e[3] = static_cast<float>(mean_s);
    }
  return t;
}

double segment_table_length(double d) {
  if (!(d > 0) || !std::isfinite(d)) return 1.0;
  return std::exp2(std::round(8.0 * std::log2(d)) / 8.0);
}

}  // namespace ivie::sample
