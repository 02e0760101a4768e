// Every operator against a brute-force reference (direct m^3 loops, replicate borders, double
// precision) on small random volumes, plus the analytic cases and the sample types.
// Depends on: renderer/filters, tests/filters/reference.h, GoogleTest.
#include <gtest/gtest.h>

#include "renderer/filters/evaluator.h"
#include "renderer/core/errors.h"
#include "renderer/filters/ops.h"
#include "tests/filters/reference.h"

using namespace ivie;
using namespace ivie::test;
using nlohmann::json;

namespace {

filters::Stage stage(const json& j) { return filters::parse_chain(json::array({j}))[0]; }

// Odd sizes in every axis so windows straddle both borders; anisotropic spacing.
const Dims kDims{9, 8, 7};
const Spacing kSpacing{0.5, 0.75, 2.0};

Field random_volume(unsigned seed = 1) { return random_field(kDims, kSpacing, SampleType::float32, 0, 100, seed); }

// float32 arithmetic against double: a sum of up to 15^3 terms of magnitude <= 100 with
// weights summing to ~1 loses at most a few ulps of 100 per term: 1e-3 is ample yet far below
// any real mistake (a wrong border or offset changes values by O(10)).
constexpr double kTol = 1e-3;

void expect_matches(const json& op, const std::function<double(const Ref&, I, I, I)>& reference, double tol = kTol) {
  const Field in = random_volume();
  const Ref g(in);
  const auto out = filters::apply_stage(stage(op), in);
  ASSERT_EQ(out->type, SampleType::float32);
  EXPECT_LE(max_abs_diff(*out, g.map(reference)), tol) << op.dump();
}

double median_of(std::vector<double> w) {
  std::nth_element(w.begin(), w.begin() + static_cast<long>(w.size() / 2), w.end());
  return w[w.size() / 2];
}

}  // namespace

TEST(Ops, ConvolveMatchesDirectSum) {
  for (int size : {1, 3, 5}) {
    std::vector<double> mask;
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(-1, 1);
    for (int i = 0; i < size * size * size; ++i) mask.push_back(u(rng));
    const I r = size / 2;
    // Convolution: out(x) = sum_j mask[j] g(x - (j - r)), mask x fastest (scipy.ndimage.convolve).
    expect_matches({{"op", "convolve"}, {"size", size}, {"mask", mask}}, [&](const Ref& g, I i, I j, I k) {
      double s = 0;
      for (I c = 0; c < size; ++c)
        for (I b = 0; b < size; ++b)
          for (I a = 0; a < size; ++a)
            s += mask[static_cast<std::size_t>((c * size + b) * size + a)] * g.at(i - (a - r), j - (b - r), k - (c - r));
      return s;
    });
  }
}

TEST(Ops, MeanMatchesWindowAverage) {
  for (int size : {3, 5, 15})
    expect_matches({{"op", "mean"}, {"size", size}}, [&](const Ref& g, I i, I j, I k) {
      const auto w = window(g, i, j, k, size / 2);
      double s = 0;
      for (double x : w) s += x;
      return s / static_cast<double>(w.size());
    });
}

TEST(Ops, GaussianMatchesDirectProductKernel) {
  const std::vector<double> sigma{1.0, 0.6, 0.3};
  const auto wx = ref_gaussian(sigma[0]), wy = ref_gaussian(sigma[1]), wz = ref_gaussian(sigma[2]);
  const I rx = static_cast<I>(wx.size() / 2), ry = static_cast<I>(wy.size() / 2), rz = static_cast<I>(wz.size() / 2);
  auto ref = [&](const Ref& g, I i, I j, I k) {
    double s = 0;
    for (I c = -rz; c <= rz; ++c)
      for (I b = -ry; b <= ry; ++b)
        for (I a = -rx; a <= rx; ++a)
          s += wx[static_cast<std::size_t>(a + rx)] * wy[static_cast<std::size_t>(b + ry)] *
               wz[static_cast<std::size_t>(c + rz)] * g.at(i + a, j + b, k + c);
    return s;
  };
  expect_matches({{"op", "gaussian"}, {"sigma", sigma}}, ref);
  // The same sigma in physical units: sigma_voxels = sigma_physical / spacing.
  expect_matches({{"op", "gaussian"},
                  {"sigma", {sigma[0] * kSpacing[0], sigma[1] * kSpacing[1], sigma[2] * kSpacing[2]}},
                  {"units", "physical"}},
                 ref);
}

TEST(Ops, MedianMatchesSortedWindow) {
  for (int size : {3, 5, 7})
    expect_matches({{"op", "median"}, {"size", size}},
                   [&](const Ref& g, I i, I j, I k) { return median_of(window(g, i, j, k, size / 2)); },
                   0.0);  // a median selects one of the (float) input values: exact
}

