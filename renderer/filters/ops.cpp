// Operators bound to their input: parameter decoding, halos, point operations with their
// statistics, bleach-correction estimate, and the dispatch to the region kernels.
// Depends on: renderer/filters (chain, kernels, parallel), renderer/core (errors).
#include "renderer/filters/ops.h"

#include <algorithm>
#include <cassert>
#include <cmath>

#include "renderer/core/errors.h"
#include "renderer/filters/kernels.h"
#include "renderer/filters/parallel.h"
#include "renderer/filters/scratch.h"

namespace ivie::filters {

using I = std::int64_t;
using nlohmann::json;

bool Region::contains(const Region& r) const {
  for (int a = 0; a < 3; ++a)
    if (r.lo[static_cast<std::size_t>(a)] < lo[static_cast<std::size_t>(a)] ||
        r.hi[static_cast<std::size_t>(a)] > hi[static_cast<std::size_t>(a)])
      return false;
  return true;
}

Region whole_region(const Dims& dims) { return Region{{0, 0, 0}, {dims[0], dims[1], dims[2]}}; }

Region grow(const Region& r, const Index3& halo, const Dims& dims) {
  Region g;
  for (std::size_t a = 0; a < 3; ++a) {
    g.lo[a] = std::max<I>(0, r.lo[a] - halo[a]);
    g.hi[a] = std::min<I>(dims[a], r.hi[a] + halo[a]);
  }
  return g;
}

std::vector<float> gaussian_kernel(double sigma) {
  const auto radius = static_cast<I>(std::ceil(4.0 * sigma));
  std::vector<double> k(static_cast<std::size_t>(2 * radius + 1), 1.0);
  double sum = 0;
  for (I i = -radius; i <= radius; ++i) {
    const double w = sigma > 0 ? std::exp(-0.5 * static_cast<double>(i * i) / (sigma * sigma)) : 1.0;
    k[static_cast<std::size_t>(i + radius)] = w;
    sum += w;
  }
  std::vector<float> out;
  for (double w : k) out.push_back(static_cast<float>(w / sum));
  return out;
}

namespace {

// Statistics a point operation takes from its input values (weighted).
PointStats point_stats(const Stage& stage, std::span<const float> values, std::span<const double> weights) {
  PointStats st;
  if (!needs_input_statistics(stage.op)) return st;
  // NaN samples are left out, as the histogram leaves them out (renderer/sample): one would make
  // the range NaN and fall in no bin.
  auto weight = [&](std::size_t i) {
    return std::isnan(values[i]) ? 0.0 : weights.empty() ? 1.0 : weights[i];
  };
  bool any = false;
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (weight(i) <= 0) continue;
    st.lo = any ? std::min<double>(st.lo, values[i]) : values[i];
    st.hi = any ? std::max<double>(st.hi, values[i]) : values[i];
    any = true;
  }
  if (stage.op == "equalize" && st.hi > st.lo) {
    const int bins = stage.params["bins"].get<int>();
    std::vector<double> hist(static_cast<std::size_t>(bins), 0.0);
    const double scale = bins / (st.hi - st.lo);
    double total = 0;
    for (std::size_t i = 0; i < values.size(); ++i) {
      if (weight(i) <= 0) continue;
      const auto b = std::clamp<I>(static_cast<I>((values[i] - st.lo) * scale), 0, bins - 1);
      hist[static_cast<std::size_t>(b)] += weight(i);
      total += weight(i);
    }
    st.cdf.assign(static_cast<std::size_t>(bins) + 1, 0.0);
    for (int b = 0; b < bins; ++b)
      st.cdf[static_cast<std::size_t>(b) + 1] = st.cdf[static_cast<std::size_t>(b)] + hist[static_cast<std::size_t>(b)] / total;
  }
  return st;
}

// Maps values in place through a point operation with the given statistics.
void map_point(const Stage& stage, const PointStats& st, std::span<float> values) {
  const json& p = stage.params;
  if (stage.op == "intensity_table") {
    std::vector<double> xs, ys;
    for (const auto& pt : p["points"]) {
      xs.push_back(pt[0].get<double>());
      ys.push_back(pt[1].get<double>());
    }
    for (float& v : values) {
      if (std::isnan(v)) continue;  // NaN stays NaN (transparent), as through every point map
      const auto it = std::upper_bound(xs.begin(), xs.end(), static_cast<double>(v));
      if (it == xs.begin()) v = static_cast<float>(ys.front());
      else if (it == xs.end()) v = static_cast<float>(ys.back());
      else {
        const auto i = static_cast<std::size_t>(it - xs.begin());
        const double t = (v - xs[i - 1]) / (xs[i] - xs[i - 1]);
        v = static_cast<float>(ys[i - 1] + t * (ys[i] - ys[i - 1]));
      }
    }
  } else if (stage.op == "window") {
    const double w = p["width"].get<double>(), lo = p["center"].get<double>() - 0.5 * w;
    for (float& v : values) v = static_cast<float>(std::clamp((v - lo) / w, 0.0, 1.0));
  } else if (stage.op == "gamma") {
    if (st.hi <= st.lo) return;
    const double g = p["gamma"].get<double>(), span = st.hi - st.lo;
    for (float& v : values) v = static_cast<float>(st.lo + span * std::pow(std::clamp((v - st.lo) / span, 0.0, 1.0), g));
  } else if (stage.op == "equalize") {
    if (st.hi <= st.lo) return;
    const auto bins = static_cast<double>(st.cdf.size() - 1), span = st.hi - st.lo;
    for (float& v : values) {
      if (std::isnan(v)) continue;  // no entry of the table: it would index any
      const double x = std::clamp((v - st.lo) / span, 0.0, 1.0) * bins;
      const auto b = std::min(static_cast<std::size_t>(x), st.cdf.size() - 2);
      const double t = x - static_cast<double>(b);
      v = static_cast<float>(st.lo + span * (st.cdf[b] + t * (st.cdf[b + 1] - st.cdf[b])));
    }
  } else {
    assert(false && "filters::map_point(): not a point operation");
  }
}

std::array<double, 3> sigma_voxels(const Stage& stage, std::size_t index, const Spacing& spacing) {
  std::array<double, 3> s{};
  const bool physical = stage.params["units"] == "physical";
  for (std::size_t a = 0; a < 3; ++a) {
    s[a] = stage.params["sigma"][a].get<double>() / (physical ? spacing[a] : 1.0);
    if (s[a] > 32)
      throw field_error("transfer.chain[" + std::to_string(index) + "].sigma",
                        "is " + std::to_string(s[a]) + " voxels on axis " + std::to_string(a) +
                            " for this volume's spacing; at most 32");
  }
  return s;
}

}  // namespace

