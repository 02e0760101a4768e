// Boundary histogram: pre-smoothing, gradient threshold, value histogram, smoothing, maxima.
// Depends on: renderer/filters (ops, evaluator), renderer/core (errors), nlohmann-json.
#include "renderer/filters/boundary.h"

#include <algorithm>
#include <cmath>

#include "renderer/core/errors.h"
#include "renderer/filters/evaluator.h"
#include "renderer/filters/ops.h"

namespace ivie::filters {

using I = std::int64_t;
using nlohmann::json;

std::vector<std::pair<double, double>> prominent_maxima(const std::vector<double>& c) {
  std::vector<std::pair<double, double>> out;
  const auto n = static_cast<I>(c.size());
  auto at = [&](I i) { return c[static_cast<std::size_t>(i)]; };
  for (I i = 0; i < n;) {
    I j = i;
    while (j + 1 < n && at(j + 1) == at(i)) ++j;  // plateau [i, j]
    const bool left = i == 0 || at(i - 1) < at(i), right = j == n - 1 || at(j + 1) < at(i);
    if (left && right && !(i == 0 && j == n - 1)) {
      // Prominence: height above the higher of the two lowest points reached on each side
      // before meeting higher ground (or the end).
      const double h = at(i);
      double lmin = h, rmin = h;
      for (I k = i - 1; k >= 0 && at(k) <= h; --k) lmin = std::min(lmin, at(k));
      for (I k = j + 1; k < n && at(k) <= h; ++k) rmin = std::min(rmin, at(k));
      const bool lhigher = i > 0 && std::any_of(c.begin(), c.begin() + i, [&](double v) { return v > h; });
      const bool rhigher = j < n - 1 && std::any_of(c.begin() + j + 1, c.end(), [&](double v) { return v > h; });
      // A side without higher ground does not bound the peak (the highest peak's prominence is
      // its height above the lower of its two sides' minima).
      double base;
      if (lhigher && rhigher) base = std::max(lmin, rmin);
      else if (lhigher) base = lmin;
      else if (rhigher) base = rmin;
      else base = std::min(lmin, rmin);
      out.emplace_back(0.5 * static_cast<double>(i + j), h - base);
    }
    i = j + 1;
  }
  std::stable_sort(out.begin(), out.end(), [](const auto& a, const auto& b) { return a.second > b.second; });
  return out;
}

namespace {

// Trilinear sample of a float field at voxel coordinates, clamped to the volume.
double trilinear(const Field& f, double x, double y, double z) {
  const double p[3] = {x, y, z};
  I i0[3];
  double t[3];
  for (std::size_t a = 0; a < 3; ++a) {
    const double c = std::clamp(p[a], 0.0, static_cast<double>(f.dims[a] - 1));
    i0[a] = std::min<I>(static_cast<I>(c), std::max<I>(f.dims[a] - 2, 0));
    t[a] = c - static_cast<double>(i0[a]);
  }
  const auto s = f.samples<float>();
  double v = 0;
  for (int c = 0; c < 8; ++c) {
    I idx[3];
    double w = 1;
    for (std::size_t a = 0; a < 3; ++a) {
      const bool up = (c >> a) & 1;
      idx[a] = std::min<I>(i0[a] + (up ? 1 : 0), f.dims[a] - 1);
      w *= up ? t[a] : 1 - t[a];
    }
    v += w * s[static_cast<std::size_t>((idx[2] * f.dims[1] + idx[1]) * f.dims[0] + idx[0])];
  }
  return v;
}

// True when |grad| at voxel (i, j, k) is a maximum along the gradient direction (one voxel
// step either way, in index space, sampled trilinearly).
bool ridge(const Field& value, const Field& grad, I i, I j, I k) {
  const Dims& d = value.dims;
  auto at = [&](I x, I y, I z) {
    return static_cast<double>(value.samples<float>()[static_cast<std::size_t>(
        (std::clamp<I>(z, 0, d[2] - 1) * d[1] + std::clamp<I>(y, 0, d[1] - 1)) * d[0] + std::clamp<I>(x, 0, d[0] - 1))]);
  };
  double n[3] = {at(i + 1, j, k) - at(i - 1, j, k), at(i, j + 1, k) - at(i, j - 1, k), at(i, j, k + 1) - at(i, j, k - 1)};
  const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
  if (len <= 0) return false;
  for (double& c : n) c /= len;
  const double g0 = grad.samples<float>()[static_cast<std::size_t>((k * d[1] + j) * d[0] + i)];
  const auto x = static_cast<double>(i), y = static_cast<double>(j), z = static_cast<double>(k);
  return g0 >= trilinear(grad, x + n[0], y + n[1], z + n[2]) && g0 > trilinear(grad, x - n[0], y - n[1], z - n[2]);
}

}  // namespace

BoundaryHistogram boundary_histogram(const Field& field, const BoundaryOptions& o) {
  BoundaryHistogram h;
  h.lo = field.range[0];
  h.hi = field.range[1];
  h.bins = o.bins;
  h.presmooth = o.presmooth;
  h.counts.assign(static_cast<std::size_t>(o.bins), 0.0);
  std::shared_ptr<const Field> smooth;
  if (o.presmooth > 0) {
    Stage g;
    g.op = "gaussian";
    g.params = {{"sigma", {o.presmooth, o.presmooth, o.presmooth}}, {"units", "voxels"}};
    smooth = apply_stage(g, field);
  } else {
    smooth = to_float(std::make_shared<const Field>(field));
  }
  const auto grad = gradient_magnitude(*smooth);
  const auto g = grad->samples<float>();
  const auto v = smooth->samples<float>();
  std::vector<float> sorted;
  auto percentile = [&](double p) {
    if (sorted.empty()) sorted.assign(g.begin(), g.end());
    const auto k = static_cast<std::size_t>(std::floor(p / 100.0 * static_cast<double>(sorted.size() - 1)));
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(k), sorted.end());
    return static_cast<double>(sorted[k]);
  };
  h.threshold = o.percentile ? percentile(o.threshold) : o.threshold;
  // The 99.9th percentile rather than the maximum: one hot pixel does not set the scale.
  if (o.relative > 0) h.threshold = std::max(h.threshold, o.relative * percentile(99.9));
  const double scale = h.hi > h.lo ? o.bins / (h.hi - h.lo) : 0.0;
  std::vector<double> gradient_sums(h.counts.size(), 0.0);
  const Dims& d = field.dims;
  for (std::size_t i = 0; i < g.size(); ++i) {
    if (!(g[i] > h.threshold)) continue;
    if (o.thin && !ridge(*smooth, *grad, static_cast<I>(i) % d[0], (static_cast<I>(i) / d[0]) % d[1],
                         static_cast<I>(i) / (d[0] * d[1])))
      continue;
    const auto b = static_cast<std::size_t>(std::clamp<I>(static_cast<I>((v[i] - h.lo) * scale), 0, o.bins - 1));
    h.counts[b] += 1;
    gradient_sums[b] += g[i];
    ++h.boundary_voxels;
  }
  // Smooth with replicate ends, like the volume Gaussian.
  const auto k = gaussian_kernel(o.smoothing);
  const auto r = static_cast<I>(k.size() / 2);
  auto smooth_curve = [&](const std::vector<double>& c) {
    std::vector<double> out(c.size(), 0.0);
    for (I b = 0; b < o.bins; ++b)
      for (I d = -r; d <= r; ++d)
        out[static_cast<std::size_t>(b)] +=
            k[static_cast<std::size_t>(d + r)] * c[static_cast<std::size_t>(std::clamp<I>(b + d, 0, o.bins - 1))];
    return out;
  };
  h.smoothed = smooth_curve(h.counts);
  const std::vector<double> sums = smooth_curve(gradient_sums);
  const double top = *std::max_element(h.smoothed.begin(), h.smoothed.end());
  h.mean_gradient.assign(h.counts.size(), 0.0);
  for (std::size_t b = 0; b < h.counts.size(); ++b)
    if (top > 0 && h.smoothed[b] >= 0.01 * top) h.mean_gradient[b] = sums[b] / h.smoothed[b];
  const double steepest = *std::max_element(h.mean_gradient.begin(), h.mean_gradient.end());