TEST(Ops, DilateErodeMatchWindowExtremes) {
  for (int size : {3, 5}) {
    expect_matches({{"op", "dilate"}, {"size", size}}, [&](const Ref& g, I i, I j, I k) {
      const auto w = window(g, i, j, k, size / 2);
      return *std::max_element(w.begin(), w.end());
    }, 0.0);
    expect_matches({{"op", "erode"}, {"size", size}}, [&](const Ref& g, I i, I j, I k) {
      const auto w = window(g, i, j, k, size / 2);
      return *std::min_element(w.begin(), w.end());
    }, 0.0);
  }
}

namespace {
double lap(const Ref& g, I i, I j, I k) {
  return g.at(i - 1, j, k) + g.at(i + 1, j, k) + g.at(i, j - 1, k) + g.at(i, j + 1, k) + g.at(i, j, k - 1) +
         g.at(i, j, k + 1) - 6 * g.at(i, j, k);
}
double grad(const Ref& g, I i, I j, I k) {
  const double gx = (g.at(i + 1, j, k) - g.at(i - 1, j, k)) / (2 * g.s[0]);
  const double gy = (g.at(i, j + 1, k) - g.at(i, j - 1, k)) / (2 * g.s[1]);
  const double gz = (g.at(i, j, k + 1) - g.at(i, j, k - 1)) / (2 * g.s[2]);
  return std::sqrt(gx * gx + gy * gy + gz * gz);
}
}  // namespace

TEST(Ops, StencilsMatchDirectFormulas) {
  expect_matches({{"op", "laplacian"}}, lap);
  expect_matches({{"op", "sharpen"}}, [](const Ref& g, I i, I j, I k) { return g.at(i, j, k) - lap(g, i, j, k); });
  expect_matches({{"op", "gradient_magnitude"}}, grad);
  expect_matches({{"op", "gradient_threshold"}, {"threshold", 60}},
                 [](const Ref& g, I i, I j, I k) { return grad(g, i, j, k) > 60 ? g.at(i, j, k) : 0.0; });
}

TEST(Ops, UnsharpMatchesDefinition) {
  const auto w = ref_gaussian(0.8);
  const I r = static_cast<I>(w.size() / 2);
  expect_matches({{"op", "unsharp"}, {"gamma", 3}, {"sigma", 0.8}}, [&](const Ref& g, I i, I j, I k) {
    double s = 0;
    for (I c = -r; c <= r; ++c)
      for (I b = -r; b <= r; ++b)
        for (I a = -r; a <= r; ++a)
          s += w[static_cast<std::size_t>(a + r)] * w[static_cast<std::size_t>(b + r)] * w[static_cast<std::size_t>(c + r)] *
               g.at(i + a, j + b, k + c);
    return g.at(i, j, k) + 3 * (g.at(i, j, k) - s);
  }, 4 * kTol);  // gamma = 3 amplifies the Gaussian's rounding 4x
}

TEST(Ops, DiffusionMatchesExplicitIterations) {
  const double kappa = 20, step = 0.15;
  const int iterations = 3;
  const Field in = random_volume();
  Ref g(in);
  for (int it = 0; it < iterations; ++it)
    g = g.map([&](const Ref& h, I i, I j, I k) {
      const double c = h.at(i, j, k);
      double s = 0;
      for (double n : {h.at(i - 1, j, k), h.at(i + 1, j, k), h.at(i, j - 1, k), h.at(i, j + 1, k), h.at(i, j, k - 1),
                       h.at(i, j, k + 1)})
        s += (n - c) * std::exp(-((n - c) / kappa) * ((n - c) / kappa));
      return c + step * s;
    });
  const auto out = filters::apply_stage(
      stage({{"op", "diffusion"}, {"kappa", kappa}, {"iterations", iterations}, {"step", step}}), in);
  EXPECT_LE(max_abs_diff(*out, g), kTol);
}

TEST(Ops, PointOperationsMatchDefinitions) {
  expect_matches({{"op", "intensity_table"}, {"points", {{10, 0}, {50, 200}, {90, 100}}}},
                 [](const Ref& g, I i, I j, I k) {
                   const double v = g.at(i, j, k);
                   if (v <= 10) return 0.0;
                   if (v >= 90) return 100.0;
                   return v < 50 ? (v - 10) / 40 * 200 : 200 - (v - 50) / 40 * 100;
                 });
  expect_matches({{"op", "window"}, {"center", 40}, {"width", 30}},
                 [](const Ref& g, I i, I j, I k) { return std::clamp((g.at(i, j, k) - 25) / 30, 0.0, 1.0); }, 1e-6);
  const Field in = random_volume();
  const double lo = in.range[0], hi = in.range[1];
  expect_matches({{"op", "gamma"}, {"gamma", 0.5}}, [&](const Ref& g, I i, I j, I k) {
    return lo + (hi - lo) * std::pow((g.at(i, j, k) - lo) / (hi - lo), 0.5);
  });
}