void apply_point_op(const Stage& stage, std::span<float> values, std::span<const double> weights) {
  assert((weights.empty() || weights.size() == values.size()) && "filters::apply_point_op(): weights mismatch");
  map_point(stage, point_stats(stage, values, weights), values);
}

double otsu_threshold(std::span<const float> samples) {
  if (samples.empty()) return 0;
  const auto [mn, mx] = std::minmax_element(samples.begin(), samples.end());
  const double lo = *mn, hi = *mx;
  if (hi <= lo) return lo;
  constexpr int bins = 256;
  std::vector<double> hist(bins, 0.0);
  for (float v : samples) hist[static_cast<std::size_t>(std::clamp<I>(static_cast<I>((v - lo) / (hi - lo) * bins), 0, bins - 1))] += 1;
  double total_mean = 0;
  for (int b = 0; b < bins; ++b) total_mean += (b + 0.5) * hist[static_cast<std::size_t>(b)];
  const auto n = static_cast<double>(samples.size());
  total_mean /= n;
  double w0 = 0, sum0 = 0, best = -1;
  int best_bin = 0;
  for (int b = 0; b < bins - 1; ++b) {
    w0 += hist[static_cast<std::size_t>(b)] / n;
    sum0 += (b + 0.5) * hist[static_cast<std::size_t>(b)] / n;
    if (w0 <= 0 || w0 >= 1) continue;
    const double m0 = sum0 / w0, m1 = (total_mean - sum0) / (1 - w0);
    const double between = w0 * (1 - w0) * (m0 - m1) * (m0 - m1);
    if (between > best) {
      best = between;
      best_bin = b;
    }
  }
  return lo + (best_bin + 1) * (hi - lo) / bins;
}

