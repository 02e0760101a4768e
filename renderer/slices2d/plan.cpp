// The CPU side of a slices2d frame: stack choice, slice positions, order, clipping, footprint.
// Depends on: renderer/core (camera), renderer/volume (render_box: the box every renderer draws).
#include "renderer/slices2d/plan.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace ivie::slices2d {

int principal_axis(const glm::dvec3& forward) {
  int best = 0;
  for (int a = 1; a < 3; ++a)
    if (std::abs(forward[a]) > std::abs(forward[best])) best = a;
  return best;
}

std::array<int, 2> plane_axes(int axis) {
  assert(axis >= 0 && axis < 3 && "slices2d::plane_axes(): axis out of range");
  if (axis == 0) return {1, 2};
  if (axis == 1) return {0, 2};
  return {0, 1};
}

namespace {

// Clip distances and footprint from the box's eight corners.
void clip_and_footprint(SlicePlan& p, const CameraRays& rays, int width, int height) {
  const Camera& cam = rays.camera();
  const bool perspective = cam.projection == Projection::perspective;
  std::array<glm::dvec3, 8> corners;
  double zmin = HUGE_VAL, zmax = -HUGE_VAL;
  for (int c = 0; c < 8; ++c) {
    for (int a = 0; a < 3; ++a) corners[c][a] = (c >> a) & 1 ? p.box.hi[a] : p.box.lo[a];
    const double z = glm::dot(corners[c] - cam.eye, rays.forward());
    zmin = std::min(zmin, z);
    zmax = std::max(zmax, z);
  }
  const double r = std::max(p.box.radius(), 1e-12);
  p.visible = zmax > 0;
  // Without a depth buffer the clip distances only clip, so they can be generous; near > 0 cuts
  // what lies behind the eye, as the reference's rays start at the eye.
  if (perspective) {
    p.near = std::max(0.5 * zmin, 1e-5 * r);
    p.far = std::max(1.01 * zmax, 2.0 * p.near);
  } else {
    p.near = std::max(zmin - 0.01 * r, 0.0);
    p.far = std::max(zmax + 0.01 * r, p.near + 0.01 * r);
  }
  p.x0 = 0, p.y0 = 0, p.x1 = width, p.y1 = height;
  if (!p.visible || (perspective && zmin <= p.near)) return;  // corners behind the eye: all
  const glm::dmat4 m = rays.projection_matrix(p.near, p.far) * rays.view_matrix();
  double xmin = HUGE_VAL, xmax = -HUGE_VAL, ymin = HUGE_VAL, ymax = -HUGE_VAL;
  for (const glm::dvec3& c : corners) {
    const glm::dvec4 clip = m * glm::dvec4(c, 1.0);
    const double x = (clip.x / clip.w + 1.0) * 0.5 * width,
                 y = (clip.y / clip.w + 1.0) * 0.5 * height;
    xmin = std::min(xmin, x), xmax = std::max(xmax, x);
    ymin = std::min(ymin, y), ymax = std::max(ymax, y);
  }
  // One pixel of margin: a fragment is drawn where its centre is covered, the box's edge can lie
  // anywhere in a pixel.
  auto clamp_to = [](double v, int hi) {
    return static_cast<int>(std::clamp(v, 0.0, static_cast<double>(hi)));
  };
  p.x0 = clamp_to(std::floor(xmin) - 1, width), p.x1 = clamp_to(std::ceil(xmax) + 1, width);
  p.y0 = clamp_to(std::floor(ymin) - 1, height), p.y1 = clamp_to(std::ceil(ymax) + 1, height);
}

}  // namespace

int full_quality_slices(const Field& field, int axis) {
  // One slice per voxel layer; on an axis coarser than the unit distance (a confocal z step is
  // often 2-10x the pixel size) one per unit distance, so the slice spacing never exceeds the
  // reference's sampling scale and layers do not show as contour bands.
  if (field.dims[axis] == 1) return 1;  // a single layer is drawn once, as a unit-thick slab
  const Box box = render_box(field);
  const double per_unit = std::ceil((box.hi[axis] - box.lo[axis]) / field.unit() - 1e-9) + 1.0;
  const double layers = static_cast<double>(field.dims[axis]);
  return static_cast<int>(std::min(std::max(layers, per_unit), static_cast<double>(kMaxSlices)));
}

SlicePlan plan_slices(const Field& field, const Camera& camera, int width, int height, int slices,
                      int max_footprint, int min_factor) {
  assert(slices >= 0 && "slices2d::plan_slices(): negative slice count");
  assert(field.voxel_count() > 0 && "slices2d::plan_slices(): empty field");
  SlicePlan p;
  p.box = render_box(field);
  const CameraRays rays(camera, width, height);
  p.axis = principal_axis(rays.forward());
  const int a = p.axis;
  const double lo = p.box.lo[a], hi = p.box.hi[a];
  if (slices > 0) {
    p.count = std::clamp(slices, 1, kMaxSlices);
  } else {
    const int full = full_quality_slices(field, a);
    // A single layer along the axis: drawn on layer_planes() slices across its thickness.
    // The step along the central ray between full-quality slices, refined by the footprint rule
    // (and at least `min_factor`).
    const double step = full < 2 ? 0.0 : (hi - lo) / (full - 1) / std::max(std::abs(rays.forward()[a]), 1e-6);
    const int factor = full < 2 ? 1
                                : std::max(min_factor, footprint_factor(camera, p.box, height, step, max_footprint));
    p.count = full < 2 ? layer_planes(camera, p.box, height, a)
                       : std::clamp((full - 1) * factor + 1, 1, kMaxSlices);  // the full slices kept
  }
  if (p.count == 1) {
    p.first = 0.5 * (lo + hi);
    p.spacing = hi - lo;  // render_box gives every axis a thickness > 0
  } else {
    p.first = lo;
    p.spacing = (hi - lo) / (p.count - 1);
  }
  if (camera.projection == Projection::perspective) {
    p.split = 0;
    while (p.split < p.count && p.position(p.split) <= camera.eye[a]) ++p.split;
  } else {
    p.split = rays.forward()[a] >= 0 ? 0 : p.count;
  }
  clip_and_footprint(p, rays, width, height);
  return p;
}

}  // namespace ivie::slices2d
