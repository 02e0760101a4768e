// Render parameters' helpers. Depends on: core.
#include "renderer/core/render.h"

#include <algorithm>
#include <cmath>

namespace ivie {

const char* to_string(Mode m) {
  switch (m) {
    case Mode::composite: return "composite";
    case Mode::mip: return "mip";
    case Mode::iso: return "iso";
    case Mode::boundary: return "boundary";
  }
  return "?";
}

double PointMap::operator()(double v) const {
  if (table.empty()) return v;
  if (table.size() == 1 || hi <= lo) return table.front();
  const double x = std::clamp((v - lo) / (hi - lo), 0.0, 1.0) * static_cast<double>(table.size() - 1);
  const auto i = std::min(static_cast<std::size_t>(x), table.size() - 2);
  const double t = x - static_cast<double>(i);
  return table[i] + t * (table[i + 1] - table[i]);
}

}  // namespace ivie
