// sample::sharp_fraction and sharp_scene: which scenes the methods' defaults treat as sharp
// (pre-integrated, shear-warp's finer intermediate image). Depends on: renderer/sample,
// renderer/volume (synthetic fields).
#include <gtest/gtest.h>

#include <cmath>

#include "renderer/sample/sample.h"
#include "renderer/volume/synthetic.h"
#include "tests/common/sample_scenes.h"

namespace ivie {
namespace {

const PointMap kIdentity;

TEST(Sharp, BinaryDataUnderARampIsSharpSmoothDataIsNot) {
  const auto skeleton = binary_skeleton({64, 64, 64});
  const ColorMap ramp{{{0, 0, 0, 0, 0}, {255, 1, 1, 1, 0.8}}};
  // Every visible voxel of a one-voxel line has clear neighbours: most pairs jump by 0.8.
  EXPECT_GT(sample::sharp_fraction(*skeleton, ramp, kIdentity), 2 * sample::kSharpFraction);
  // The same lines under a faint map (0.05 at the top) change by less than kSharpStep anywhere.
  const ColorMap faint{{{0, 0, 0, 0, 0}, {255, 1, 1, 1, 0.05}}};
  EXPECT_EQ(sample::sharp_fraction(*skeleton, faint, kIdentity), 0.0);
  // Smooth spots under a map over their whole range: a few percent of the range per voxel.
  const auto smooth = test::spots({48, 48, 48}, {1, 1, 1}, SampleType::uint8, {{0.5, 0.5, 0.5, 0.25}});
  EXPECT_LT(sample::sharp_fraction(*smooth, ramp, kIdentity), 0.1 * sample::kSharpFraction);
  // ...and under a map over 4% of it (opacity 0 to 0.9 between 120 and 130): sharp.
  const ColorMap steep{{{120, 0, 0, 0, 0}, {130, 1, 1, 1, 0.9}}};
  EXPECT_GT(sample::sharp_fraction(*smooth, steep, kIdentity), sample::kSharpFraction);
}

TEST(Sharp, ANarrowMapOnWideDataIsResolved) {
  // Values over 1e-30 .. 1e30 and a map over [1e-12, 1e-10]: a table over the data range would
  // put the whole map inside one entry and see nothing visible change.
  const auto wide = test::wide_range_spots({40, 36, 28});
  const ColorMap narrow{{{1e-12, 0, 0, 0, 0}, {1e-10, 1, 1, 1, 0.9}}};
  EXPECT_GT(sample::sharp_fraction(*wide, narrow, kIdentity), 0.01);
}

TEST(Sharp, NonFiniteVoxelsAreLeftOutAndTheAnswerIsCached) {
  const auto f = test::nonfinite_spots({40, 36, 28});
  const ColorMap map{{{6000, 0, 0, 0, 0}, {60000, 1, 1, 1, 0.5}}};
  const double a = sample::sharp_fraction(*f, map, kIdentity);
  EXPECT_TRUE(std::isfinite(a));
  EXPECT_GE(a, 0.0);
  EXPECT_LE(a, 1.0);
  EXPECT_EQ(sample::sharp_fraction(*f, map, kIdentity), a);
}

TEST(Sharp, OnlyCompositeScenesAreSharp) {
  const auto skeleton = binary_skeleton({32, 32, 32});
  RenderParams p;
  p.colormap = ColorMap{{{0, 0, 0, 0, 0}, {255, 1, 1, 1, 0.8}}};
  const RenderInput in(skeleton);
  EXPECT_TRUE(sample::sharp_scene(in, p));
  p.mode = Mode::mip;  // a projection takes no samples between which anything is missed
  EXPECT_FALSE(sample::sharp_scene(in, p));
}

}  // namespace
}  // namespace ivie