TEST(Ops, EqualizeFlattensTheHistogram) {
  // Reference: the fraction of voxels below each value. With 4096 bins on distinct random
  // values, the binned CDF is within 1/bins-ish of the exact rank; scaled to the range.
  const Field in = random_field({20, 20, 10}, {1, 1, 1}, SampleType::float32, 0, 100, 3);
  const auto out = filters::apply_stage(stage({{"op", "equalize"}, {"bins", 4096}}), in);
  std::vector<double> sorted;
  for (I k = 0; k < 10; ++k)
    for (I j = 0; j < 20; ++j)
      for (I i = 0; i < 20; ++i) sorted.push_back(in.at(i, j, k));
  std::sort(sorted.begin(), sorted.end());
  const double lo = in.range[0], hi = in.range[1], n = static_cast<double>(sorted.size());
  double worst = 0;
  for (I k = 0; k < 10; ++k)
    for (I j = 0; j < 20; ++j)
      for (I i = 0; i < 20; ++i) {
        const double rank = static_cast<double>(std::upper_bound(sorted.begin(), sorted.end(), in.at(i, j, k)) - sorted.begin());
        worst = std::max(worst, std::abs((out->at(i, j, k) - lo) / (hi - lo) - rank / n));
      }
  // Binning moves a value's CDF by at most its bin's share (a few voxels in 4000: < 0.01).
  EXPECT_LT(worst, 0.01);
}

// NaN samples (a float volume may hold them: transparent) index no table: a point map keeps
// them NaN, and equalize's statistics leave them out. A NaN first sample made the range NaN, so
// equalize did nothing; the intensity table gave NaN its last entry (opaque where mapped).
TEST(Ops, NaNSamplesStayNaNAndLeavePointStatisticsAlone) {
  // Squared uniform values: far from equalized, so doing nothing cannot pass.
  Field in = random_field({20, 20, 10}, {1, 1, 1}, SampleType::float32, 0, 10, 3);
  for (float& v : in.samples_mut<float>()) v *= v;
  const std::size_t kNan[] = {0, 777, 3999};
  for (const std::size_t i : kNan) in.samples_mut<float>()[i] = std::nanf("");
  finish_field(in);
  std::vector<double> sorted;
  for (const float v : in.samples<float>())
    if (!std::isnan(v)) sorted.push_back(v);
  std::sort(sorted.begin(), sorted.end());
  const auto out = filters::apply_stage(stage({{"op", "equalize"}, {"bins", 4096}}), in);
  const auto table = filters::apply_stage(
      stage({{"op", "intensity_table"}, {"points", {{10, 0}, {50, 200}}}}), in);
  const double lo = sorted.front(), hi = sorted.back(), n = static_cast<double>(sorted.size());
  double worst = 0;
  for (std::size_t i = 0; i < sorted.size() + std::size(kNan); ++i) {
    const double v = in.samples<float>()[i], e = out->samples<float>()[i];
    if (std::isnan(v)) {
      EXPECT_TRUE(std::isnan(e)) << "equalize of NaN at " << i << ": " << e;
      EXPECT_TRUE(std::isnan(table->samples<float>()[i])) << "table of NaN at " << i;
      continue;
    }
    const double rank =
        static_cast<double>(std::upper_bound(sorted.begin(), sorted.end(), v) - sorted.begin());
    worst = std::max(worst, std::abs((e - lo) / (hi - lo) - rank / n));
  }
  // As EqualizeFlattensTheHistogram: a bin's share of 4000 voxels (< 0.01); undone, ~0.25.
  EXPECT_LT(worst, 0.01);
}

TEST(Ops, BordersReplicate) {
  // A 1-voxel-thick slab: every window sees only copies of the slab along z, so a z-only
  // Gaussian is the identity and the z gradient is 0.
  const Field in = random_field({6, 5, 1}, {1, 1, 1}, SampleType::float32, 0, 100, 5);
  const auto g = filters::apply_stage(stage({{"op", "gaussian"}, {"sigma", {0, 0, 2}}}), in);
  const Ref r(in);
  EXPECT_LE(max_abs_diff(*g, r), 1e-4);
  // The gradient at x = 0 of a ramp g = x uses g(-1) = g(0): (1 - 0) / 2.
  const Field ramp = function_field({5, 3, 3}, {1, 1, 1}, [](I i, I, I) { return double(i); });
  const auto gm = filters::gradient_magnitude(ramp);
  EXPECT_NEAR(gm->at(0, 1, 1), 0.5, 1e-6);
  EXPECT_NEAR(gm->at(4, 1, 1), 0.5, 1e-6);
  EXPECT_NEAR(gm->at(2, 1, 1), 1.0, 1e-6);
}

