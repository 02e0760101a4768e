// The embedded demo volume: shape, spacing, determinism and the photobleaching decay along z (its
// cost at start-up is bench_volume_load's volume_load/make_demo_volume). Depends on:
// renderer/volume (demo.h), GoogleTest.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "renderer/volume/demo.h"

using namespace ivie;

namespace {

// The mean of slice k of a channel.
double slice_mean(const Field& f, std::int64_t k) {
  const auto s = f.samples<std::uint16_t>();
  const auto plane = static_cast<std::size_t>(f.dims[0] * f.dims[1]);
  double sum = 0;
  for (std::size_t i = 0; i < plane; ++i) sum += s[static_cast<std::size_t>(k) * plane + i];
  return sum / static_cast<double>(plane);
}

TEST(Demo, ShapeSpacingAndTypes) {
  const Volume v = make_demo_volume();
  EXPECT_EQ(v.name, "demo");
  EXPECT_EQ(v.unit, "µm");
  ASSERT_EQ(v.channel_count(), 2);
  EXPECT_EQ(v.dims(), (Dims{192, 192, 48}));
  EXPECT_EQ(v.spacing(), (Spacing{0.2, 0.2, 0.5}));
  EXPECT_GT(v.spacing()[2] / v.spacing()[0], 2.0) << "the demo is meant to be anisotropic";
  for (int c = 0; c < 2; ++c) {
    const Field& f = v.channel(c);
    EXPECT_EQ(f.type, SampleType::uint16);
    EXPECT_EQ(f.dims, v.dims());
    // A dim background near the camera offset (100) and a real signal well above it.
    EXPECT_GE(f.range[0], 80) << c;
    EXPECT_LE(f.range[0], 110) << c;
    EXPECT_GT(f.range[1], 1000) << c;
  }
  EXPECT_NE(v.channels[0], v.channels[1]);
  EXPECT_NE(v.channel(0).id, v.channel(1).id);
}

TEST(Demo, ShapeIsAParameter) {
  DemoOptions o;
  o.dims = {64, 48, 16};
  o.spacing = {0.3, 0.3, 0.9};
  const Volume v = make_demo_volume(o);
  EXPECT_EQ(v.dims(), (Dims{64, 48, 16}));
  EXPECT_EQ(v.spacing(), (Spacing{0.3, 0.3, 0.9}));
  EXPECT_GT(v.channel(0).range[1], 1000) << "the cell scales with the box";
}

TEST(Demo, Deterministic) {
  const Volume a = make_demo_volume(), b = make_demo_volume();
  DemoOptions other;
  other.seed = 2;
  const Volume c = make_demo_volume(other);
  for (int ch = 0; ch < 2; ++ch) {
    EXPECT_EQ(a.channel(ch).bytes, b.channel(ch).bytes) << ch;
    EXPECT_NE(a.channel(ch).bytes, c.channel(ch).bytes) << "the seed changes the noise " << ch;
  }
}

TEST(Demo, BleachingDecaysAlongZ) {
  // The same noise-free cell without bleaching (an enormous decay length) is the reference: the
  // ratio of the two volumes' slice means above the camera offset must be exp(-z / L) for any
  // cell shape. Rounding to whole grey levels is the only error: at most 0.5 per voxel, so the
  // ratio a/b is off by at most a/b * (0.5/a + 0.5/b) (the bound, not a fitted number).
  DemoOptions bleached, reference;
  bleached.noise = reference.noise = false;
  reference.bleach_length = 1e12;
  const Volume a = make_demo_volume(bleached), b = make_demo_volume(reference);
  constexpr double offset = 100;  // grey levels (demo.cpp's camera)
  for (int ch = 0; ch < 2; ++ch)
    for (std::int64_t k : {0, 8, 16, 24, 32, 40, 47}) {
      const double ma = slice_mean(a.channel(ch), k) - offset;
      const double mb = slice_mean(b.channel(ch), k) - offset;
      const double z = static_cast<double>(k) * bleached.spacing[2];
      EXPECT_NEAR(ma / mb, std::exp(-z / bleached.bleach_length), ma / mb * (0.5 / ma + 0.5 / mb))
          << "ch " << ch << " k " << k;
    }
}

TEST(Demo, BleachingIsMeasurableInTheNoisyData) {
  // The default (noisy) volume against the noise-free unbleached one, over the voxels where the
  // latter has at least 50 photons (500 grey levels): chosen without the noisy data, and bright
  // enough (>= 15 photons even at the bottom) that clipping at zero photons never happens. The
  // noise has zero mean; over >= 1000 such voxels its relative effect on the sum is below
  // 1/sqrt(15 * 1000) = 0.8 %, so 2.5 % is a 3-sigma bound.
  DemoOptions reference;
  reference.noise = false;
  reference.bleach_length = 1e12;
  const Volume a = make_demo_volume(), b = make_demo_volume(reference);
  constexpr double offset = 100;
  for (int ch = 0; ch < 2; ++ch) {
    int measured = 0;
    std::int64_t deepest = 0;
    for (std::int64_t k = 0; k < 48; ++k) {
      const auto sa = a.channel(ch).samples<std::uint16_t>();
      const auto sb = b.channel(ch).samples<std::uint16_t>();
      const auto plane = static_cast<std::size_t>(192 * 192);
      double sum_a = 0, sum_b = 0;
      std::size_t n = 0;
      for (std::size_t i = static_cast<std::size_t>(k) * plane;
           i < static_cast<std::size_t>(k + 1) * plane; ++i)
        if (sb[i] >= offset + 500) {
          sum_a += sa[i] - offset;
          sum_b += sb[i] - offset;
          ++n;
        }
      if (n < 1000) continue;
      const double z = static_cast<double>(k) * 0.5;
      EXPECT_NEAR(sum_a / sum_b, std::exp(-z / 20.0), 0.025 * std::exp(-z / 20.0))
          << "ch " << ch << " k " << k;
      ++measured;
      deepest = k;
    }
    // Enough slices, and deep enough that the decay (to exp(-6/20) = 0.74 or below) is far
    // larger than the tolerance.
    EXPECT_GE(measured, 5) << "ch " << ch;
    EXPECT_GE(deepest, 12) << "ch " << ch;
  }
}

}  // namespace
