// The geometry of one slices2d frame, computed on the CPU: which stack, where the slices lie, in
// which order they are drawn, the clip distances and the screen footprint. Depends on: core,
// volume.
#pragma once
#include <array>

#include "renderer/core/camera.h"
#include "renderer/volume/volume.h"

namespace ivie::slices2d {

// The most slices one frame draws, whatever RenderParams::slices asks (16x a 1024-voxel axis).
constexpr int kMaxSlices = 16384;

// The stack whose axis is most parallel to `forward` (the central ray): argmax |forward[a]|.
// Exactly at 45 degrees (a tie) the lower axis wins.
int principal_axis(const glm::dvec3& forward);

// The in-plane axes of the stack along `axis`, in texture order (u = texture x, v = texture y).
std::array<int, 2> plane_axes(int axis);

struct SlicePlan {
  Box box;             // the box drawn (reference's render_box: a dimension 1 is one unit thick)
  int axis = 2;        // slicing axis
  int count = 1;       // slices
  double first = 0;    // world coordinate along `axis` of slice 0
  double spacing = 0;  // between consecutive slices; the slab thickness when count == 1
  // Front-to-back order: slices [split, count) ascending, then [0, split) descending. Rays with
  // a positive direction along `axis` meet only the first group, the others only the second, so
  // this is front to back for every ray, even with the eye between the slices.
  int split = 0;
  double near = 0, far = 1;  // clip distances enclosing the box, near > 0 cuts behind the eye
  bool visible = true;       // false when the whole box is behind the camera
  // The box's screen footprint in GL window pixels (x right, y up), half-open [x0, x1) x [y0, y1).
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;

  // World coordinate along `axis` of slice i.
  double position(int i) const { return first + spacing * i; }
  // The quadrature weight of slice i: end slices carry half a spacing (trapezoid rule), so the
  // slices integrate exactly the box's thickness.
  double weight(int i) const { return count > 1 && (i == 0 || i == count - 1) ? 0.5 : 1.0; }
};

// The full-quality slice count along `axis`: one per voxel layer, or one per unit distance where
// the axis's spacing is coarser than the unit, whichever is more (at most kMaxSlices).
int full_quality_slices(const Field& field, int axis);

// Plans a frame of `width` x `height` of `field` seen by `camera` with `slices` slices (0:
// full_quality_slices(), times footprint_factor() up to `max_footprint` where the image magnifies
// the volume, and times at least `min_factor`; more than the layers interpolates between them),
// clamped to kMaxSlices.
SlicePlan plan_slices(const Field& field, const Camera& camera, int width, int height, int slices,
                      int max_footprint = kMaxFootprintFactor, int min_factor = 1);

}  // namespace ivie::slices2d
