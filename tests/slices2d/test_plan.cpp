// slices2d without GL: the stack choice, the slice positions and weights, the draw order, the
// footprint, and the layer gather against Field::at. Depends on: renderer/slices2d, GoogleTest.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <numbers>

#include "renderer/slices2d/plan.h"
#include "renderer/slices2d/stacks.h"

namespace ivie::slices2d {
namespace {

Field ramp_field(Dims d, Spacing s, SampleType t) {
  Field f = make_field(d, s, t);
  for (std::int64_t i = 0; i < f.voxel_count(); ++i) {
    const auto v = static_cast<std::uint32_t>(i * 7 + 3);
    if (t == SampleType::uint8)
      f.samples_mut<std::uint8_t>()[static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(v);
    else if (t == SampleType::uint16)
      f.samples_mut<std::uint16_t>()[static_cast<std::size_t>(i)] = static_cast<std::uint16_t>(v);
    else
      f.samples_mut<float>()[static_cast<std::size_t>(i)] = static_cast<float>(v) * 0.5f;
  }
  finish_field(f);
  return f;
}

TEST(Slices2dPlan, StackFlipsAt45Degrees) {
  const double d = std::numbers::pi / 180.0;
  EXPECT_EQ(principal_axis({std::sin(44.9 * d), 0, std::cos(44.9 * d)}), 2);
  EXPECT_EQ(principal_axis({std::sin(45.1 * d), 0, std::cos(45.1 * d)}), 0);
  EXPECT_EQ(principal_axis({0, -0.8, 0.6}), 1);
  EXPECT_EQ(principal_axis({0.5, 0, 0.5}), 0) << "a tie goes to the lower axis";

  // Through the orbit camera too: azimuth 44 sees the z stack, 46 the x stack.
  const Field f = make_field({8, 8, 8}, {1, 1, 1}, SampleType::uint8);
  EXPECT_EQ(plan_slices(f, orbit_camera(f.box(), 44, 0, 1), 64, 64, 0).axis, 2);
  EXPECT_EQ(plan_slices(f, orbit_camera(f.box(), 46, 0, 1), 64, 64, 0).axis, 0);
}

TEST(Slices2dPlan, SlicesSpanTheBoxAndWeightsIntegrateItsThickness) {
  const Field f = make_field({10, 12, 9}, {0.5, 0.5, 2.0}, SampleType::uint8);
  const Camera cam = orbit_camera(f.box(), 0, 0, 1);  // looks down -z
  for (int slices : {0, 2, 5, 9, 33}) {
    const SlicePlan p = plan_slices(f, cam, 32, 32, slices);
    ASSERT_EQ(p.axis, 2);
    // slices = 0: one per unit distance (16 / 0.5 + 1 = 33), more than the 9 layers 2.0 apart.
    EXPECT_EQ(p.count, slices == 0 ? 33 : slices);
    EXPECT_DOUBLE_EQ(p.position(0), 0.0);
    EXPECT_NEAR(p.position(p.count - 1), 16.0, 1e-12);
    double thickness = 0;
    for (int i = 0; i < p.count; ++i) thickness += p.weight(i) * p.spacing;
    EXPECT_NEAR(thickness, 16.0, 1e-12) << "trapezoid weights must sum to the box's thickness";
  }
  EXPECT_EQ(plan_slices(f, cam, 32, 32, 1 << 30).count, kMaxSlices);
}

TEST(Slices2dPlan, DimensionOneIsOneUnitThick) {
  const Field f = make_field({16, 16, 1}, {0.5, 0.5, 3.0}, SampleType::uint8);
  const SlicePlan p = plan_slices(f, orbit_camera(f.box(), 0, 0, 1), 32, 32, 0);
  EXPECT_EQ(p.count, 1);
  EXPECT_DOUBLE_EQ(p.spacing, 0.5) << "one slice of unit thickness";
  EXPECT_DOUBLE_EQ(p.weight(0), 1.0);
}

TEST(Slices2dPlan, OrderIsFrontToBack) {
  const Field f = make_field({8, 8, 8}, {1, 1, 1}, SampleType::uint8);
  // Orthographic from +z: slices are met from high z down, so everything is in the second run.
  // (Eight slices, one per layer, asked for: at 32 pixels the full-quality count would be more.)
  Camera top = orbit_camera(f.box(), 0, 0, 1, Projection::orthographic);
  EXPECT_EQ(plan_slices(f, top, 32, 32, 8).split, 8);
  Camera bottom = orbit_camera(f.box(), 180, 0, 1, Projection::orthographic);
  EXPECT_EQ(plan_slices(f, bottom, 32, 32, 8).split, 0);
  // Perspective with the eye at z = 3.5 inside the box: slices 4..7 go first (ascending, for
  // rays heading +z), then 3..0 (descending, for rays heading -z).
  Camera inside;
  inside.eye = {3.5, 3.5, 3.5};
  inside.center = {3.6, 3.5, 4.5};
  const SlicePlan p = plan_slices(f, inside, 32, 32, 8);
  EXPECT_EQ(p.axis, 2);
  EXPECT_EQ(p.split, 4);
  EXPECT_TRUE(p.visible);
  EXPECT_GT(p.near, 0.0);
  EXPECT_EQ(p.x1 - p.x0, 32) << "the eye is inside: the footprint is the whole image";
}

TEST(Slices2dPlan, ZoomedInViewsStepAboutAPixelAlongTheRay) {
  // A 64-layer stack seen obliquely in 64 pixels: a step between layers spans under two pixels
  // (one slice per layer); zoomed in 4x it spans 2-4 pixels, so the full-quality plan draws at
  // least twice the slices (issue 10: no slice stripes when zoomed in), never more than 4x;
  // asked-for counts (motion frames) are kept.
  const Field f = make_field({64, 64, 64}, {1, 1, 1}, SampleType::uint8);
  for (const Projection proj : {Projection::orthographic, Projection::perspective}) {
    auto count = [&](double zoom, int slices = 0) {
      return plan_slices(f, orbit_camera(f.box(), 20, 10, zoom, proj), 64, 64, slices).count;
    };
    EXPECT_EQ(count(1), 64);
    EXPECT_GE(count(4), 2 * 63 + 1);
    EXPECT_EQ(count(40), 4 * 63 + 1);
    EXPECT_EQ(count(40, 30), 30);
  }
}

TEST(Slices2dPlan, FootprintEnclosesTheProjectedBox) {
  const Field f = make_field({8, 8, 8}, {1, 1, 1}, SampleType::uint8);
  const Camera cam = orbit_camera(f.box(), 30, 20, 1);
  const SlicePlan p = plan_slices(f, cam, 200, 100, 0);
  const CameraRays rays(cam, 200, 100);
  // Brute force: every pixel whose ray meets the box lies inside the footprint.
  const Box b = f.box();
  for (int y = 0; y < 100; ++y)
    for (int x = 0; x < 200; ++x) {
      const Ray r = rays.ray(x, y);
      double t0 = 0, t1 = HUGE_VAL;
      for (int a = 0; a < 3; ++a) {
        double ta = (b.lo[a] - r.origin[a]) / r.dir[a], tb = (b.hi[a] - r.origin[a]) / r.dir[a];
        if (ta > tb) std::swap(ta, tb);
        t0 = std::max(t0, ta), t1 = std::min(t1, tb);
      }
      if (t1 <= t0) continue;
      const int gy = 99 - y;  // footprint rows are GL's, bottom up
      ASSERT_TRUE(x >= p.x0 && x < p.x1 && gy >= p.y0 && gy < p.y1) << x << "," << y;
    }
  EXPECT_LT((p.x1 - p.x0) * (p.y1 - p.y0), 200 * 100) << "the footprint should skip something";
  // A box behind the camera is invisible.
  Camera away = cam;
  away.center = cam.eye + (cam.eye - cam.center);
  EXPECT_FALSE(plan_slices(f, away, 200, 100, 0).visible);
}

TEST(Slices2dStacks, GatherMatchesFieldAt) {
  for (SampleType t : {SampleType::uint8, SampleType::uint16, SampleType::float32}) {
    const Field f = ramp_field({5, 4, 3}, {1, 1, 1}, t);
    for (int axis = 0; axis < 3; ++axis) {
      const auto [u, v] = plane_axes(axis);
      const std::int64_t first = 1, count = f.dims[axis] - 1;
      const std::vector<std::byte> g = gather_layers(f, axis, first, count);
      const std::size_t es = sample_size(t);
      ASSERT_EQ(g.size(), static_cast<std::size_t>(count * f.dims[u] * f.dims[v]) * es);
      std::size_t at = 0;
      for (std::int64_t l = 0; l < count; ++l)
        for (std::int64_t jv = 0; jv < f.dims[v]; ++jv)
          for (std::int64_t ju = 0; ju < f.dims[u]; ++ju, at += es) {
            std::int64_t idx[3];
            idx[axis] = first + l, idx[u] = ju, idx[v] = jv;
            double got = 0;
            if (t == SampleType::uint8) got = static_cast<double>(static_cast<std::uint8_t>(g[at]));
            if (t == SampleType::uint16) {
              std::uint16_t w;
              std::memcpy(&w, &g[at], 2);
              got = w;
            }
            if (t == SampleType::float32) {
              float w;
              std::memcpy(&w, &g[at], 4);
              got = w;
            }
            ASSERT_EQ(got, f.at(idx[0], idx[1], idx[2])) << "axis " << axis << " layer " << l;
          }
    }
  }
}

}  // namespace
}  // namespace ivie::slices2d
