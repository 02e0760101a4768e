// Cost models and the choice of motion-frame quality. Depends on: nothing.
#include "server/adaptive/adaptive.h"

#include <algorithm>
#include <cmath>

namespace ivie::adaptive {

void CostModel::observe(double slices, double megapixels, double ms) {
  const double x = slices * megapixels;
  const auto p = predict(slices, megapixels);
  const bool spike = p && points_.size() >= 2 && ms > 3 * *p + 5;
  if (spike && !last_was_spike_) {
    last_was_spike_ = true;
    return;
  }
  last_was_spike_ = false;
  points_.emplace_back(x, ms);
  while (points_.size() > window_) points_.pop_front();
}

std::optional<std::pair<double, double>> CostModel::coefficients() const {
  if (points_.empty()) return std::nullopt;
  double sx = 0, st = 0;
  for (const auto& [x, t] : points_) sx += x, st += t;
  const double n = static_cast<double>(points_.size());
  const double mx = sx / n, mt = st / n;
  double var = 0, cov = 0;
  for (const auto& [x, t] : points_) var += (x - mx) * (x - mx), cov += (x - mx) * (t - mt);
  if (var > 1e-9 * std::max(mx * mx, 1e-12) && cov > 0) {
    const double b = cov / var;
    const double a = mt - b * mx;
    if (a >= 0) return std::pair{a, b};
    // A negative overhead is noise: the line through the origin and the mean instead.
    if (mx > 0) return std::pair{0.0, mt / mx};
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

double FrameCost::predict(int slices, double scale) const {
  const double mp = megapixels * scale * scale;
  const double d = draw.predict(slices, mp).value_or(0.0);
  if (!upscaled) return d + readback_per_mp * mp + encode_ms * scale * scale;
  return d + readback_per_mp * mp + encode_ms + (scale < 1 ? upscale_ms : 0.0);
}

int min_slices(int full_slices) { return std::min(full_slices, std::max(16, full_slices / 8)); }

Quality choose(const FrameCost& cost, double budget_ms, int full_slices) {
  full_slices = std::max(full_slices, 1);
  const int least = min_slices(full_slices);
  const auto c = cost.draw.coefficients();
  if (!c) return {std::max(least, full_slices / 4), 1.0};
  // The slices that fit at each scale (the time is linear in the slice count at a fixed scale).
  auto fit = [&](double s) {
    const double fixed = cost.predict(0, s);
    const double per_slice = cost.predict(1, s) - fixed;
    if (per_slice <= 0) return fixed <= budget_ms ? full_slices : 0;
    return static_cast<int>(
        std::clamp(std::floor((budget_ms - fixed) / per_slice), 0.0, double(full_slices)));
  };
  // Slices first (the order): at the highest resolution where at least `least` slices
  // fit, as many as fit.
  for (const double s : kScales)
    if (fit(s) >= least) return {fit(s), s};
  return {least, std::end(kScales)[-1]};
}

namespace {
void ewma(std::map<std::string, double>& m, const std::string& key, double v) {
  auto [it, fresh] = m.try_emplace(key, v);
  if (!fresh) it->second = 0.7 * it->second + 0.3 * v;
}
double get(const std::map<std::string, double>& m, const std::string& key) {
  const auto it = m.find(key);
  return it == m.end() ? 0.0 : it->second;
}
}  // namespace

void CostModels::observe(const std::string& key, const std::string& format, const Measured& m) {
  if (m.render_mp <= 0 || m.out_mp <= 0) return;
  const std::lock_guard lock(mutex_);
  draw_[key].observe(m.slices, m.render_mp, m.draw_ms);
  ewma(per_mp_, "readback|" + key, m.readback_ms / m.render_mp);
  ewma(per_mp_, "encode|" + format, m.encode_ms / m.out_mp);
  if (m.render_mp < m.out_mp) ewma(per_mp_, "upscale", m.upscale_ms / m.out_mp);
}

void CostModels::observe_full(const std::string& key, int axis, int slices) {
  const std::lock_guard lock(mutex_);
  full_[key + "|" + std::to_string(axis)] = slices;
}

int CostModels::full_slices(const std::string& key, int axis, int estimate) const {
  const std::lock_guard lock(mutex_);
  const auto it = full_.find(key + "|" + std::to_string(axis));
  return it == full_.end() ? estimate : it->second;
}

Quality CostModels::choose(const std::string& key, const std::string& format, double budget_ms,
                           int full_slices, int width, int height, bool upscaled) const {
  const std::lock_guard lock(mutex_);
  FrameCost cost;
  cost.upscaled = upscaled;
  cost.megapixels = static_cast<double>(width) * height * 1e-6;
  if (const auto it = draw_.find(key); it != draw_.end()) cost.draw = it->second;
  cost.readback_per_mp = get(per_mp_, "readback|" + key);
  cost.encode_ms = get(per_mp_, "encode|" + format) * cost.megapixels;
  cost.upscale_ms = get(per_mp_, "upscale") * cost.megapixels;
  // 10% of the budget is left for HTTP and jitter between frames.
  return adaptive::choose(cost, 0.9 * budget_ms, full_slices);
}

}  // namespace ivie::adaptive
