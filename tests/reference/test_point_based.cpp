// Point-based chain integration (the paper's Figure 2a) in the reference renderer: the image equals
// the volume-based render's, and only the voxels the rays need are computed.
// Depends on: renderer/reference, renderer/filters (PointEvaluator), GoogleTest.
#include <gtest/gtest.h>

#include "renderer/filters/evaluator.h"
#include "renderer/filters/point_evaluator.h"
#include "renderer/reference/reference.h"
#include "renderer/volume/synthetic.h"

namespace {

using namespace ivie;

filters::Chain neighbourhood_chain() {
  return filters::parse_chain(nlohmann::json::parse(
      R"([{"op": "gaussian", "sigma": [1, 1, 0.5]}, {"op": "median", "size": 3},
          {"op": "window", "center": 600, "width": 1200}])"));
}

RenderParams zoomed_view(const Field& f, double zoom) {
  RenderParams p;
  p.camera = orbit_camera(render_box(f), 25, 35, zoom);
  p.colormap.points = {{0.1, 0, 0, 0, 0}, {0.4, 1, 0.6, 0.1, 0.3}, {1, 1, 1, 1, 0.9}};
  p.width = p.height = 48;
  return p;
}

}  // namespace

TEST(PointBased, SameImageAsVolumeBasedWithFewerVoxels) {
  const auto input = synthetic_fluorescence({96, 96, 24}, {0.2, 0.2, 0.5}, 1200, 7);
  const filters::Chain chain = neighbourhood_chain();
  ReferenceRenderer renderer;

  filters::ChainEvaluator volume_eval(std::size_t{1} << 28);
  const filters::ChainOutput whole = volume_eval.evaluate(chain, input);
  RenderParams p = zoomed_view(*input, 5.0);
  p.point_map = whole.point_map;
  const ReferenceImage by_volume = renderer.render_linear({whole.field, nullptr}, p);

  filters::ChainEvaluator point_eval(std::size_t{1} << 28);
  filters::PointEvaluator points(point_eval, chain, input);
  RenderInput lazy{input};
  lazy.voxels = [&](std::int64_t i, std::int64_t j, std::int64_t k) { return points.value(i, j, k); };
  p.point_map = points.point_map();
  const ReferenceImage by_point = renderer.render_linear(lazy, p);

  // The chain's three paths agree bit for bit (docs/filters.md) and the trilinear blend takes the
  // corners in the same order, so the images are identical, not merely close.
  ASSERT_EQ(by_point.linear.rgba.size(), by_volume.linear.rgba.size());
  EXPECT_EQ(by_point.linear.rgba, by_volume.linear.rgba);
  double sum = 0;
  for (float v : by_volume.linear.rgba) sum += v;
  EXPECT_GT(sum, 48.0 * 48.0) << "the view must show something, or the comparison is vacuous";

  // Zoomed in 5x, the rays touch only part of the volume: each memoised stage computed fewer
  // voxels than the whole (and the filters tests show no voxel is computed twice).
  const auto computed = points.voxels_computed();
  ASSERT_EQ(computed.size(), 2u);  // gaussian and median are memoised; the window is the point map
  for (std::int64_t n : computed) {
    EXPECT_GT(n, 0);
    EXPECT_LT(n, input->voxel_count());
  }
}
