// The chain's integrations: the volume cache (what an edit recomputes), folded point
// operations, slice-based == volume-based, background completion, point-based memoisation.
// Depends on: renderer/filters, tests/filters/reference.h, GoogleTest.
#include <gtest/gtest.h>

#include "renderer/filters/evaluator.h"
#include "renderer/filters/point_evaluator.h"
#include "tests/filters/reference.h"

using namespace ivie;
using namespace ivie::test;
using nlohmann::json;

namespace {

std::shared_ptr<const Field> volume(unsigned seed = 2) {
  return std::make_shared<const Field>(random_field({12, 11, 10}, {0.5, 0.5, 1.5}, SampleType::uint16, 0, 4000, seed));
}

filters::Chain chain(const json& j) { return filters::parse_chain(j); }

const json kChain = json::parse(R"([
  {"op": "gaussian", "sigma": [1, 1, 0.5]},
  {"op": "intensity_table", "points": [[0, 0], [2000, 3000], [4000, 3500]]},
  {"op": "median", "size": 3},
  {"op": "unsharp", "gamma": 2, "sigma": 1},
  {"op": "window", "center": 2000, "width": 3000}
])");

// Same results bit for bit: slices and bricks run the same kernels on the same inputs.
void expect_same(const Field& a, const Field& b, std::int64_t z0 = 0) {
  ASSERT_EQ(a.dims[0], b.dims[0]);
  ASSERT_EQ(a.dims[1], b.dims[1]);
  for (I k = 0; k < b.dims[2]; ++k)
    for (I j = 0; j < b.dims[1]; ++j)
      for (I i = 0; i < b.dims[0]; ++i) ASSERT_EQ(a.at(i, j, k + z0), b.at(i, j, k)) << i << "," << j << "," << k;
}

}  // namespace

TEST(Evaluator, EditingALateStageRecomputesOnlyFromThere) {
  filters::ChainEvaluator ev(1 << 28);
  const auto in = volume();
  auto c = chain(kChain);
  ev.evaluate(c, in);
  EXPECT_EQ(ev.stats().computations, 4u);  // four voxel stages; the window folds
  c[3].params["gamma"] = 5;                // edit the last voxel stage
  ev.evaluate(c, in);
  EXPECT_EQ(ev.stats().computations, 5u);
  c[2].params["size"] = 5;  // edit stage 2: stages 2 and 3 again
  ev.evaluate(c, in);
  EXPECT_EQ(ev.stats().computations, 7u);
}

TEST(Evaluator, PointAndColourMapEditsRecomputeNothing) {
  filters::ChainEvaluator ev(1 << 28);
  const auto in = volume();
  auto c = chain(kChain);
  const auto first = ev.evaluate(c, in);
  const auto before = ev.stats().computations;
  // A colour-map edit re-evaluates the same chain: nothing is computed, the same field returns.
  const auto again = ev.evaluate(c, in);
  EXPECT_EQ(ev.stats().computations, before);
  EXPECT_EQ(again.field.get(), first.field.get());
  // A trailing point-operation edit only changes the PointMap.
  c[4].params["width"] = 1000;
  c.push_back(chain(json::parse(R"([{"op": "gamma", "gamma": 2}])"))[0]);
  const auto edited = ev.evaluate(c, in);
  EXPECT_EQ(ev.stats().computations, before);
  EXPECT_EQ(edited.field.get(), first.field.get());
  EXPECT_NE(edited.point_map, first.point_map);
  // Disabling a trailing stage is a point edit too.
  c[4].enabled = false;
  ev.evaluate(c, in);
  EXPECT_EQ(ev.stats().computations, before);
}

