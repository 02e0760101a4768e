// The contract's camera: orbit shorthand and per-pixel rays. Depends on: GLM.
#include "renderer/core/camera.h"

#include <algorithm>
#include <cmath>
#include <glm/gtc/matrix_transform.hpp>
#include <numbers>
#include <vector>

namespace ivie {

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;
}

Camera orbit_camera(const Box& box, double azimuth_deg, double elevation_deg, double zoom,
                    Projection projection) {
  const double r = std::max(box.radius(), 1e-12);
  const double a = azimuth_deg * kDeg, e = elevation_deg * kDeg;
  const double d = r / std::sin(15.0 * kDeg);
  Camera c;
  c.center = box.center();
  c.eye = c.center + d * glm::dvec3(std::cos(e) * std::sin(a), std::sin(e), std::cos(e) * std::cos(a));
  c.up = glm::dvec3(-std::sin(e) * std::sin(a), std::cos(e), -std::sin(e) * std::cos(a));
  c.projection = projection;
  // VTK clamps its view angle to (0, 179] degrees; so do we, whatever the zoom.
  c.fov_y_deg = std::min(30.0 / zoom, 179.0);
  c.parallel_scale = r / zoom;
  return c;
}

CameraRays::CameraRays(const Camera& camera, int width, int height)
    : camera_(camera), width_(width), height_(height) {
  forward_ = glm::normalize(camera.center - camera.eye);
  right_ = glm::normalize(glm::cross(forward_, camera.up));
  up_ = glm::cross(right_, forward_);
  const double aspect = static_cast<double>(width) / static_cast<double>(height);
  half_h_ = camera.projection == Projection::perspective ? std::tan(0.5 * camera.fov_y_deg * kDeg)
                                                         : camera.parallel_scale;
  half_w_ = half_h_ * aspect;
}

Ray CameraRays::ray(double x, double y) const {
  const double u = ((x + 0.5) / width_ * 2.0 - 1.0) * half_w_;
  const double v = (1.0 - (y + 0.5) / height_ * 2.0) * half_h_;
  if (camera_.projection == Projection::perspective)
    return {camera_.eye, glm::normalize(forward_ + u * right_ + v * up_)};
  return {camera_.eye + u * right_ + v * up_, forward_};
}

glm::dmat4 CameraRays::view_matrix() const {
  return glm::lookAt(camera_.eye, camera_.eye + forward_, up_);
}

glm::dmat4 CameraRays::projection_matrix(double near_dist, double far_dist) const {
  if (camera_.projection == Projection::perspective)
    return glm::frustum(-half_w_ * near_dist, half_w_ * near_dist, -half_h_ * near_dist,
                        half_h_ * near_dist, near_dist, far_dist);
  return glm::ortho(-half_w_, half_w_, -half_h_, half_h_, near_dist, far_dist);
}

double pixel_footprint(const Camera& camera, const Box& box, int height) {
  if (camera.projection == Projection::orthographic) return 2.0 * camera.parallel_scale / height;
  const glm::dvec3 fwd = CameraRays(camera, height, height).forward();
  double nearest = HUGE_VAL;
  for (int c = 0; c < 8; ++c) {
    const glm::dvec3 corner(c & 1 ? box.hi.x : box.lo.x, c & 2 ? box.hi.y : box.lo.y,
                            c & 4 ? box.hi.z : box.lo.z);
    nearest = std::min(nearest, glm::dot(corner - camera.eye, fwd));
  }
  nearest = std::max(nearest, 1e-6 * glm::length(box.hi - box.lo));
  return 2.0 * nearest * std::tan(0.5 * camera.fov_y_deg * kDeg) / height;
}

