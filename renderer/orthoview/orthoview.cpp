// Slice extraction, nearest-neighbour resampling with the physical aspect ratio, per-channel
// classification and additive mixing. Depends on: renderer/core (render.h), renderer/sample
// (classify: the renderers' classification, NaN transparent).
#include "renderer/orthoview/orthoview.h"

#include <algorithm>
#include <cassert>
#include <cmath>

#include "renderer/sample/sample.h"

namespace ivie::orthoview {

PlaneAxes plane_axes(const Field& f, int axis) {
  assert(axis >= 0 && axis < 3 && "orthoview::plane_axes(): axis must be 0, 1 or 2");
  PlaneAxes p;
  p.right = axis == 0 ? 2 : 0;
  p.up = axis == 1 ? 2 : 1;
  const auto r = static_cast<std::size_t>(p.right), u = static_cast<std::size_t>(p.up);
  p.n_right = f.dims[r];
  p.n_up = f.dims[u];
  p.s_right = f.spacing[r];
  p.s_up = f.spacing[u];
  return p;
}

void image_size(const PlaneAxes& p, int& width, int& height, int max_side) {
  const double aspect = p.width() / p.height();
  auto side = [&](double x) { return std::clamp(static_cast<int>(std::lround(x)), 1, max_side); };
  if (width > 0 && height > 0) return;
  if (width > 0) {
    height = side(width / aspect);
  } else if (height > 0) {
    width = side(height * aspect);
  } else {
    const double pixel = std::min(p.s_right, p.s_up);
    const double scale = std::min(1.0, max_side / (std::max(p.width(), p.height()) / pixel));
    width = side(p.width() / pixel * scale);
    height = side(p.height() / pixel * scale);
  }
}

Image render_slice(const std::vector<ChannelView>& channels, int axis, std::int64_t index,
                   int width, int height) {
  assert(!channels.empty() && width > 0 && height > 0 &&
         "orthoview::render_slice(): nothing to draw");
  const Field& grid = *channels.front().field;
  assert(index >= 0 && index < grid.dims[static_cast<std::size_t>(axis)] &&
         "orthoview::render_slice(): index outside the volume");
  const PlaneAxes p = plane_axes(grid, axis);
  // The plane fitted inside the image: `scale` pixels per world unit, centred.
  const double scale = std::min(width / p.width(), height / p.height());
  const double x0 = 0.5 * (width - scale * p.width()), y0 = 0.5 * (height - scale * p.height());
  // The voxel column and row under each pixel centre (-1: outside the plane).
  auto cells = [&](int n, double origin, double spacing, std::int64_t count) {
    std::vector<std::int64_t> out(static_cast<std::size_t>(n), -1);
    for (int i = 0; i < n; ++i) {
      const double w = (i + 0.5 - origin) / scale;
      if (w >= 0 && w < static_cast<double>(count) * spacing)
        out[static_cast<std::size_t>(i)] =
            std::min<std::int64_t>(static_cast<std::int64_t>(w / spacing), count - 1);
    }
    return out;
  };
  const auto cols = cells(width, x0, p.s_right, p.n_right);
  const auto rows = cells(height, y0, p.s_up, p.n_up);
  Image out(width, height);
  for (int y = 0; y < height; ++y) {
    const std::int64_t from_top = rows[static_cast<std::size_t>(y)];
    for (int x = 0; x < width; ++x) {
      std::uint8_t* px = out.pixel(x, y);
      px[3] = 255;
      const std::int64_t c = cols[static_cast<std::size_t>(x)];
      if (from_top < 0 || c < 0) continue;
      Dims at{0, 0, 0};
      at[static_cast<std::size_t>(axis)] = index;
      at[static_cast<std::size_t>(p.right)] = c;
      at[static_cast<std::size_t>(p.up)] = p.n_up - 1 - from_top;  // row 0 is the top: +up
      glm::dvec3 sum(0.0);
      for (const ChannelView& ch : channels) {
        const glm::dvec4 rgba =
            sample::classify(*ch.colormap, *ch.point_map, ch.field->at(at[0], at[1], at[2]));
        sum += glm::dvec3(rgba) * rgba.a;
      }
      for (int k = 0; k < 3; ++k) px[k] = to_byte(sum[k]);
    }
  }
  return out;
}

}  // namespace ivie::orthoview