  // Candidates: the maxima of the counts (large boundaries) and of the mean gradient (steep
  // ones, which a large soft boundary nearby would hide in the counts).
  const double w = (h.hi - h.lo) / o.bins;
  std::vector<IsoValue> candidates;
  for (const auto* curve : {&h.smoothed, &h.mean_gradient}) {
    const auto maxima = prominent_maxima(*curve);
    for (const auto& [pos, prom] : maxima) {
      if (prom <= 0 || prom < o.min_prominence * maxima.front().second) continue;
      const auto b = static_cast<std::size_t>(std::lround(pos));
      IsoValue c{h.lo + (pos + 0.5) * w, prom, h.smoothed[b], h.mean_gradient[b], 0};
      c.score = top > 0 && steepest > 0 ? c.height / top * c.mean_gradient / steepest : 0;
      candidates.push_back(c);
    }
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [](const IsoValue& a, const IsoValue& b) { return a.score > b.score; });
  const double apart = std::max(1.0, 2 * o.smoothing) * w;
  for (const IsoValue& c : candidates)
    if (std::none_of(h.iso_values.begin(), h.iso_values.end(),
                     [&](const IsoValue& kept) { return std::abs(kept.value - c.value) <= apart; }))
      h.iso_values.push_back(c);
  return h;
}

