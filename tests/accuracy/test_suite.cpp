// Issue 10's accuracy suite: data and views nobody tuned for (binary, extremely anisotropic,
// zoomed in, non-finite, 60 decades wide, 1x1x1, one layer, iso-surfaces), each rendered by every
// method at its default full quality and by "auto", against the reference. A still frame must be
// within 40 dB (RMSE 2.6 of 255) of the reference. Failing cases leave PNGs in $IVIE_TEST_OUT.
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
#include "renderer/metrics/metrics.h"
#include "renderer/reference/reference.h"
#include "renderer/reference/synthetic.h"
#include "tests/common/method_test.h"
#include "tests/common/sample_scenes.h"

namespace ivie {
namespace {

// One scene of the suite. `truth` is what the reference renders (the input itself but for the
// non-finite case, where IVIE's rule clamps ±Inf before interpolating and the reference is given
// the clamped field: tests/raycast NonFiniteAndWideRange).
struct Case {
  RenderInput input, truth;
  RenderParams params;
};

RenderParams orbit(const Field& f, double az, double el, double zoom, Projection proj, ColorMap map) {
  RenderParams p;
  p.camera = orbit_camera(render_box(f), az, el, zoom, proj);
  p.width = p.height = 160;
  p.colormap = std::move(map);
  return p;
}

// A ramp from transparent at `lo` to colour `rgb` at opacity `a` at `hi`, then flat.
ColorMap ramp(double lo, double hi, glm::dvec3 rgb, double a) {
  return ColorMap{{{lo, 0, 0, 0, 0}, {hi, rgb.r, rgb.g, rgb.b, a}}};
}

Case make_case(const std::string& name) {
  Case c;
  const auto simple = [&](std::shared_ptr<const Field> f, RenderParams p) {
    c.input = c.truth = RenderInput(f);
    c.params = std::move(p);
  };
  const std::vector<glm::dvec4> blobs{{0.35, 0.4, 0.5, 0.16}, {0.68, 0.62, 0.45, 0.1}};
  if (name == "binary") {
    // One-voxel lines of 0 and 255 (a skeleton as Fiji saves it): every layer jumps between
    // transparent and opaque, which one post-classified sample per layer over-weights.
    auto f = binary_skeleton({96, 96, 96});
    simple(f, orbit(*f, 30, 20, 1.0, Projection::orthographic, ramp(0, 255, {1, 0.9, 0.6}, 0.8)));
  } else if (name == "anisotropic") {
    // 2 x 2 x 53 units per voxel seen nearly from the side: one z-voxel spans ~30 pixels.
    auto f = test::spots({128, 128, 10}, {2, 2, 53}, SampleType::uint8, blobs);
    simple(f, orbit(*f, 70, 20, 1.0, Projection::orthographic, ramp(40, 240, {0.3, 1, 0.5}, 0.6)));
  } else if (name == "zoom4") {
    // Magnified 4x under a sharp map (opacity from 0 to 0.9 over 8% of the range): each voxel
    // layer covers ~8 pixels, where one slice per layer leaves stripes.
    auto f = test::spots({48, 44, 40}, {1, 1, 1}, SampleType::uint8, blobs);
    simple(f, orbit(*f, 35, 25, 4.0, Projection::perspective, ramp(120, 140, {1, 0.7, 0.3}, 0.9)));
  } else if (name == "nonfinite") {
    // 0.2% NaN, 0.2% +Inf, 0.2% -Inf voxels over smooth spots.
    auto f = test::nonfinite_spots({40, 36, 28});
    const double top = 60000;
    c.input = RenderInput(f);
    c.truth = RenderInput(test::clamp_infinities(*f));
    c.params = orbit(*f, 30, 20, 1.0, Projection::perspective,
                     ColorMap{{{0.1 * top, 0, 0, 0, 0}, {0.5 * top, 1, 0.6, 0.2, 0.15}, {top, 0.3, 0.8, 1, 0.5}}});
  } else if (name == "wide_range") {
    // Values over 1e-30 .. 1e30, a map over [1e-12, 1e-10].
    auto f = test::wide_range_spots({40, 36, 28});
    simple(f, orbit(*f, 30, 20, 1.0, Projection::perspective,
                    ColorMap{{{1e-12, 0, 0, 0, 0}, {5e-11, 0.2, 0.5, 1, 0.1}, {1e-10, 1, 0.9, 0.5, 0.3}}}));
  } else if (name == "one_voxel") {
    // A 1x1x1 volume: a unit cube of one value (docs/reference.md: a dimension 1 is one unit).
    Field f = make_field({1, 1, 1}, {1, 1, 1}, SampleType::uint8);
    f.samples_mut<std::uint8_t>()[0] = 200;
    finish_field(f);
    auto shared = std::make_shared<const Field>(std::move(f));
    simple(shared, orbit(*shared, 30, 20, 1.0, Projection::perspective,
                         ColorMap{{{0, 0, 0, 0, 0}, {255, 1, 0.8, 0.4, 0.6}}}));
  } else if (name == "one_layer") {
    // 1 x 64 x 64: a single layer seen obliquely.
    auto f = test::spots({1, 64, 64}, {1, 1, 1}, SampleType::uint8, {{0, 0.4, 0.5, 0.2}, {0, 0.7, 0.3, 0.1}});
    simple(f, orbit(*f, 60, 20, 1.0, Projection::perspective, ramp(20, 240, {0.4, 0.8, 1}, 0.9)));
  } else if (name == "isosurface") {
    // Two shaded iso-surfaces, the outer one semi-transparent.
    auto f = test::spots({48, 44, 40}, {1, 1, 1}, SampleType::uint8, blobs);
    RenderParams p = orbit(*f, 30, 20, 1.0, Projection::perspective, ramp(0, 255, {1, 1, 1}, 0.5));
    p.mode = Mode::isosurface;
    p.shading.enabled = true;
    p.surfaces = {{80, {0.9, 0.8, 0.3}, 0.4}, {180, {0.3, 0.6, 1.0}, 1.0}};
    simple(f, p);
  }
  return c;
}

// The fraction of pixels brighter than 4 of 255 in any channel (a scene that shows nothing
// would let every method pass).
double lit_fraction(const Image& im) {
  std::size_t lit = 0, n = static_cast<std::size_t>(im.width) * static_cast<std::size_t>(im.height);
  for (std::size_t i = 0; i < n; ++i)
    if (std::max({im.rgba[i * 4], im.rgba[i * 4 + 1], im.rgba[i * 4 + 2]}) > 4) ++lit;
  return static_cast<double>(lit) / static_cast<double>(n);
}

const std::vector<std::string> kCases{"binary",     "anisotropic", "zoom4",     "nonfinite",
                                      "wide_range", "one_voxel",   "one_layer", "isosurface"};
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
  static const std::pair<Case, Image>& scene(const std::string& name) {
    auto it = scenes_.find(name);
    if (it == scenes_.end()) {
      Case c = make_case(name);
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
  static std::map<std::string, std::pair<Case, Image>> scenes_;
};
std::unique_ptr<gl::Context> Suite::gl_;
std::string Suite::skip_reason_;
std::map<std::string, std::pair<Case, Image>> Suite::scenes_;

TEST_P(Suite, StillIsWithin40dBOfTheReference) {
  const auto& [name, method] = GetParam();
  if (autoselect::needs_gl(method) && !gl_) GTEST_SKIP() << "no GL context: " << skip_reason_;
  const auto& [c, truth] = scene(name);
  RenderParams p = c.params;
  std::string chosen = method;
  autoselect::Setting setting{method, 1.0};
  if (method == "auto") setting = autoselect::choose_setting(false, gl_.get()), chosen = setting.method;
  std::unique_ptr<Renderer> r = autoselect::make_renderer(chosen, gl_.get());
  ASSERT_TRUE(r) << chosen;
  if (method == "auto") autoselect::apply_setting(setting, r->render(c.input, p).slices, p);
  Image image;
  try {
    image = r->render(c.input, p).image;
  } catch (const UserError& e) {
    // The slice methods sample the field at fixed planes, not at its crossings: they refuse
    // iso-surfaces, naming the field (the contract lets a method refuse; auto never picks them).
    if (name == "isosurface" && (method == "slices2d" || method == "slices3d")) {
      EXPECT_EQ(e.field(), "render.mode") << e.what();
      return;
    }
    FAIL() << method << " refused " << name << ": " << e.what();
  }
  test::maybe_write(name, method, image, truth);
  const double db = metrics::psnr(image, truth);
  std::printf("%-12s %-10s (%s) PSNR %6.2f dB  max error %d\n", name.c_str(), method.c_str(), chosen.c_str(), db,
              metrics::max_abs_error(image, truth));
  EXPECT_GE(db, 40.0) << name << " by " << method;
}

INSTANTIATE_TEST_SUITE_P(Cases, Suite, ::testing::Combine(::testing::ValuesIn(kCases), ::testing::ValuesIn(kMethods)),
                         [](const auto& info) { return std::get<0>(info.param) + "_" + std::get<1>(info.param); });

}  // namespace
}  // namespace ivie
