// The pixel-footprint rule every slice method refines its full quality by (issue 10, item 2), and
// the part of a box a view sees (the region a pyramid's still reads), against brute-force rays.
// Depends on: renderer/core (camera).
#include <gtest/gtest.h>

#include <algorithm>
#include <optional>

#include "renderer/core/camera.h"

namespace ivie {
namespace {

const Box kBox{{0, 0, 0}, {40, 40, 20}};

TEST(Footprint, OrthographicPixelIsTheViewHeightOverTheImage) {
  const Camera c = orbit_camera(kBox, 30, 20, 1.0, Projection::orthographic);
  EXPECT_DOUBLE_EQ(pixel_footprint(c, kBox, 200), 2.0 * c.parallel_scale / 200);
  // Zoomed in 4x: a pixel a quarter the size, so a one-unit step spans 4x the pixels.
  const Camera z = orbit_camera(kBox, 30, 20, 4.0, Projection::orthographic);
  EXPECT_NEAR(pixel_footprint(z, kBox, 200), 0.25 * pixel_footprint(c, kBox, 200), 1e-12);
}

TEST(Footprint, PerspectivePixelIsMeasuredAtTheNearestCorner) {
  const Camera c = orbit_camera(kBox, 0, 0, 1.0, Projection::perspective);
  // Looking down -z from the front: the nearest corners lie on the face z = 20.
  const double d = c.eye.z - 20.0;
  EXPECT_NEAR(pixel_footprint(c, kBox, 100), 2.0 * d * std::tan(0.5 * c.fov_y_deg * 3.14159265358979 / 180) / 100,
              1e-9);
  // An eye inside the box: a floor, never zero or negative.
  Camera inside = c;
  inside.eye = kBox.center();
  EXPECT_GT(pixel_footprint(inside, kBox, 100), 0.0);
}

TEST(Footprint, FactorIsStepsPerPixelClampedOneToFour) {
  const Camera c = orbit_camera(kBox, 30, 20, 1.0, Projection::orthographic);
  const double px = pixel_footprint(c, kBox, 400);
  EXPECT_EQ(footprint_factor(c, kBox, 400, 0.5 * px), 1);  // minified: never fewer than the full count
  EXPECT_EQ(footprint_factor(c, kBox, 400, 1.9 * px), 1);  // 1-2 pixels per step keeps its count
  EXPECT_EQ(footprint_factor(c, kBox, 400, 3.2 * px), 3);
  EXPECT_EQ(footprint_factor(c, kBox, 400, 100 * px), kMaxFootprintFactor);
  EXPECT_EQ(footprint_factor(c, kBox, 400, 100 * px, 1), 1);
}

TEST(Footprint, ALayerGetsAPlanePerPixelItsThicknessShifts) {
  const Box layer{{0, 0, -0.5}, {63, 63, 0.5}};  // one unit thick along z
  // Face-on, the layer's thickness does not move across the image: one plane.
  EXPECT_EQ(layer_planes(orbit_camera(layer, 0, 0, 1.0, Projection::orthographic), layer, 200, 2), 1);
  // At 60 degrees a unit shifts by tan(60) = 1.7 units, ~5 pixels at 200 px over ~64 units.
  const Camera c = orbit_camera(layer, 0, 60, 1.0, Projection::orthographic);
  const int n = layer_planes(c, layer, 200, 2);
  EXPECT_EQ(n, static_cast<int>(std::ceil(std::tan(60 * 3.14159265358979 / 180) / pixel_footprint(c, layer, 200))));
  EXPECT_GE(n, 3);
  // Edge-on: capped.
  EXPECT_EQ(layer_planes(orbit_camera(layer, 0, 89.9, 4.0, Projection::orthographic), layer, 800, 2), 64);
}

// Where the rays through pixels on the image's border and across it cross `box` (sampled along
// each ray's segment): a brute-force lower bound of the part it sees.
std::optional<Box> seen_by_rays(const Camera& camera, int w, int h, const Box& box) {
  const CameraRays rays(camera, w, h);
  std::optional<Box> seen;
  for (int y = 0; y <= 64; ++y)
    for (int x = 0; x <= 64; ++x) {
      const Ray r = rays.ray(x / 64.0 * w - 0.5, y / 64.0 * h - 0.5);
      double t0 = 0, t1 = 1e30;  // slab intersection
      for (int a = 0; a < 3; ++a) {
        if (std::abs(r.dir[a]) < 1e-15) {
          if (r.origin[a] < box.lo[a] || r.origin[a] > box.hi[a]) t0 = 1, t1 = 0;
          continue;
        }
        double ta = (box.lo[a] - r.origin[a]) / r.dir[a], tb = (box.hi[a] - r.origin[a]) / r.dir[a];
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta), t1 = std::min(t1, tb);
      }
      for (int k = 0; t0 <= t1 && k <= 32; ++k) {
        const glm::dvec3 p = r.origin + (t0 + (t1 - t0) * k / 32.0) * r.dir;
        if (!seen) seen = Box{p, p};
        seen->lo = glm::min(seen->lo, p), seen->hi = glm::max(seen->hi, p);
      }
    }
  return seen;
}

double volume_of(const Box& b) {
  const glm::dvec3 e = b.hi - b.lo;
  return e.x * e.y * e.z;
}

// Every point a ray sees lies in the visible box, and the box is not much larger than what the
// rays see: at most the pixel of growth at each side and the sampling's gaps (an eighth more).
void expect_tight(const Camera& camera, int w, int h, const Box& box) {
  const auto seen = seen_by_rays(camera, w, h, box);
  const auto visible = visible_box(camera, w, h, box);
  ASSERT_TRUE(seen && visible);
  const double tol = 1e-9 * glm::length(box.hi - box.lo);
  for (int a = 0; a < 3; ++a) {
    EXPECT_LE(visible->lo[a], seen->lo[a] + tol) << a;
    EXPECT_GE(visible->hi[a], seen->hi[a] - tol) << a;
  }
  EXPECT_LE(volume_of(*visible), 1.125 * volume_of(*seen));
}

TEST(VisibleBox, AWholeViewSeesTheWholeBox) {
  for (const Projection p : {Projection::perspective, Projection::orthographic}) {
    const Camera c = orbit_camera(kBox, 30, 20, 1.0, p);
    const auto v = visible_box(c, 320, 200, kBox);
    ASSERT_TRUE(v);
    EXPECT_EQ(*v, kBox);
  }
}

TEST(VisibleBox, AZoomedViewSeesThePartItsRaysCross) {
  for (const Projection p : {Projection::perspective, Projection::orthographic})
    for (const double zoom : {3.0, 8.0}) {
      const Camera c = orbit_camera(kBox, 30, 20, zoom, p);
      SCOPED_TRACE(zoom);
      expect_tight(c, 320, 200, kBox);
      // An oblique column's bounding box spans most of the box at 3x; at 8x under half.
      EXPECT_LT(volume_of(*visible_box(c, 320, 200, kBox)), (zoom > 4 ? 0.5 : 1.0) * volume_of(kBox));
    }
  // Face on, off-centre: the box's corner region only.
  Camera c = orbit_camera(kBox, 0, 0, 6.0, Projection::perspective);
  c.center += glm::dvec3(12, 9, 0), c.eye += glm::dvec3(12, 9, 0);
  expect_tight(c, 256, 256, kBox);
}

TEST(VisibleBox, AnEyeInsideTheBoxSeesFromTheEye) {
  Camera c = orbit_camera(kBox, 0, 0, 1.0, Projection::perspective);
  c.eye = {20, 20, 10}, c.center = {20, 20, 0};
  const auto v = visible_box(c, 200, 200, kBox);
  ASSERT_TRUE(v);
  EXPECT_DOUBLE_EQ(v->hi.z, 10);  // nothing behind the eye
  EXPECT_DOUBLE_EQ(v->lo.z, 0);
  expect_tight(c, 200, 200, kBox);
}

TEST(VisibleBox, NothingWhenTheViewLooksAwayOrPlanesCutItAll) {
  Camera c = orbit_camera(kBox, 0, 0, 1.0, Projection::perspective);
  c.center = c.eye + (c.eye - c.center);  // turned round
  EXPECT_FALSE(visible_box(c, 100, 100, kBox));
  const Camera front = orbit_camera(kBox, 0, 0, 1.0, Projection::perspective);
  const glm::dvec4 keep_x_above_30(1, 0, 0, -30), keep_x_below_10(-1, 0, 0, 10);
  const auto half = visible_box(front, 100, 100, kBox, std::vector{keep_x_above_30});
  ASSERT_TRUE(half);
  EXPECT_DOUBLE_EQ(half->lo.x, 30);
  EXPECT_FALSE(visible_box(front, 100, 100, kBox, std::vector{keep_x_above_30, keep_x_below_10}));
}

}  // namespace
}  // namespace ivie