namespace {

using Polygon = std::vector<glm::dvec3>;

// Sutherland-Hodgman: the part of convex polygon `in` where n·x + d >= 0.
Polygon clip_polygon(const Polygon& in, const glm::dvec4& plane) {
  Polygon out;
  const glm::dvec3 n(plane);
  for (std::size_t i = 0; i < in.size(); ++i) {
    const glm::dvec3& a = in[i];
    const glm::dvec3& b = in[(i + 1) % in.size()];
    const double da = glm::dot(n, a) + plane.w, db = glm::dot(n, b) + plane.w;
    if (da >= 0) out.push_back(a);
    if ((da >= 0) != (db >= 0)) out.push_back(a + (b - a) * (da / (da - db)));
  }
  return out;
}

// The frustum's four sides as half-spaces n·x + d >= 0, one pixel wider than the image.
std::vector<glm::dvec4> frustum_sides(const Camera& camera, int width, int height) {
  const CameraRays rays(camera, width, height);
  const glm::dvec3 f = rays.forward();
  const glm::dvec3 r = glm::normalize(glm::cross(f, camera.up));
  const glm::dvec3 u = glm::cross(r, f);
  const double grow_w = 1.0 + 2.0 / width, grow_h = 1.0 + 2.0 / height;
  const double aspect = static_cast<double>(width) / height;
  std::vector<glm::dvec4> sides;
  if (camera.projection == Projection::orthographic) {
    const double hh = camera.parallel_scale * grow_h, hw = camera.parallel_scale * aspect * grow_w;
    for (const auto& [axis, half] : {std::pair{r, hw}, std::pair{u, hh}}) {
      sides.emplace_back(-axis, glm::dot(axis, camera.eye) + half);  // axis·(x - eye) <= half
      sides.emplace_back(axis, -glm::dot(axis, camera.eye) + half);  // axis·(x - eye) >= -half
    }
    return sides;
  }
  const double hh = std::tan(0.5 * camera.fov_y_deg * kDeg) * grow_h, hw = hh / grow_h * aspect * grow_w;
  // Each side holds the eye, its edge direction and the other image axis; its normal points in.
  for (const auto& [edge, along] : {std::pair{f + hw * r, u}, std::pair{f - hw * r, u},
                                    std::pair{f + hh * u, r}, std::pair{f - hh * u, r}}) {
    glm::dvec3 n = glm::normalize(glm::cross(edge, along));
    if (glm::dot(n, f) < 0) n = -n;
    sides.emplace_back(n, -glm::dot(n, camera.eye));
  }
  return sides;
}

}  // namespace

std::optional<Box> visible_box(const Camera& camera, int width, int height, const Box& box,
                               std::span<const glm::dvec4> planes) {
  std::vector<glm::dvec4> cuts = frustum_sides(camera, width, height);
  cuts.insert(cuts.end(), planes.begin(), planes.end());
  // The clipped solid's vertices lie on the box's clipped faces, except where three cuts meet
  // inside the box: the perspective frustum's apex, the eye.
  Polygon points;
  for (int axis = 0; axis < 3; ++axis)
    for (const double side : {box.lo[axis], box.hi[axis]}) {
      const int a = (axis + 1) % 3, b = (axis + 2) % 3;
      Polygon face(4);
      for (int c = 0; c < 4; ++c) {
        face[c][axis] = side;
        face[c][a] = (c == 1 || c == 2) ? box.hi[a] : box.lo[a];
        face[c][b] = c >= 2 ? box.hi[b] : box.lo[b];
      }
      for (const glm::dvec4& cut : cuts) face = clip_polygon(face, cut);
      points.insert(points.end(), face.begin(), face.end());
    }
  const glm::dvec3& eye = camera.eye;
  const bool eye_inside = glm::all(glm::greaterThanEqual(eye, box.lo)) &&
                          glm::all(glm::lessThanEqual(eye, box.hi)) &&
                          std::all_of(planes.begin(), planes.end(), [&](const glm::dvec4& p) {
                            return glm::dot(glm::dvec3(p), eye) + p.w >= 0;
                          });
  if (camera.projection == Projection::perspective && eye_inside) points.push_back(eye);
  if (points.empty()) return std::nullopt;
  Box out{points.front(), points.front()};
  for (const glm::dvec3& p : points) out.lo = glm::min(out.lo, p), out.hi = glm::max(out.hi, p);
  // Rounding must not leave the box.
  out.lo = glm::clamp(out.lo, box.lo, box.hi), out.hi = glm::clamp(out.hi, box.lo, box.hi);
  return out;
}

int footprint_factor(const Camera& camera, const Box& box, int height, double step, int max_factor) {
  if (max_factor <= 1) return 1;
  const double ratio = step / pixel_footprint(camera, box, height);
  return std::isfinite(ratio) ? std::clamp(static_cast<int>(std::min(ratio, 1e6)), 1, max_factor) : 1;
}

int layer_planes(const Camera& camera, const Box& box, int height, int axis) {
  const double c = std::max(std::abs(CameraRays(camera, height, height).forward()[axis]), 1e-6);
  const double shift = (box.hi[axis] - box.lo[axis]) * std::sqrt(std::max(0.0, 1.0 - c * c)) / c;
  const double px = shift / pixel_footprint(camera, box, height);
  return std::isfinite(px) ? static_cast<int>(std::clamp(std::ceil(px), 1.0, 64.0)) : 64;
}

}  // namespace ivie
