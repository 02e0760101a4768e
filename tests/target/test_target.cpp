// The error target (renderer/target): the sparse-ray estimate against the measured PSNR, the
// ladder's work rising with the target, a wrong picture never shown, the search's moves.
#include "renderer/target/target.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <memory>

#include "renderer/core/errors.h"
#include "renderer/metrics/metrics.h"
#include "renderer/reference/reference.h"
#include "renderer/shearwarp/shearwarp.h"
#include "renderer/volume/synthetic.h"

namespace ivie {
namespace {

// Soft balls, a bright core in each: error concentrated where the structure is.
std::shared_ptr<const Field> balls() {
  return sampled_field({64, 64, 48}, {1, 1, 1}, SampleType::uint8, [](const glm::dvec3& x) {
    const glm::dvec3 c[3] = {{20, 22, 20}, {42, 40, 26}, {30, 46, 16}};
    double v = 0;
    for (const auto& ci : c) v = std::max(v, 255.0 / (1.0 + std::exp((glm::length(x - ci) - 9) / 1.5)));
    return v;
  });
}

RenderParams scene(const Field& f) {
  RenderParams p;
  p.camera = orbit_camera(f.box(), 30, 20, 1.1);
  p.colormap.points = {{40, 0, 0, 0, 0}, {255, 1, 0.9, 0.7, 0.6}};
  p.width = p.height = 160;
  return p;
}

// Paints a uniform grey where the volume is: the wrong picture a broken method might draw.
class GreyBox : public Renderer {
 public:
  RenderResult render(const RenderInput&, const RenderParams& p) override {
    RenderResult r;
    r.image = Image(p.width, p.height);
    for (std::size_t i = 0; i < r.image.rgba.size(); ++i) r.image.rgba[i] = i % 4 == 3 ? 255 : 128;
    ++renders;
    return r;
  }
  std::string method() const override { return "slices2d"; }
  std::string device() const override { return "grey"; }
  int renders = 0;
};

// Shear-warp with every channel of every pixel moved by +-6 levels: 37 dB at best, whatever the
// rung: a method whose finest rung stays short of a 40 dB target, but near it.
class Noisy : public Renderer {
 public:
  RenderResult render(const RenderInput& in, const RenderParams& p) override {
    RenderResult r = sw_.render(in, p);
    for (std::size_t i = 0; i < r.image.rgba.size(); ++i)
      if (i % 4 != 3)
        r.image.rgba[i] = static_cast<std::uint8_t>(std::clamp(r.image.rgba[i] + (i % 8 < 4 ? 6 : -6), 0, 255));
    return r;
  }
  std::string method() const override { return "slices3d"; }
  std::string device() const override { return "noisy"; }

