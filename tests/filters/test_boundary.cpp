// The boundary histogram recovers known iso-values; the maxima finder; bleach correction on a
// volume with a known exponential decay. Depends on: renderer/filters, GoogleTest.
#include <gtest/gtest.h>

#include "renderer/core/errors.h"
#include "renderer/filters/boundary.h"
#include "renderer/filters/evaluator.h"
#include "renderer/filters/ops.h"
#include "tests/filters/reference.h"

using namespace ivie;
using namespace ivie::test;
using nlohmann::json;

namespace {

// Three materials (20, 100, 200) separated by two oblique planes (so voxels sample every
// sub-voxel offset from the boundaries), edges blurred by a Gaussian of 1 voxel, plus noise.
// The boundaries' iso-values are the midpoints 60 and 150.
Field three_materials(double noise, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, noise);
  const double a = 0.8, b = 0.48, c = 0.36;  // unit normal (0.64 + 0.2304 + 0.1296 = 1)
  return function_field({48, 48, 32}, {1, 1, 1}, [&](I i, I j, I k) {
    const double d = a * double(i) + b * double(j) + c * double(k);
    auto step = [](double x) { return 0.5 * std::erfc(-x / std::sqrt(2.0)); };
    return 20 + 80 * step(d - 22) + 100 * step(d - 40) + n(rng);
  });
}

}  // namespace

TEST(Boundary, MaximaAndProminence) {
  // Peaks at 2 (height 5) and 6 (height 3, saddle 1 at 4); a plateau peak at 9..10 (height 2).
  const std::vector<double> c{0, 1, 5, 2, 1, 2, 3, 1, 0, 2, 2, 0};
  const auto m = filters::prominent_maxima(c);
  ASSERT_EQ(m.size(), 3u);
  EXPECT_EQ(m[0].first, 2);
  EXPECT_EQ(m[0].second, 5);  // highest: above the lower of its sides' minima (0)
  EXPECT_EQ(m[1].first, 6);
  EXPECT_EQ(m[1].second, 2);  // 3 above the saddle 1 on the way to the higher peak
  EXPECT_EQ(m[2].first, 9.5);
  EXPECT_EQ(m[2].second, 2);  // 2 above its left saddle 0 (its right side ends)
}

TEST(Boundary, RecoversTheIsoValuesOfKnownMaterials) {
  const Field f = three_materials(4.0, 11);
  filters::BoundaryOptions o;
  o.bins = 64;
  o.threshold = 80;
  const auto h = filters::boundary_histogram(f, o);
  ASSERT_GE(h.iso_values.size(), 2u);
  const double w = (h.hi - h.lo) / h.bins;
  std::vector<double> top{h.iso_values[0].value, h.iso_values[1].value};
  std::sort(top.begin(), top.end());
  EXPECT_NEAR(top[0], 60, w) << "bin width " << w;
  EXPECT_NEAR(top[1], 150, w) << "bin width " << w;
  // Thinned: at most the 20% above the threshold, and about one voxel layer per boundary
  // (each plane crosses ~48 x 32 / 0.8 columns once).
  EXPECT_LE(h.boundary_voxels, f.voxel_count() / 5);
  EXPECT_GT(h.boundary_voxels, 2 * 48 * 32 / 2);
  // Multiscale: the same two iso-values at every pre-smoothing scale.
  for (const auto& hs : filters::boundary_histograms(f, o, {0.5, 1.0, 2.0})) {
    ASSERT_GE(hs.iso_values.size(), 2u) << hs.presmooth;
    std::vector<double> t{hs.iso_values[0].value, hs.iso_values[1].value};
    std::sort(t.begin(), t.end());
    EXPECT_NEAR(t[0], 60, w) << hs.presmooth;
    EXPECT_NEAR(t[1], 150, w) << hs.presmooth;
  }
  const json j = filters::to_json(h);
  EXPECT_EQ(j["counts"].size(), 64u);
  EXPECT_EQ(j["iso_values"][0]["value"], h.iso_values[0].value);
}

TEST(Boundary, AbsoluteThresholdAndOptionValidation) {
  const Field f = three_materials(0.0, 1);
  filters::BoundaryOptions o;
  o.percentile = false;
  o.threshold = 1e9;  // nothing is a boundary
  const auto h = filters::boundary_histogram(f, o);
  EXPECT_EQ(h.boundary_voxels, 0);
  EXPECT_TRUE(h.iso_values.empty());
  const auto parsed = filters::parse_boundary_options(json{{"bins", 32}, {"percentile", false}, {"threshold", 7}}, "q");
  EXPECT_EQ(parsed.bins, 32);
  EXPECT_EQ(parsed.threshold, 7);
  try {
    filters::parse_boundary_options(json{{"threshold", 150}}, "q");
    FAIL();
  } catch (const UserError& e) {
    EXPECT_EQ(e.field(), "q.threshold");  // a percentile above 100
  }
}

TEST(Bleach, UndoesAKnownExponentialDecay) {
  // Four bright rods along z on a background of 100; the rods' signal above background decays
  // as exp(-0.06 z). Noise sigma 10.
  const double rate = 0.06, bg = 100;
  std::mt19937 rng(4);
  std::normal_distribution<double> n(0, 10);
  auto rod = [](I i, I j) {
    for (auto [cx, cy] : {std::pair{8, 8}, {24, 8}, {8, 24}, {24, 24}})
      if ((i - cx) * (i - cx) + (j - cy) * (j - cy) <= 16) return true;
    return false;
  };
  const Dims d{32, 32, 24};
  const Field f = function_field(d, {1, 1, 1}, [&](I i, I j, I k) {
    return bg + (rod(i, j) ? 900 * std::exp(-rate * double(k)) : 0.0) + n(rng);
  });
  const auto out = filters::apply_stage(filters::parse_chain(json::parse(R"([{"op": "bleach_correction"}])"))[0], f);
  // Per slice, the rods' mean above the background must be the first slice's (900) again.
  // Noise: ~200 rod voxels per slice, sigma 10 / sqrt(200) < 1 on a mean of 900; the fit over
  // 24 slices is better still. 1% (9 units) leaves room for the background estimate's bias.
  for (I k = 0; k < d[2]; ++k) {
    double sum = 0, count = 0;
    for (I j = 0; j < d[1]; ++j)
      for (I i = 0; i < d[0]; ++i)
        if (rod(i, j)) {
          sum += out->at(i, j, k) - bg;
          count += 1;
        }
    EXPECT_NEAR(sum / count, 900, 9) << "slice " << k;
  }
  double background = 0;
  std::vector<float> samples(f.samples<float>().begin(), f.samples<float>().end());
  const auto gains = filters::bleach_gains(samples, d, background);
  EXPECT_NEAR(background, bg, 1.0);
  EXPECT_NEAR(gains.back(), std::exp(rate * 23), 0.01 * std::exp(rate * 23));
}
