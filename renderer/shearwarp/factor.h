// The shear-warp factorisation of a view (Lacroute & Levoy 1994): the principal axis, the planes
// composited front to back, each plane's map into the intermediate image, and the 2-D warp from
// the output image back to the intermediate one. Depends on: renderer/core (camera), renderer/volume.
#pragma once
#include <array>
#include <cstdint>
#include <glm/glm.hpp>
#include <vector>

#include "renderer/core/camera.h"
#include "renderer/volume/volume.h"

namespace ivie::shearwarp {

// One plane w = const of sheared object space, composited as one slice.
struct Plane {
  double w = 0;          // position along the principal axis, voxel units
  int k = 0;             // floor(w): the first of the (one or two) slices it interpolates
  float tw = 0;          // w - k: weight of slice k + 1 (0: the plane is slice k itself)
  double thickness = 0;  // the slab it stands for along the axis, voxel units (trapezoid rule)
  // Slice coordinates of intermediate pixel (x, y): i = au + x * bu, j = av + y * bv.
  double au = 0, bu = 1, av = 0, bv = 1;
};

// The factorised view. "Permuted" coordinates are voxel coordinates reordered (u, v, w) so that w
// is the principal axis; u and v are the slices' fastest and slowest axes.
struct View {
  int axis = 2;                     // principal axis in volume coordinates (0 = x, 1 = y, 2 = z)
  std::array<int, 3> perm{0, 1, 2}; // volume axis of u, v, w
  std::array<std::int64_t, 3> n{}; // permuted dims
  std::array<double, 3> s{};       // permuted spacing
  // The box where samples exist, in permuted voxel coordinates: [0, n-1], or +-half a unit
  // around the plane for an axis of dimension 1 (reference.h: render_box()).
  std::array<double, 3> lo{}, hi{};
  double unit = 1;  // Field::unit(), world units
  bool perspective = false;
  glm::dvec3 eye{0.0};     // permuted voxel coordinates (perspective)
  glm::dvec3 ray_dir{0.0}; // permuted voxel direction of every ray (orthographic), ray_dir.z != 0
  double w0 = 0;           // the base plane: intermediate pixels live on it
  double p = 1;            // intermediate pixel size on the base plane, voxels
  double u0 = 0, v0 = 0;   // base-plane coordinates of intermediate pixel (0, 0)
  int width = 0, height = 0;  // intermediate image size (0: nothing of the volume is visible)
  std::vector<Plane> planes;  // front to back

  // Orthographic rays start on the image plane: where it cuts the volume, a sample at permuted
  // point q is kept only if dot(q, cut) + cut0 >= 0.
  bool cut_active = false;
  glm::dvec3 cut{0.0};
  double cut0 = 0;

  // Output pixel (x, y) -> intermediate coordinates. Orthographic: a ray starts at
  // warp_o + x warp_ox + y warp_oy and runs along ray_dir. Perspective: from the eye along
  // warp_o + x warp_ox + y warp_oy.
  glm::dvec3 warp_o{0.0}, warp_ox{0.0}, warp_oy{0.0};

  // Ray length in units (Field::unit()) per voxel of w, for intermediate pixel (x, y).
  double length_per_w(double x, double y) const;
  // Intermediate coordinates of output pixel (x, y); false when its ray cannot meet the base
  // plane (perspective: behind the eye).
  bool to_intermediate(double x, double y, double& xi, double& yi) const;
};

// Factorises `camera` (an image of out_width x out_height) for `field`. `slices` is
// RenderParams::slices (0: one plane per unit distance along the principal axis, at least one per
// voxel, times `plane_factor`, or times footprint_factor() up to `max_footprint` where that is
// more and plane_factor is at least 1); `oversample` is the number of intermediate pixels per voxel
// (1 = Lacroute–Levoy's volume resolution; 0 = `pixels_per_output` times the output's, at least
// `min_oversample`), capped so that the intermediate image has at most `max_pixels_factor` times
// the output's pixels.
View factor_view(const Field& field, const Camera& camera, int out_width, int out_height,
                 int slices, double oversample, double plane_factor = 1.0,
                 double pixels_per_output = 1.0, int max_footprint = kMaxFootprintFactor,
                 double min_oversample = 1.0, double max_pixels_factor = 4.0);

}  // namespace ivie::shearwarp
