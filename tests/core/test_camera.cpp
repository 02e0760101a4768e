// The pixel-footprint rule every slice method refines its full quality by (issue 10, item 2).
// Depends on: renderer/core (camera).
#include <gtest/gtest.h>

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

}  // namespace
}  // namespace ivie
