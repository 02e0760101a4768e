// The CPU form's functions that take a whole field (renderer/sample/sample.h): the two ranges of a
// channel's chain output, and boundary mode's factor with its default scale from the gradient.
// Depends on: renderer/sample, renderer/volume, GoogleTest.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "renderer/sample/sample.h"
#include "renderer/volume/volume.h"

namespace ivie {
namespace {

// A 1-D field of `values` (uint16 or float32).
template <class T>
Field line(SampleType type, const std::vector<T>& values) {
  Field f = make_field({static_cast<std::int64_t>(values.size()), 1, 1}, {1, 1, 1}, type);
  std::copy(values.begin(), values.end(), f.samples_mut<T>().begin());
  finish_field(f);
  return f;
}

TEST(SampleRanges, TheFieldsValuesThroughTheMapAgainstTheMapsWholeRange) {
  const Field f = line<std::uint16_t>(SampleType::uint16, {100, 200, 300, 400});
  // The identity: both are the field's range.
  const PointMap identity;
  EXPECT_EQ(sample::finite_mapped_range(f, identity), (std::array<double, 2>{100, 400}));
  EXPECT_EQ(sample::mapped_range(f, identity), (std::array<double, 2>{100, 400}));
  // x² / 10000 sampled at 0, 100, ..., 1000: the field reaches entries 1 .. 4 of 0 .. 10.
  PointMap square;
  square.lo = 0, square.hi = 1000;
  for (int i = 0; i <= 10; ++i) square.table.push_back(i * i);
  EXPECT_EQ(sample::finite_mapped_range(f, square), (std::array<double, 2>{1, 16}));
  EXPECT_EQ(sample::mapped_range(f, square), (std::array<double, 2>{0, 100}));
  // A map that falls and rises again inside the field's range: its lowest entry there counts.
  PointMap dip = square;
  dip.table = {50, 40, 5, 30, 60, 70, 80, 90, 95, 99, 100};
  EXPECT_EQ(sample::finite_mapped_range(f, dip), (std::array<double, 2>{5, 60}));
  EXPECT_EQ(sample::mapped_range(f, dip), (std::array<double, 2>{5, 100}));
  // Non-finite samples are left out of the finite one.
  const float inf = std::numeric_limits<float>::infinity();
  const Field g = line<float>(SampleType::float32, {std::nanf(""), 2.0f, 6.0f, inf});
  EXPECT_EQ(sample::finite_mapped_range(g, identity), (std::array<double, 2>{2, 6}));
}

TEST(SampleBoundary, TheDefaultScaleIsTheGradientsRangeAboveTheThreshold) {
  const Field gradient = line<float>(SampleType::float32, {0.0f, 10.0f});
  // Scale 0: max gradient - threshold = 8, a ramp from 2 to 10.
  const sample::BoundaryFactor ramp = sample::boundary_factor({2.0, 0.0}, gradient);
  EXPECT_EQ(ramp.threshold, 2.0);
  EXPECT_EQ(ramp.inv_scale, 0.125);
  EXPECT_EQ(ramp(1.0), 0.0);
  EXPECT_EQ(ramp(6.0), 0.5);
  EXPECT_EQ(ramp(20.0), 1.0);
  EXPECT_EQ(ramp(6.0f), 0.5f);
  // A scale given is taken as it is.
  EXPECT_EQ(sample::boundary_factor({2.0, 4.0}, gradient).inv_scale, 0.25);
  // No gradient above the threshold: the step g > threshold (NaN: 0).
  const sample::BoundaryFactor step = sample::boundary_factor({10.0, 0.0}, gradient);
  EXPECT_EQ(step.inv_scale, 0.0);
  EXPECT_EQ(step(10.0), 0.0);
  EXPECT_EQ(step(10.5), 1.0);
  EXPECT_EQ(step(std::nan("")), 0.0);
  EXPECT_EQ(sample::boundary_factor({12.0, 0.0}, gradient).inv_scale, 0.0);
}

}  // namespace
}  // namespace ivie