std::vector<double> bleach_gains(std::span<const float> samples, const Dims& dims, double& background) {
  const auto nz = static_cast<std::size_t>(dims[2]);
  const auto slice = static_cast<std::size_t>(dims[0] * dims[1]);
  std::vector<double> gains(nz, 1.0);
  const double t = otsu_threshold(samples);
  double bg_sum = 0, bg_n = 0;
  for (float v : samples)
    if (v <= t) {
      bg_sum += v;
      bg_n += 1;
    }
  background = bg_n > 0 ? bg_sum / bg_n : 0;
  // The foreground threshold follows the decay being estimated, so the dim foreground of deep
  // slices is neither lost nor counted as background: four rounds of (per-slice thresholds,
  // background and foreground means, log-linear fit).
  double slope = 0;
  const double min_count = std::max(8.0, 1e-3 * static_cast<double>(slice));
  for (int round = 0; round < 4; ++round) {
    double sw = 0, sz = 0, sy = 0, szz = 0, szy = 0;
    std::vector<double> fg_sum(nz, 0.0), fg_n(nz, 0.0);
    bg_sum = bg_n = 0;
    for (std::size_t z = 0; z < nz; ++z) {
      const double tz = background + (t - background) * std::exp(slope * static_cast<double>(z));
      for (std::size_t i = z * slice; i < (z + 1) * slice; ++i)
        if (samples[i] > tz) {
          fg_sum[z] += samples[i];
          fg_n[z] += 1;
        } else {
          bg_sum += samples[i];
          bg_n += 1;
        }
    }
    if (bg_n > 0) background = bg_sum / bg_n;
    for (std::size_t z = 0; z < nz; ++z) {
      const double count = fg_n[z], sum = fg_sum[z] - count * background;
      if (count < min_count || sum <= 0) continue;
      const double y = std::log(sum / count), zz = static_cast<double>(z);
      sw += count;
      sz += count * zz;
      sy += count * y;
      szz += count * zz * zz;
      szy += count * zz * y;
    }
    const double det = sw * szz - sz * sz;
    if (sw <= 0 || det <= 1e-12 * sw * sw) return gains;  // fewer than two usable slices
    slope = (sw * szy - sz * sy) / det;
  }
  for (std::size_t z = 0; z < nz; ++z) gains[z] = std::exp(-slope * static_cast<double>(z));
  return gains;
}

Operator::Operator(const Stage& stage, std::size_t index, const Dims& dims, const Spacing& spacing)
    : op_(stage.op), stage_(stage), dims_(dims), spacing_(spacing) {
  const json& p = stage.params;
  auto cube = [&](I r) { halo_ = {r, r, r}; };
  if (op_ == "convolve") {
    const int s = p["size"].get<int>();
    cube(s / 2);
    // A convolution is a correlation with the mirrored mask.
    for (const auto& w : p["mask"]) mask_.push_back(w.get<float>());
    std::reverse(mask_.begin(), mask_.end());
  } else if (op_ == "mean" || op_ == "dilate" || op_ == "erode" || op_ == "median") {
    const int s = p["size"].get<int>();
    cube(s / 2);
    for (auto& k : kernels_) k.assign(static_cast<std::size_t>(s), 1.0f / static_cast<float>(s));
  } else if (op_ == "gaussian" || op_ == "unsharp") {
    const auto s = sigma_voxels(stage, index, spacing);
    for (std::size_t a = 0; a < 3; ++a) {
      kernels_[a] = gaussian_kernel(s[a]);
      halo_[a] = static_cast<I>(kernels_[a].size() / 2);
    }
  } else if (op_ == "laplacian" || op_ == "sharpen" || op_ == "gradient_magnitude" || op_ == "gradient_threshold") {
    cube(1);
  } else if (op_ == "diffusion") {
    cube(p["iterations"].get<int>());
  }
}

