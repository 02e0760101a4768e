// Orthogonal slice views (CONTRACT "GET .../slice"): one voxel plane of the chain output,
// classified by each channel's colour map over black and mixed additively, nearest-neighbour,
// with the plane's physical aspect ratio.
// Depends on: renderer/core (render.h: ChannelView, Image), renderer/sample (classification).
#pragma once
#include <cstdint>

#include "renderer/core/image.h"
#include "renderer/core/render.h"

namespace ivie::orthoview {

// The plane's layout: which field axis runs to the right and which upwards, and their voxel
// counts and spacings. axis 2 (z): x right, y up; axis 1 (y): x right, z up; axis 0 (x): z
// right, y up (Fiji's orthogonal views).
struct PlaneAxes {
  int right = 0, up = 1;
  std::int64_t n_right = 0, n_up = 0;
  double s_right = 1, s_up = 1;
  // Physical extent of the plane's voxel cells (n * s per axis).
  double width() const { return static_cast<double>(n_right) * s_right; }
  double height() const { return static_cast<double>(n_up) * s_up; }
};
PlaneAxes plane_axes(const Field& field, int axis);

// The image size for a plane when the request gives `width` and/or `height` (0: not given):
// neither, one pixel per smallest voxel side (at most `max_side` on the longer side); one, the
// other from the aspect ratio; both, as given (the plane is fitted inside, centred, black around).
void image_size(const PlaneAxes& plane, int& width, int& height, int max_side = 4096);

// Plane `index` along `axis` (0..2) of the channels' fields (same grid), width x height pixels
// (both > 0, as image_size() gives). A pixel shows the voxel under its centre; its colour is
// clamp(sum over channels of a * rgb) with (rgb, a) = sample::classify(colormap, point_map,
// value): each channel's plane as a slab one unit distance thick over black (opacity a per unit
// distance, so a' = a); a NaN voxel is transparent, ±Inf clamp to the maps' ends, as in renders.
Image render_slice(const std::vector<ChannelView>& channels, int axis, std::int64_t index,
                   int width, int height);

}  // namespace ivie::orthoview
