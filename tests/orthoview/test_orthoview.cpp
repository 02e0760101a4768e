// Slice views against an expectation built here the numpy way (the plane as an index formula,
// np.repeat for the anisotropic axis, the classification written out per pixel, NaN and ±Inf).
// Depends on: renderer/orthoview, renderer/volume, GoogleTest.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>

#include "renderer/orthoview/orthoview.h"
#include "renderer/volume/volume.h"

using namespace ivie;

namespace {

using I = std::int64_t;

// 4 x 3 x 2 voxels, z spacing 2 (so an x-z or z-y plane shows each z voxel two pixels long).
Field grid(double (*value)(I, I, I)) {
  Field f = make_field({4, 3, 2}, {1, 1, 2}, SampleType::float32);
  auto s = f.samples_mut<float>();
  for (I k = 0; k < 2; ++k)
    for (I j = 0; j < 3; ++j)
      for (I i = 0; i < 4; ++i)
        s[static_cast<std::size_t>((k * 3 + j) * 4 + i)] = static_cast<float>(value(i, j, k));
  finish_field(f);
  return f;
}

double v0(I i, I j, I k) { return static_cast<double>(i + 10 * j + 100 * k); }
double v1(I i, I j, I k) { return 300.0 - v0(i, j, k); }

struct Scene {
  Field f0 = grid(v0), f1 = grid(v1);
  // Red with opacity v/400 after the point map doubles the value; cyan with opacity v/300.
  ColorMap red{{{0, 1, 0, 0, 0}, {400, 1, 0, 0, 1}}};
  ColorMap cyan{{{0, 0, 1, 1, 0}, {300, 0, 1, 1, 1}}};
  PointMap doubled{{0, 800}, 0, 400};
  PointMap identity;
  std::vector<ChannelView> views() const {
    return {{&f0, &red, &doubled}, {&f1, &cyan, &identity}};
  }
};

// The expected colour of voxel (i, j, k): the sum of a * rgb, clamped, to 8 bits.
std::array<int, 3> expected(I i, I j, I k) {
  const double a0 = std::clamp(2 * v0(i, j, k) / 400, 0.0, 1.0),
               a1 = std::clamp(v1(i, j, k) / 300, 0.0, 1.0);
  return {to_byte(a0), to_byte(a1), to_byte(a1)};
}

std::array<int, 3> at(const Image& im, int x, int y) {
  const auto* p = im.pixel(x, y);
  return {p[0], p[1], p[2]};
}

}  // namespace

TEST(Slice, ZPlaneHasXRightAndYUp) {
  const Scene s;
  int w = 0, h = 0;
  orthoview::image_size(orthoview::plane_axes(s.f0, 2), w, h);
  ASSERT_EQ(w, 4);
  ASSERT_EQ(h, 3);
  const Image im = orthoview::render_slice(s.views(), 2, 1, w, h);
  // expected[y][x] = voxel (x, ny-1-y, index): np.flipud of the plane.
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 4; ++x) EXPECT_EQ(at(im, x, y), expected(x, 2 - y, 1)) << x << "," << y;
}

TEST(Slice, YPlaneHasZUpWithItsSpacing) {
  const Scene s;
  int w = 0, h = 0;
  orthoview::image_size(orthoview::plane_axes(s.f0, 1), w, h);
  ASSERT_EQ(w, 4);
  ASSERT_EQ(h, 4);  // 2 voxels of spacing 2: np.repeat(plane, 2, axis=z)
  const Image im = orthoview::render_slice(s.views(), 1, 2, w, h);
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 4; ++x) EXPECT_EQ(at(im, x, y), expected(x, 2, 1 - y / 2)) << x << "," << y;
}

TEST(Slice, XPlaneHasZRightAndYUp) {
  const Scene s;
  int w = 0, h = 0;
  orthoview::image_size(orthoview::plane_axes(s.f0, 0), w, h);
  ASSERT_EQ(w, 4);  // z, 2 voxels of spacing 2
  ASSERT_EQ(h, 3);
  const Image im = orthoview::render_slice(s.views(), 0, 3, w, h);
  for (int y = 0; y < 3; ++y)
    for (int x = 0; x < 4; ++x) EXPECT_EQ(at(im, x, y), expected(3, 2 - y, x / 2)) << x << "," << y;
}

TEST(Slice, GivenSizeKeepsTheAspectRatioWithBlackAround) {
  const Scene s;
  // A 4 x 3 plane in 8 x 8: two pixels per unit, 8 x 6 centred, one black row above and below.
  const Image im = orthoview::render_slice(s.views(), 2, 0, 8, 8);
  for (int x = 0; x < 8; ++x) {
    EXPECT_EQ(at(im, x, 0), (std::array<int, 3>{0, 0, 0}));
    EXPECT_EQ(at(im, x, 7), (std::array<int, 3>{0, 0, 0}));
    for (int y = 1; y < 7; ++y)
      EXPECT_EQ(at(im, x, y), expected(x / 2, 2 - (y - 1) / 2, 0)) << x << "," << y;
  }
  // One side given: the other from the aspect ratio.
  int w = 40, h = 0;
  orthoview::image_size(orthoview::plane_axes(s.f0, 2), w, h);
  EXPECT_EQ(h, 30);
  w = 0, h = 9;
  orthoview::image_size(orthoview::plane_axes(s.f0, 1), w, h);
  EXPECT_EQ(w, 9);
}

TEST(Slice, NanIsTransparentAndInfinitiesClampToTheMapsEnds) {
  // As sample::classify in every renderer: NaN voxels are transparent (their pixel shows the
  // other channel alone), +Inf and -Inf take the maps' last and first points, through a point
  // map (red) and without one (cyan).
  const float nan = std::numeric_limits<float>::quiet_NaN(), inf = HUGE_VALF;
  auto row = [](std::array<float, 4> v) {
    Field f = make_field({4, 1, 1}, {1, 1, 1}, SampleType::float32);
    std::copy(v.begin(), v.end(), f.samples_mut<float>().begin());
    finish_field(f);
    return f;
  };
  const Field red_field = row({nan, inf, -inf, 100}), cyan_field = row({50, nan, -inf, inf});
  const ColorMap red{{{0, 1, 0, 0, 0.25}, {400, 1, 0, 0, 1}}};
  const ColorMap cyan{{{0, 0, 1, 1, 0.5}, {300, 0, 1, 1, 1}}};
  const PointMap doubled{{0, 800}, 0, 400}, identity;
  const Image im = orthoview::render_slice(
      {{&red_field, &red, &doubled}, {&cyan_field, &cyan, &identity}}, 2, 0, 4, 1);
  const double cyan_at_50 = 0.5 + 0.5 * 50 / 300.0, red_at_200 = 0.25 + 0.75 * 200 / 400.0;
  EXPECT_EQ(at(im, 0, 0), (std::array<int, 3>{0, to_byte(cyan_at_50), to_byte(cyan_at_50)}));
  EXPECT_EQ(at(im, 1, 0), (std::array<int, 3>{255, 0, 0}));
  EXPECT_EQ(at(im, 2, 0), (std::array<int, 3>{to_byte(0.25), to_byte(0.5), to_byte(0.5)}));
  EXPECT_EQ(at(im, 3, 0), (std::array<int, 3>{to_byte(red_at_200), 255, 255}));
}