bool Operator::needs_whole_input() const { return needs_input_statistics(op_) || op_ == "bleach_correction"; }

void Operator::prepare(std::span<const float> whole_input) {
  assert(static_cast<I>(whole_input.size()) == dims_[0] * dims_[1] * dims_[2] &&
         "filters::Operator::prepare(): not the whole input");
  if (op_ == "bleach_correction") slice_gain_ = bleach_gains(whole_input, dims_, background_);
  else point_stats_ = point_stats(stage_, whole_input, {});
  prepared_ = true;
}

void Operator::apply(const BlockView& in, const Region& out, float* dst) const {
  assert(in.region.contains(grow(out, halo_, dims_)) && "filters::Operator::apply(): input block misses the halo");
  assert((!needs_whole_input() || prepared_) && "filters::Operator::apply(): prepare() was not called");
  const json& p = stage_.params;
  using detail::Reduce;
  if (op_kind(op_) == OpKind::point) {
    detail::copy_region(in, out, dst);
    const std::size_t n = static_cast<std::size_t>(out.count());
    parallel_for(0, static_cast<I>(n), [&](I a, I b) {
      map_point(stage_, point_stats_, std::span<float>(dst + a, static_cast<std::size_t>(b - a)));
    });
  } else if (op_ == "bleach_correction") {
    detail::copy_region(in, out, dst);
    const I slice = out.extent(0) * out.extent(1);
    const auto bg = static_cast<float>(background_);
    parallel_for(out.lo[2], out.hi[2], [&](I z0, I z1) {
      for (I z = z0; z < z1; ++z) {
        const auto g = static_cast<float>(slice_gain_[static_cast<std::size_t>(z)]);
        float* s = dst + (z - out.lo[2]) * slice;
        for (I i = 0; i < slice; ++i) s[i] = bg + (s[i] - bg) * g;
      }
    });
  } else if (op_ == "convolve") {
    detail::correlate(in, dims_, out, dst, mask_, p["size"].get<int>());
  } else if (op_ == "mean" || op_ == "gaussian") {
    detail::separable(in, dims_, out, dst, kernels_, Reduce::sum);
  } else if (op_ == "dilate" || op_ == "erode") {
    detail::separable(in, dims_, out, dst, kernels_, op_ == "dilate" ? Reduce::max : Reduce::min);
  } else if (op_ == "median") {
    detail::median(in, dims_, out, dst, p["size"].get<int>());
  } else if (op_ == "laplacian" || op_ == "sharpen") {
    detail::laplacian(in, dims_, out, dst, op_ == "sharpen");
  } else if (op_ == "gradient_magnitude") {
    detail::gradient(in, dims_, spacing_, out, dst);
  } else if (op_ == "gradient_threshold") {
    detail::gradient(in, dims_, spacing_, out, dst, p["threshold"].get<double>());
  } else if (op_ == "unsharp") {
    detail::separable(in, dims_, out, dst, kernels_, Reduce::sum);
    const auto n = static_cast<std::size_t>(out.count());
    Scratch g(n);
    detail::copy_region(in, out, g.data());
    const auto gamma = static_cast<float>(p["gamma"].get<double>());
    const float* gv = g.data();
    parallel_for(0, static_cast<I>(n), [&](I a, I b) {
      for (I i = a; i < b; ++i) dst[i] = gv[i] + gamma * (gv[i] - dst[i]);
    });
  } else if (op_ == "diffusion") {
    detail::diffusion(in, dims_, out, dst, p["kappa"].get<double>(), p["iterations"].get<int>(), p["step"].get<double>());
  } else {
    assert(false && "filters::Operator::apply(): unknown operator");
  }
}

}  // namespace ivie::filters