TEST(Ops, GaussianOfImpulseIsTheNormalisedSampledGaussian) {
  const Dims d{41, 41, 41};
  const Field in = function_field(d, {1, 1, 1}, [](I i, I j, I k) { return i == 20 && j == 20 && k == 20 ? 1000.0 : 0.0; });
  const std::vector<double> sigma{2.0, 1.5, 3.0};
  const auto out = filters::apply_stage(stage({{"op", "gaussian"}, {"sigma", sigma}}), in);
  const auto wx = ref_gaussian(2.0), wy = ref_gaussian(1.5), wz = ref_gaussian(3.0);
  double worst = 0, total = 0;
  for (I k = 0; k < 41; ++k)
    for (I j = 0; j < 41; ++j)
      for (I i = 0; i < 41; ++i) {
        const I a = i - 20, b = j - 20, c = k - 20;
        const bool inside = std::abs(a) <= 8 && std::abs(b) <= 6 && std::abs(c) <= 12;
        const double expect = inside ? 1000 * wx[static_cast<std::size_t>(a + 8)] * wy[static_cast<std::size_t>(b + 6)] *
                                           wz[static_cast<std::size_t>(c + 12)]
                                     : 0.0;
        worst = std::max(worst, std::abs(out->at(i, j, k) - expect));
        total += out->at(i, j, k);
      }
  EXPECT_LT(worst, 1e-4);           // float32 rounding of values <= 1000 * 0.02^... ~ 1e-5
  EXPECT_NEAR(total, 1000.0, 0.01);  // normalised: the impulse's mass is kept
}

TEST(Ops, LaplacianOfQuadraticIsConstant) {
  // g = x^2 + 2 y^2 + 3 z^2 (voxel units): the discrete Laplacian is exactly 2 + 4 + 6 = 12
  // away from the borders (second differences of quadratics are exact).
  const Field in = function_field({8, 8, 8}, {1, 1, 1}, [](I i, I j, I k) { return double(i * i + 2 * j * j + 3 * k * k); });
  const auto out = filters::apply_stage(stage({{"op", "laplacian"}}), in);
  for (I k = 1; k < 7; ++k)
    for (I j = 1; j < 7; ++j)
      for (I i = 1; i < 7; ++i) ASSERT_NEAR(out->at(i, j, k), 12.0, 1e-4) << i << "," << j << "," << k;
}

TEST(Ops, GradientOfLinearRampIsExactInPhysicalUnits) {
  // g = 2 X + 3 Y - Z in world coordinates (X = i sx, ...): |grad g| = sqrt(14) inside.
  const Spacing s{0.5, 0.25, 4.0};
  const Field in = function_field({7, 6, 5}, s, [&](I i, I j, I k) { return 2 * double(i) * s[0] + 3 * double(j) * s[1] - double(k) * s[2]; });
  const auto out = filters::gradient_magnitude(in);
  for (I k = 1; k < 4; ++k)
    for (I j = 1; j < 5; ++j)
      for (I i = 1; i < 6; ++i) ASSERT_NEAR(out->at(i, j, k), std::sqrt(14.0), 1e-5);
}

TEST(Ops, IntegerTypesKeepFullPrecision) {
  // 16-bit values above 255 survive and differences of 1 count: a mean over a 1-wide window
  // is the identity, and a Laplacian sees unit steps exactly.
  const Field u16 = random_field(kDims, kSpacing, SampleType::uint16, 1000, 65535, 9);
  const auto id = filters::apply_stage(stage({{"op", "mean"}, {"size", 1}}), u16);
  EXPECT_EQ(max_abs_diff(*id, Ref(u16)), 0.0);
  EXPECT_GT(id->range[1], 60000.0);
  const Field u8 = random_field(kDims, kSpacing, SampleType::uint8, 0, 255, 9);
  const Ref r8(u8);
  const auto l8 = filters::apply_stage(stage({{"op", "laplacian"}}), u8);
  EXPECT_EQ(max_abs_diff(*l8, r8.map(lap)), 0.0);
  const Ref r16(u16);
  const auto l16 = filters::apply_stage(stage({{"op", "laplacian"}}), u16);
  EXPECT_LE(max_abs_diff(*l16, r16.map(lap)), 0.0);  // integers below 2^24 are exact in float32
}

TEST(Ops, PhysicalSigmaTooLargeNamesTheField) {
  const Field in = random_field({4, 4, 4}, {0.01, 1, 1}, SampleType::uint8, 0, 255, 1);
  try {
    filters::apply_stage(stage({{"op", "gaussian"}, {"sigma", 1.0}, {"units", "physical"}}), in, 3);
    FAIL() << "accepted a 100-voxel sigma";
  } catch (const UserError& e) {
    EXPECT_EQ(e.field(), "transfer.chain[3].sigma");
  }
}
