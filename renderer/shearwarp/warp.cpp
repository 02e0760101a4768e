// Shear-warp's warp: the homography to the intermediate image and the bilinear fetch there.
// Depends on: renderer/shearwarp (factor, warp.h), GLM.
#include "renderer/shearwarp/warp.h"

namespace ivie::shearwarp::detail {

Homography warp_homography(const View& v) {
  Homography h;
  if (v.perspective) {
    // xi = ((eye.x - u0) a.z + (w0 - eye.z) a.x) / (p a.z) for the ray direction a(x, y).
    const double k = (v.w0 - v.eye.z) / v.p;
    const double sign = k >= 0 ? 1.0 : -1.0;  // so that the ray's t > 0 reads d . q > 0
    for (int c = 0; c < 3; ++c) {
      const glm::dvec3 a = c == 0 ? v.warp_ox : c == 1 ? v.warp_oy : v.warp_o;
      h.n0[c] = sign * ((v.eye.x - v.u0) / v.p * a.z + k * a.x);
      h.n1[c] = sign * ((v.eye.y - v.v0) / v.p * a.z + k * a.y);
      h.d[c] = sign * a.z;
    }
    return h;
  }
  double x0, y0, x1, y1, x2, y2;
  v.to_intermediate(0, 0, x0, y0);
  v.to_intermediate(1, 0, x1, y1);
  v.to_intermediate(0, 1, x2, y2);
  h.n0 = {x1 - x0, x2 - x0, x0};
  h.n1 = {y1 - y0, y2 - y0, y0};
  h.d = {0, 0, 1};
  return h;
}

bool warp_fetch(const std::vector<float>& img, int w, int h, const Homography& m, int x, int y,
                float out[4]) {
  const glm::dvec3 q(x, y, 1.0);
  const double den = glm::dot(m.d, q);
  if (!(den > 0)) return false;
  const double xi = glm::dot(m.n0, q) / den, yi = glm::dot(m.n1, q) / den;
  if (!(xi >= 0 && yi >= 0 && xi <= w - 1 && yi <= h - 1)) return false;
  const int x0 = std::min(static_cast<int>(xi), std::max(w - 2, 0));
  const int y0 = std::min(static_cast<int>(yi), std::max(h - 2, 0));
  const int dx = w > 1 ? 4 : 0;
  const std::size_t dy = h > 1 ? static_cast<std::size_t>(w) * 4 : 0;
  const auto tx = static_cast<float>(xi - x0), ty = static_cast<float>(yi - y0);
  const float* p = img.data() + (static_cast<std::size_t>(y0) * static_cast<std::size_t>(w) +
                                 static_cast<std::size_t>(x0)) *
                                    4;
  for (int k = 0; k < 4; ++k) {
    const float top = p[k] + tx * (p[k + dx] - p[k]);
    const float bot = p[k + dy] + tx * (p[k + dy + dx] - p[k + dy]);
    out[k] = top + ty * (bot - top);
  }
  return true;
}

}  // namespace ivie::shearwarp::detail