std::vector<BoundaryHistogram> boundary_histograms(const Field& field, const BoundaryOptions& options,
                                                   const std::vector<double>& presmooth_sigmas) {
  std::vector<BoundaryHistogram> out;
  for (double s : presmooth_sigmas) {
    BoundaryOptions o = options;
    o.presmooth = s;
    out.push_back(boundary_histogram(field, o));
  }
  return out;
}

BoundaryOptions parse_boundary_options(const json& j, const std::string& field) {
  BoundaryOptions o;
  if (!j.is_object()) throw field_error(field, "must be an object");
  auto num = [&](const char* key, double& out, double lo, double hi) {
    if (!j.contains(key)) return;
    const json& v = j.at(key);
    if (!v.is_number() || !std::isfinite(v.get<double>()) || v.get<double>() < lo || v.get<double>() > hi)
      throw field_error(field + "." + key, "must be a number in [" + json(lo).dump() + ", " + json(hi).dump() + "]");
    out = v.get<double>();
  };
  for (auto it = j.begin(); it != j.end(); ++it) {
    static const std::vector<std::string> keys = {"threshold", "percentile",     "bins",     "smoothing",
                                                  "presmooth", "min_prominence", "relative", "thin"};
    if (std::find(keys.begin(), keys.end(), it.key()) == keys.end()) throw field_error(field + "." + it.key(), "unknown key");
  }
  if (j.contains("percentile")) {
    if (!j["percentile"].is_boolean()) throw field_error(field + ".percentile", "must be true or false");
    o.percentile = j["percentile"].get<bool>();
  }
  if (j.contains("thin")) {
    if (!j["thin"].is_boolean()) throw field_error(field + ".thin", "must be true or false");
    o.thin = j["thin"].get<bool>();
  }
  num("threshold", o.threshold, 0, o.percentile ? 100 : 1e30);
  double bins = o.bins;
  num("bins", bins, 2, 65536);
  if (bins != std::floor(bins)) throw field_error(field + ".bins", "must be an integer");
  o.bins = static_cast<int>(bins);
  num("smoothing", o.smoothing, 0, 64);
  num("presmooth", o.presmooth, 0, 32);
  num("min_prominence", o.min_prominence, 0, 1);
  num("relative", o.relative, 0, 1);
  return o;
}

json to_json(const BoundaryOptions& o) {
  return {{"threshold", o.threshold}, {"percentile", o.percentile},   {"bins", o.bins},
          {"smoothing", o.smoothing}, {"presmooth", o.presmooth}, {"min_prominence", o.min_prominence},
          {"relative", o.relative},   {"thin", o.thin}};
}

json to_json(const BoundaryHistogram& h) {
  json iso = json::array();
  for (const auto& v : h.iso_values)
    iso.push_back({{"value", v.value},
                   {"prominence", v.prominence},
                   {"height", v.height},
                   {"mean_gradient", v.mean_gradient},
                   {"score", v.score}});
  return {{"lo", h.lo},
          {"hi", h.hi},
          {"bins", h.bins},
          {"presmooth", h.presmooth},
          {"threshold", h.threshold},
          {"boundary_voxels", h.boundary_voxels},
          {"counts", h.counts},
          {"smoothed", h.smoothed},
          {"mean_gradient", h.mean_gradient},
          {"iso_values", iso}};
}

}  // namespace ivie::filters
