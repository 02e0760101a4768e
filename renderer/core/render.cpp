// Render parameters' helpers. Depends on: core.
#include "renderer/core/render.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace ivie {

const char* to_string(Mode m) {
  switch (m) {
    case Mode::composite: return "composite";
    case Mode::mip: return "mip";
    case Mode::iso: return "iso";
    case Mode::boundary: return "boundary";
    case Mode::minip: return "minip";
    case Mode::average: return "average";
    case Mode::isosurface: return "isosurface";
  }
  return "?";
}

double PointMap::operator()(double v) const {
  // NaN stays NaN (the colour map makes it transparent): it would index the table as any size.
  if (table.empty() || std::isnan(v)) return v;
  if (table.size() == 1 || hi <= lo) return table.front();
  const double x = std::clamp((v - lo) / (hi - lo), 0.0, 1.0) * static_cast<double>(table.size() - 1);
  const auto i = std::min(static_cast<std::size_t>(x), table.size() - 2);
  const double t = x - static_cast<double>(i);
  return table[i] + t * (table[i + 1] - table[i]);
}

bool Clip::keeps(const glm::dvec3& x) const {
  if (box && (glm::any(glm::lessThan(x, box->lo)) || glm::any(glm::greaterThan(x, box->hi))))
    return false;
  for (const glm::dvec4& p : planes)
    if (p.x * x.x + p.y * x.y + p.z * x.z + p.w < 0) return false;
  return true;
}

void shift_world(RenderParams& p, const glm::dvec3& by) {
  p.camera.eye += by, p.camera.center += by;
  if (p.clip.box) p.clip.box->lo += by, p.clip.box->hi += by;
  // n·(x - by) + d >= 0 at the moved points x.
  for (glm::dvec4& plane : p.clip.planes) plane.w -= glm::dot(glm::dvec3(plane), by);
}

std::vector<ChannelView> channel_views(const RenderInput& input, const RenderParams& params) {
  if (params.channels.empty()) return {{input.field.get(), &params.colormap, &params.point_map}};
  assert(input.channels.size() == params.channels.size() &&
         "ivie::channel_views(): RenderInput::channels and RenderParams::channels differ in size");
  std::vector<ChannelView> out;
  for (std::size_t c = 0; c < params.channels.size(); ++c)
    out.push_back({input.channels[c].get(), &params.channels[c].colormap,
                   &params.channels[c].point_map});
  return out;
}

}  // namespace ivie
