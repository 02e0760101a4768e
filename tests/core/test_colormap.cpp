// The classification look-ups of renderer/core: ColorMap::at and PointMap against their
// definitions (piecewise linear, clamped), and NaN, which indexes no entry of either.
// Depends on: renderer/core (colormap, render), GoogleTest.
#include <gtest/gtest.h>

#include <cmath>

#include "renderer/core/colormap.h"
#include "renderer/core/render.h"

using namespace ivie;

namespace {
const ColorMap kMap{{{0, 0, 0, 0, 0}, {10, 1, 0.5, 0, 0.2}, {20, 0, 1, 1, 1}}};
}

TEST(ColorMap, IsPiecewiseLinearAndClampedOutside) {
  EXPECT_EQ(kMap.at(5), glm::dvec4(0.5, 0.25, 0, 0.1));
  EXPECT_EQ(kMap.at(15), glm::dvec4(0.5, 0.75, 0.5, 0.6));
  EXPECT_EQ(kMap.at(-1e300), glm::dvec4(0, 0, 0, 0));
  EXPECT_EQ(kMap.at(HUGE_VAL), glm::dvec4(0, 1, 1, 1));
  EXPECT_EQ(kMap.at(-HUGE_VAL), glm::dvec4(0, 0, 0, 0));
}

// NaN compares false with every point, so the search for its segment found none and the
// interpolation read one point past the end (AddressSanitizer: heap-buffer-overflow; slice
// views pass raw voxels). It is transparent, as renderer/sample classifies it.
TEST(ColorMap, NaNIsTransparent) {
  EXPECT_EQ(kMap.at(std::nan("")), glm::dvec4(0.0));
  const ColorMap one{{{0, 1, 1, 1, 1}}};
  EXPECT_EQ(one.at(std::nan("")), glm::dvec4(0.0));
}

TEST(PointMap, SamplesItsTableLinearlyClampedAndKeepsNaN) {
  const PointMap map{{0, 10, 40}, 100, 200};
  EXPECT_DOUBLE_EQ(map(125), 5);
  EXPECT_DOUBLE_EQ(map(175), 25);
  EXPECT_DOUBLE_EQ(map(-1e300), 0);
  EXPECT_DOUBLE_EQ(map(HUGE_VAL), 40);
  // Its entry index would be a NaN converted to an integer (undefined: UBSan's
  // float-cast-overflow); the colour map then makes it transparent.
  EXPECT_TRUE(std::isnan(map(std::nan(""))));
  EXPECT_TRUE(std::isnan(PointMap{}(std::nan(""))));
}
