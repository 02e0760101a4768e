// Piecewise-linear colour map. Depends on: GLM.
#include "renderer/core/colormap.h"

#include <algorithm>
#include <cmath>

namespace ivie {

glm::dvec4 ColorMap::at(double value) const {
  // NaN compares false with every point: upper_bound would answer end() and read past it.
  // Transparent, as the sample model classifies it (renderer/sample).
  if (points.empty() || std::isnan(value)) return glm::dvec4(0.0);
  auto rgba = [](const std::array<double, 5>& p) { return glm::dvec4(p[1], p[2], p[3], p[4]); };
  if (value <= points.front()[0]) return rgba(points.front());
  if (value >= points.back()[0]) return rgba(points.back());
  auto hi = std::upper_bound(points.begin(), points.end(), value,
                             [](double v, const std::array<double, 5>& p) { return v < p[0]; });
  auto lo = hi - 1;
  const double span = (*hi)[0] - (*lo)[0];
  const double t = span > 0 ? (value - (*lo)[0]) / span : 1.0;
  return glm::mix(rgba(*lo), rgba(*hi), t);
}

bool ColorMap::opaque_range(double& lo, double& hi) const {
  bool any = false;
  const std::size_t n = points.size();
  for (std::size_t i = 0; i < n; ++i) {
    if (points[i][4] <= 0.0) continue;
    // A non-zero point makes the segments on both sides non-zero, and the clamped ends infinite.
    const double left = i == 0 ? -HUGE_VAL : points[i - 1][0];
    const double right = i + 1 == n ? HUGE_VAL : points[i + 1][0];
    lo = any ? std::min(lo, left) : left;
    hi = any ? std::max(hi, right) : right;
    any = true;
  }
  return any;
}

}  // namespace ivie
