// Cost models and the choice of motion-frame quality. Depends on: nothing.
#include "server/adaptive/adaptive.h"

#include <algorithm>
#include <array>
#include <cmath>

namespace ivie::adaptive {

void CostModel::observe(double slices, double megapixels, double ms) {
  const double x = slices * megapixels;
  n_ = forget_ * n_ + 1;
  sx_ = forget_ * sx_ + x;
  sxx_ = forget_ * sxx_ + x * x;
  st_ = forget_ * st_ + ms;
  sxt_ = forget_ * sxt_ + x * ms;
}

std::optional<std::pair<double, double>> CostModel::coefficients() const {
  if (n_ <= 0) return std::nullopt;
  const double mx = sx_ / n_, mt = st_ / n_;
  const double var = sxx_ / n_ - mx * mx;
  const double cov = sxt_ / n_ - mx * mt;
  if (var > 1e-9 * std::max(mx * mx, 1e-12) && cov > 0) {
    const double b = cov / var;
    const double a = mt - b * mx;
    if (a >= 0) return std::pair{a, b};
  }
  // With one distinct x the line is not determined. Splitting the time half fixed, half
  // proportional moves the next choice away from x (all-proportional would pick the same x
  // again for ever), and the frame after that pins the line down.
  return std::pair{0.5 * mt, mx > 0 ? 0.5 * mt / mx : 0.0};
}

std::optional<double> CostModel::predict(double slices, double megapixels) const {
  const auto c = coefficients();
  if (!c) return std::nullopt;
  return c->first + c->second * slices * megapixels;
}

Quality choose(const CostModel& model, double render_budget_ms, int full_slices, int width, int height) {
  full_slices = std::max(full_slices, 1);
  const int min_slices = std::min(full_slices, std::max(16, full_slices / 8));
  const auto c = model.coefficients();
  if (!c) return {std::max(min_slices, full_slices / 4), 1.0};
  const auto [a, b] = *c;
  const double mp = static_cast<double>(width) * height * 1e-6;
  // Resolution steps of about 1/sqrt(2) in each direction: each halves the pixel count.
  constexpr std::array<double, 6> kScales = {1.0, 0.707, 0.5, 0.354, 0.25, 0.177};
  for (const double s : kScales) {
    const double per_slice = b * mp * s * s;
    const double fit = per_slice > 0 ? (render_budget_ms - a) / per_slice : full_slices;
    if (fit >= min_slices) return {static_cast<int>(std::min<double>(full_slices, std::floor(fit))), s};
  }
  return {min_slices, kScales.back()};
}

void CostModels::observe_render(const std::string& key, double slices, double megapixels, double ms) {
  const std::lock_guard lock(mutex_);
  render_[key].observe(slices, megapixels, ms);
}

void CostModels::observe_encode(const std::string& format, double megapixels, double ms) {
  if (megapixels <= 0) return;
  const std::lock_guard lock(mutex_);
  auto [it, fresh] = encode_ms_per_mp_.try_emplace(format, ms / megapixels);
  if (!fresh) it->second = 0.8 * it->second + 0.2 * ms / megapixels;
}

Quality CostModels::choose(const std::string& key, const std::string& format, double budget_ms,
                           int full_slices, int width, int height) const {
  const std::lock_guard lock(mutex_);
  const double mp = static_cast<double>(width) * height * 1e-6;
  const auto enc = encode_ms_per_mp_.find(format);
  const double encode_ms = enc == encode_ms_per_mp_.end() ? 0.0 : enc->second * mp;
  // 15% of the budget is left for chain work, HTTP and jitter between frames.
  const double render_budget = std::max(0.0, 0.85 * budget_ms - encode_ms);
  const auto it = render_.find(key);
  return adaptive::choose(it == render_.end() ? CostModel{} : it->second, render_budget, full_slices, width,
                          height);
}

}  // namespace ivie::adaptive
