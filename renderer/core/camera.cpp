// The contract's camera: orbit shorthand and per-pixel rays. Depends on: GLM.
#include "renderer/core/camera.h"

#include <algorithm>
#include <cmath>
#include <glm/gtc/matrix_transform.hpp>
#include <numbers>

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