 private:
  ShearWarpRenderer sw_;
};

struct Fixture : ::testing::Test {
  std::shared_ptr<const Field> field = balls();
  RenderInput in{field, nullptr};
  RenderParams p = scene(*field);
  ReferenceRenderer reference;
  Image truth = reference.render(in, p).image;
  std::map<std::string, std::unique_ptr<Renderer>> renderers;
  GreyBox grey;
  Noisy noisy;
  target::Methods methods{[this](const std::string& m) -> Renderer& {
                            if (m == "slices2d") return grey;
                            if (m == "slices3d") return noisy;
                            auto& r = renderers[m];
                            if (!r && m == "shearwarp") r = std::make_unique<ShearWarpRenderer>();
                            if (!r && m == "reference") r = std::make_unique<ReferenceRenderer>();
                            if (!r) throw UserError("unsupported", "render.method", m);
                            return *r;
                          },
                          [](const std::string& m) { return "balls|" + m; }};
};

TEST_F(Fixture, TheEstimateIsWithinAFewDbOfTheMeasuredPsnr) {
  // Rungs from coarse to fine: each estimate (256 rays of 160², the volume's footprint) within
  // 3 dB of the PSNR of the whole image against the reference.
  ShearWarpRenderer sw;
  int compared = 0;
  for (int level : {0, 2, 4, 6}) {
    RenderParams q = p;
    target::apply_level("shearwarp", level, in, q);
    const Image img = sw.render(in, q).image;
    const double measured = metrics::psnr(img, truth);
    const target::Estimate e = target::estimate(reference, in, q, img);
    EXPECT_EQ(e.rays, 256);
    EXPECT_NEAR(e.db, measured, 3.0) << "level " << level;
    EXPECT_LE(e.db_low, e.db);
    ++compared;
  }
  EXPECT_EQ(compared, 4);
  // The reference's own image: exact where every ray lands on a drawn pixel.
  EXPECT_GE(target::estimate(reference, in, p, truth).db, 60.0);
}

TEST_F(Fixture, AHigherTargetTakesMoreWorkAndEachIsMet) {
  std::map<double, int> samples;
  for (double t : {30.0, 50.0}) {
    target::Search search;
    target::Drawn d;
    for (int k = 0; k < 3; ++k) d = target::draw(methods, "shearwarp", reference, in, p, t, search);
    ASSERT_FALSE(d.stopped);
    EXPECT_EQ(d.method, "shearwarp");
    ASSERT_FALSE(d.full_quality) << t;  // a rung below it
    samples[t] = target::samples(d.level);
    EXPECT_GE(metrics::psnr(d.result.image, truth), t - 1.0) << t;
    EXPECT_GE(d.estimate.db, t - 1.0);
  }
  EXPECT_LT(samples[30], samples[50]);
}

TEST_F(Fixture, AWrongPictureIsNeverShown) {
  // "slices2d" here paints grey: every rung and its full quality fail, so shear-warp (the
  // registry's fallback) draws the still, checked.
  target::Search search;
  const target::Drawn d = target::draw(methods, "slices2d", reference, in, p, 40, search);
  EXPECT_GE(grey.renders, 1);
  EXPECT_EQ(d.method, "shearwarp");
  EXPECT_TRUE(d.checked);
  EXPECT_GE(metrics::psnr(d.result.image, truth), 39.0);
}

TEST_F(Fixture, AMethodsBestNearTheTargetIsShownWithItsEstimate) {
  // "slices3d" here is shear-warp plus noise: 37 dB on every rung. At 40 dB it climbs to its
  // finest rung and shows that (3 dB short, within kWrongDb), saying so; no fallback runs.
  target::Search search;
  const target::Drawn d = target::draw(methods, "slices3d", reference, in, p, 40, search);
  EXPECT_EQ(d.method, "slices3d");
  EXPECT_EQ(d.level, target::ladder("slices3d", *field).last);
  const double measured = metrics::psnr(d.result.image, truth);
  EXPECT_LT(measured, 39.0);
  EXPECT_GT(measured, 30.0);
  EXPECT_NEAR(d.estimate.db, measured, 2.0);
  EXPECT_TRUE(renderers.find("shearwarp") == renderers.end()) << "no fallback drew it";
}

TEST_F(Fixture, AStillStoppedBeforeItsRenderIsNotShown) {
  RenderParams q = p;
  q.cancelled = [] { return true; };
  target::Search search;
  const target::Drawn d = target::draw(methods, "shearwarp", reference, in, q, 40, search);
  // The first render polls and stops: nothing to show.
  EXPECT_TRUE(d.stopped);
}

TEST(Search, ClimbsOnFailureDescendsOnMarginAndAvoidsAFailedRung) {
  target::Search s;
  const int first = s.start("k").level;
  EXPECT_EQ(first, target::Search::kFirstLevel);
  // 9 dB short at 3 dB a rung: three rungs up.
  const target::Ladder rungs{12, 14};
  EXPECT_EQ(s.next("k", first, 31, 40, rungs), first + 3);
  EXPECT_EQ(s.next("k", first + 3, 52, 40, rungs), std::nullopt);  // met by 12 dB: two rungs down
  // ...but not down to the rung that failed.
  EXPECT_EQ(s.start("k").level, first + 1);
  EXPECT_FALSE(s.start("k").settled);
  EXPECT_EQ(s.next("k", first + 1, 41, 40, rungs), std::nullopt);  // met by 1 dB: stays
  const target::Search::Start settled = s.start("k");
  EXPECT_EQ(settled.level, first + 1);
  EXPECT_TRUE(settled.settled);  // the rung below failed: checked by fewer rays
  // Up to the method's own full quality before anything finer, then one rung at a time, and
  // nothing after the last.
  const target::Ladder l{12, 14};
  EXPECT_EQ(s.next("j", 10, 20, 40, l), 12);
  EXPECT_EQ(s.next("j", 12, 30, 40, l), 13);
  EXPECT_EQ(s.next("j", 14, 30, 40, l), std::nullopt);
}

TEST(Ladder, RungsDoubleEveryTwoLevelsUpToTwiceTheLargestDimensionThenTheFullQuality) {
  EXPECT_EQ(target::samples(0), 8);
  EXPECT_EQ(target::samples(2), 16);
  EXPECT_EQ(target::samples(4), 32);
  const auto f = gaussian_blob({32, 32, 16}, {1, 1, 1}, SampleType::uint8, 4, 200);
  RenderParams p;
  p.camera = orbit_camera(f->box(), 0, 0, 1.0);
  const target::Ladder sw = target::ladder("shearwarp", *f);
  EXPECT_LE(target::samples(sw.top - 1), 64);
  EXPECT_GT(target::samples(sw.top), 64);
  EXPECT_EQ(sw.last, sw.top + 2);  // twice and four times the planes
  EXPECT_EQ(target::ladder("raycast", *f).last, sw.top);
  RenderInput in{f, nullptr};
  RenderParams q = p;
  target::apply_level("shearwarp", 2, in, q);
  EXPECT_EQ(q.slices, 16);
  EXPECT_EQ(q.classification, Classification::post);  // a smooth scene
  q = p;
  target::apply_level("shearwarp", sw.top, in, q);
  EXPECT_EQ(q.slices, 0);  // the method's own
  EXPECT_EQ(q.slice_factor, 1.0);
  target::apply_level("shearwarp", sw.top + 2, in, q);
  EXPECT_EQ(q.slices, 0);
  EXPECT_EQ(q.slice_factor, 4.0);
}

}  // namespace
}  // namespace ivie
