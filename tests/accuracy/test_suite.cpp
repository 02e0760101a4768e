// Issue 10's accuracy suite (tests/common/accuracy_suite.h: binary, extremely anisotropic, zoomed
// in, non-finite, 60 decades wide, 1x1x1, one layer, iso-surfaces), each scene rendered by every
// method at its default full quality and by "auto", against a converged reference. A still frame
// must be within 40 dB (RMSE 2.6 of 255) of it. Failing cases leave PNGs in $IVIE_TEST_OUT.
// Depends on: renderer/{autoselect,reference,shearwarp,slices2d,slices3d,raycast,gl,metrics}.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "renderer/autoselect/autoselect.h"
#include "renderer/core/errors.h"
#include "renderer/methods/methods.h"
#include "renderer/metrics/metrics.h"
#include "renderer/reference/reference.h"
#include "renderer/volume/synthetic.h"
#include "tests/common/accuracy_suite.h"
#include "tests/common/method_test.h"

namespace ivie {
namespace {

// The fraction of pixels brighter than 4 of 255 in any channel (a scene that shows nothing
// would let every method pass).
double lit_fraction(const Image& im) {
  std::size_t lit = 0, n = static_cast<std::size_t>(im.width) * static_cast<std::size_t>(im.height);
  for (std::size_t i = 0; i < n; ++i)
    if (std::max({im.rgba[i * 4], im.rgba[i * 4 + 1], im.rgba[i * 4 + 2]}) > 4) ++lit;
  return static_cast<double>(lit) / static_cast<double>(n);
}

const std::vector<std::string> kMethods{"shearwarp", "slices2d", "slices3d", "raycast", "auto"};

class Suite : public ::testing::TestWithParam<std::tuple<std::string, std::string>> {
 protected:
  static void SetUpTestSuite() {
    try {
      gl_ = std::make_unique<gl::Context>(gl::Context::create());
    } catch (const UserError& e) {
      skip_reason_ = e.what();
    }
  }
  static void TearDownTestSuite() { gl_.reset(); }

  // The case and its reference image, made once per case.
  static const std::pair<test::SuiteCase, Image>& scene(const std::string& name) {
    auto it = scenes_.find(name);
    if (it == scenes_.end()) {
      test::SuiteCase c = test::suite_case(name, 160);
      // Ground truth: the reference at a sixteenth of a unit, converged where the default quarter
      // is not (a map whose ramp is thinner than a step): within 50 dB of an eighth.
      RenderParams fine = c.params, finer = c.params;
      fine.step = 1.0 / 8, finer.step = 1.0 / 16;
      Image truth = ReferenceRenderer().render(c.truth, finer).image;
      const double converged = metrics::psnr(ReferenceRenderer().render(c.truth, fine).image, truth);
      std::printf("%-12s truth: step 1/8 is %.1f dB from 1/16, %.1f%% of pixels lit\n", name.c_str(), converged,
                  100.0 * lit_fraction(truth));
      EXPECT_GE(converged, 50.0) << name << ": the reference has not converged";
      EXPECT_GE(lit_fraction(truth), 0.02) << name << ": the scene shows nothing";
      it = scenes_.emplace(name, std::make_pair(std::move(c), std::move(truth))).first;
    }
    return it->second;
  }

  static std::unique_ptr<gl::Context> gl_;
  static std::string skip_reason_;
  static std::map<std::string, std::pair<test::SuiteCase, Image>> scenes_;
};
std::unique_ptr<gl::Context> Suite::gl_;
std::string Suite::skip_reason_;
std::map<std::string, std::pair<test::SuiteCase, Image>> Suite::scenes_;

TEST_P(Suite, StillIsWithin40dBOfTheReference) {
  const auto& [name, method] = GetParam();
  if (methods::needs_gl(method) && !gl_) GTEST_SKIP() << "no GL context: " << skip_reason_;
  const auto& [c, truth] = scene(name);
  RenderParams p = c.params;
  std::string chosen = method;
  autoselect::Setting setting{method, 1.0};
  if (method == "auto") {
    // As the server and ivie-render resolve it: the calibrated still choice, or the fallback
    // when that method cannot render the scene (an iso-surface in slices2d).
    setting = autoselect::choose_setting(false, gl_.get());
    if (!methods::supported(setting.method, p)) setting = {methods::fallback_method(p), 1.0};
    chosen = setting.method;
  }
  std::unique_ptr<Renderer> r = autoselect::make_renderer(chosen, gl_.get());
  ASSERT_TRUE(r) << chosen;
  if (method == "auto") autoselect::apply_setting(setting, r->render(c.input, p).slices, p);
  try {
    methods::require_supported(chosen, p);  // as every caller checks before render()
  } catch (const UserError& e) {
    // The slice methods sample the field at fixed planes, not at its crossings: they refuse
    // iso-surfaces, naming the field (the contract lets a method refuse; auto never picks them).
    if (name == "isosurface" && (method == "slices2d" || method == "slices3d")) {
      EXPECT_EQ(e.field(), "render.mode") << e.what();
      return;
    }
    FAIL() << method << " refused " << name << ": " << e.what();
  }
  const Image image = r->render(c.input, p).image;
  test::maybe_write(name, method, image, truth);
  const double db = metrics::psnr(image, truth);
  std::printf("%-12s %-10s (%s) PSNR %6.2f dB  max error %d\n", name.c_str(), method.c_str(), chosen.c_str(), db,
              metrics::max_abs_error(image, truth));
  EXPECT_GE(db, 40.0) << name << " by " << method;
}

INSTANTIATE_TEST_SUITE_P(Cases, Suite, ::testing::Combine(::testing::ValuesIn(test::kSuiteCases), ::testing::ValuesIn(kMethods)),
                         [](const auto& info) { return std::get<0>(info.param) + "_" + std::get<1>(info.param); });

}  // namespace
}  // namespace ivie