TEST(Evaluator, FoldedPointMapMatchesVoxelEvaluation) {
  // The folded map applied to the field equals the same point ops run on its voxels (a chain
  // with a trailing neighbourhood no-op forces voxel evaluation), up to the table's linear
  // interpolation: 4096 samples over a range of ~4000 on a window and gamma with slope <= 2e-3
  // per unit give < 1e-3 absolute error.
  filters::ChainEvaluator ev(1 << 28);
  const auto in = volume();
  const auto folded = ev.evaluate(chain(json::parse(R"([{"op": "gaussian", "sigma": 1},
      {"op": "window", "center": 1500, "width": 2000}, {"op": "gamma", "gamma": 0.7}])")), in);
  const auto voxel = ev.evaluate(chain(json::parse(R"([{"op": "gaussian", "sigma": 1},
      {"op": "window", "center": 1500, "width": 2000}, {"op": "gamma", "gamma": 0.7}, {"op": "mean", "size": 1}])")), in);
  ASSERT_FALSE(folded.point_map.identity());
  double worst = 0;
  for (I k = 0; k < in->dims[2]; ++k)
    for (I j = 0; j < in->dims[1]; ++j)
      for (I i = 0; i < in->dims[0]; ++i)
        worst = std::max(worst, std::abs(folded.point_map(folded.field->at(i, j, k)) - voxel.field->at(i, j, k)));
  EXPECT_LT(worst, 2e-3);
  // Only point operations: the input itself is the field, untouched.
  const auto only = ev.evaluate(chain(json::parse(R"([{"op": "window", "center": 10, "width": 5}])")), in);
  EXPECT_EQ(only.field.get(), in.get());
}

TEST(Evaluator, CacheStaysWithinBudget) {
  const auto in = volume();
  const std::size_t one = static_cast<std::size_t>(in->voxel_count()) * 4;
  filters::ChainEvaluator ev(2 * one + one / 2);  // room for two float results
  ev.evaluate(chain(kChain), in);                  // four results
  const auto s = ev.stats();
  EXPECT_LE(s.bytes, s.budget_bytes);
  EXPECT_EQ(s.entries, 2u);
  EXPECT_EQ(s.evictions, 2u);
  // The two most recent (the last stages) survive: re-evaluating computes nothing.
  ev.evaluate(chain(kChain), in);
  EXPECT_EQ(ev.stats().computations, 4u);
}

TEST(Evaluator, SlicesMatchTheVolume) {
  const auto in = volume();
  filters::ChainEvaluator whole(1 << 28);
  const auto full = whole.evaluate(chain(kChain), in);
  for (int axis = 0; axis < 3; ++axis) {
    filters::ChainEvaluator ev(1 << 28);  // empty cache: every stage runs on the slab
    const I n = in->dims[static_cast<std::size_t>(axis)];
    const auto s = ev.evaluate_slices(chain(kChain), in, axis, 3, n - 4);
    EXPECT_EQ(ev.stats().computations, 0u);
    EXPECT_EQ(ev.stats().slab_computations, 4u);
    ASSERT_EQ(s.slab->dims[static_cast<std::size_t>(axis)], n - 7);
    for (I k = 0; k < s.slab->dims[2]; ++k)
      for (I j = 0; j < s.slab->dims[1]; ++j)
        for (I i = 0; i < s.slab->dims[0]; ++i) {
          filters::Index3 p{i, j, k};
          p[static_cast<std::size_t>(axis)] += 3;
          ASSERT_EQ(s.slab->at(i, j, k), full.field->at(p[0], p[1], p[2])) << axis;
        }
    EXPECT_TRUE(s.point_map_exact);  // a trailing window needs no statistics
  }
}

TEST(Evaluator, SlicesReuseCachedStagesAndWholeInputStages) {
  const auto in = volume();
  filters::ChainEvaluator ev(1 << 28);
  // bleach_correction needs every slice of its input: it (and the Gaussian before it) runs
  // volume-based, the median after it on the slab.
  const auto c = chain(json::parse(R"([{"op": "gaussian", "sigma": 1}, {"op": "bleach_correction"},
                                       {"op": "median", "size": 3}])"));
  const auto s = ev.evaluate_slices(c, in, 2, 4, 6);
  EXPECT_EQ(ev.stats().computations, 2u);
  EXPECT_EQ(ev.stats().slab_computations, 1u);
  const auto full = ev.evaluate(c, in);
  expect_same(*full.field, *s.slab, 4);
  // Now everything is cached: slices come straight from the cached volume.
  ev.evaluate_slices(c, in, 2, 0, 3);
  EXPECT_EQ(ev.stats().slab_computations, 1u);
}

TEST(Evaluator, BackgroundCompletionFillsTheCache) {
  const auto in = volume();
  filters::ChainEvaluator ev(1 << 28);
  auto future = ev.evaluate_async(chain(kChain), in);
  const auto done = future.get();
  EXPECT_EQ(ev.stats().computations, 4u);
  const auto again = ev.evaluate(chain(kChain), in);
  EXPECT_EQ(again.field.get(), done.field.get());
  EXPECT_EQ(ev.stats().computations, 4u);
}

TEST(Evaluator, ConcurrentCallersComputeEachStageOnce) {
  const auto in = volume();
  filters::ChainEvaluator ev(1 << 28);
  std::vector<std::shared_future<filters::ChainOutput>> futures;
  for (int t = 0; t < 4; ++t) futures.push_back(ev.evaluate_async(chain(kChain), in));
  for (auto& f : futures) EXPECT_EQ(f.get().field.get(), futures[0].get().field.get());
  EXPECT_EQ(ev.stats().computations, 4u);
}

TEST(PointEvaluator, MatchesTheVolumeAndComputesEachVoxelOnce) {
  const auto in = volume();
  filters::ChainEvaluator ev(1 << 28);
  const auto c = chain(kChain);
  const auto full = ev.evaluate(c, in);
  filters::ChainEvaluator fresh(1 << 28);
  filters::PointEvaluator pe(fresh, c, in, 4);
  // Visit every voxel twice, in an order that is not the memory order.
  for (int pass = 0; pass < 2; ++pass)
    for (I i = in->dims[0] - 1; i >= 0; --i)
      for (I k = 0; k < in->dims[2]; ++k)
        for (I j = 0; j < in->dims[1]; ++j) ASSERT_EQ(pe.value(i, j, k), full.field->at(i, j, k));
  const auto counts = pe.voxels_computed();
  ASSERT_EQ(counts.size(), 4u);  // gaussian, intensity table, median, unsharp memoised
  for (auto n : counts) EXPECT_EQ(n, in->voxel_count());
  EXPECT_EQ(fresh.stats().computations, 0u);  // nothing volume-based
  EXPECT_EQ(pe.point_map(), full.point_map);
}

TEST(PointEvaluator, ComputesOnlyWhatASampleNeeds) {
  const auto in = volume();
  filters::ChainEvaluator ev(1 << 28);
  filters::PointEvaluator pe(ev, chain(json::parse(R"([{"op": "mean", "size": 3}, {"op": "median", "size": 3}])")), in, 4);
  pe.value(0, 0, 0);
  const auto counts = pe.voxels_computed();
  // The median's brick [0,4)^3 needs the mean on [0,5)^3: bricks [0,8)^3 of the 4-bricks.
  EXPECT_EQ(counts[1], 4 * 4 * 4);
  EXPECT_EQ(counts[0], 8 * 8 * 8);
}
