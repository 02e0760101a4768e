// Every method against the reference on the channels a scene's filter hands it
// (protocol::render_params, as the server and ivie-render call it): 1, 2 and 3 channels with
// every subset shown (`visible: false` on the others), and iso mode over channels of different
// ranges. GL methods skip with a message where no context can be made; failing cases leave PNGs
// in $IVIE_TEST_OUT.
// Depends on: protocol, renderer/{autoselect,reference,metrics}, tests/common, tests/gl.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "protocol/scene.h"
#include "renderer/autoselect/autoselect.h"
#include "renderer/methods/methods.h"
#include "renderer/metrics/metrics.h"
#include "renderer/reference/reference.h"
#include "renderer/volume/synthetic.h"
#include "tests/common/method_test.h"
#include "tests/common/sample_scenes.h"
#include "tests/gl/gl_test.h"

namespace ivie {
namespace {

const std::vector<std::string> kMethods{"slices2d", "slices3d", "raycast", "shearwarp"};
const Dims kDims{40, 36, 28};

// Three 16-bit channels of one grid (green, magenta and cyan spots that overlap in part), each
// with its own map over its range, in a scene whose `transfer` map (default_scene()'s grey ramp
// over 0..255: an opaque grey box on 16-bit data) no channel uses.
struct Channels {
  std::vector<std::shared_ptr<const Field>> fields;
  protocol::Scene scene = protocol::default_scene();
};

Channels three_channels() {
  Channels c;
  const SampleType u16 = SampleType::uint16;
  c.fields = {test::spots(kDims, {1, 1, 1}, u16, {{0.35, 0.4, 0.5, 0.18}, {0.7, 0.65, 0.4, 0.1}}),
              test::spots(kDims, {1, 1, 1}, u16, {{0.6, 0.45, 0.55, 0.16}, {0.3, 0.7, 0.3, 0.1}}),
              test::spots(kDims, {1, 1, 1}, u16, {{0.5, 0.3, 0.6, 0.12}})};
  const double colours[3][3] = {{0, 1, 0}, {1, 0, 1}, {0, 1, 1}};
  for (int i = 0; i < 3; ++i) {
    protocol::ChannelSpec spec;
    spec.channel = i;
    const double top = c.fields[static_cast<std::size_t>(i)]->range[1];
    const auto& rgb = colours[i];
    spec.colormap.points = {{0.15 * top, rgb[0], rgb[1], rgb[2], 0},
                            {top, rgb[0], rgb[1], rgb[2], 0.35}};
    c.scene.channels.push_back(spec);
  }
  c.scene.image.width = c.scene.image.height = 64;
  return c;
}

// The frame a method is handed for `s` (pipeline::FrameService::render, ivie-render's
// classify()): the shown channels' fields under identity chains, RenderInput::field the first.
std::pair<RenderInput, RenderParams> frame(const Channels& c, const protocol::Scene& s) {
  RenderParams p = protocol::render_params(s, render_box(*c.fields.front()));
  RenderInput in;
  for (const protocol::ChannelSpec& spec : protocol::shown_channels(s))
    in.channels.push_back(c.fields.at(static_cast<std::size_t>(spec.channel)));
  in.field = in.channels.front();
  return {in, p};
}

class Methods : public ::testing::TestWithParam<std::string> {
 protected:
  static void SetUpTestSuite() { gl_ = gl::test::try_context(gl::Backend::automatic, why_); }
  static void TearDownTestSuite() { gl_.reset(); }
  void SetUp() override {
    if (methods::needs_gl(GetParam()) && !gl_)
      GTEST_SKIP() << "no GL context can be made: " << why_;
    renderer_ = autoselect::make_renderer(GetParam(), gl_ ? &*gl_ : nullptr);
    ASSERT_TRUE(renderer_) << GetParam();
  }

  // The method's image of `s` against the reference's (one reference per scene and test).
  void expect_as_reference(const std::string& name, const Channels& c, const protocol::Scene& s,
                           double min_db, int max_error) {
    const auto [in, p] = frame(c, s);
    const Image a = renderer_->render(in, p).image;
    const Image b = ReferenceRenderer().render(in, p).image;
    test::maybe_write(name, GetParam(), a, b);
    const double db = metrics::psnr(a, b);
    const int worst = metrics::max_abs_error(a, b);
    std::printf("%-10s %-22s PSNR %6.2f dB, max error %3d\n", GetParam().c_str(), name.c_str(), db,
                worst);
    EXPECT_GE(db, min_db) << name;
    EXPECT_LE(worst, max_error) << name;
  }

  static std::optional<gl::Context> gl_;
  static std::string why_;
  std::unique_ptr<Renderer> renderer_;
};
std::optional<gl::Context> Methods::gl_;
std::string Methods::why_;

TEST_P(Methods, HiddenChannelsRenderAsTheReference) {
  // Each subset of 1, 2 and 3 channels shown, the others hidden (the browser's channel
  // checkboxes): a method draws the shown channels with their own maps. Measured 50-81 dB and at
  // most 6 of 255 apart (shear-warp's one slice per voxel the furthest); the bar is the methods'
  // still bar, 40 dB, and four times that max error, 24, while slices2d drawing one shown channel
  // with the `transfer` map (an opaque grey box) was 3.7-4.5 dB and 255 apart. Nothing shown: the
  // background, exactly.
  const Channels all = three_channels();
  for (std::size_t n = 1; n <= 3; ++n)
    for (unsigned mask = 0; mask < (1u << n); ++mask) {
      protocol::Scene s = all.scene;
      s.channels.resize(n);
      std::string name = "shown_";
      for (std::size_t i = 0; i < n; ++i) {
        s.channels[i].visible = (mask >> i & 1u) != 0;
        name += s.channels[i].visible ? "1" : "0";
      }
      if (mask == 0)
        expect_as_reference(name, all, s, 99.0, 0);
      else
        expect_as_reference(name, all, s, 40.0, 24);
    }
}

TEST_P(Methods, IsoModeBandsEachChannelByItsOwnRange) {
  // render.iso.values [500] on a channel over 0..1000 and one over 0..60000, each radial about
  // its own centre inside the box: each channel's band is 2% of its own range wide
  // (sample::iso_width), a shell 5.4 voxels thick in the first (500 + 500 s^3, s = (r - 8) / 8)
  // and a ball of radius 5 in the second (60000 (r / 30)^2), so every method can resolve both.
  // Measured 46-66 dB, at most 21 of 255 apart (shear-warp's, on the ball's edge: one slice per
  // voxel); the bar is 40 dB and 48, while the reference taking the first channel's width for
  // both (the ball then a shell 0.05 voxels thin) was 24.7 dB and 155 apart from every method.
  Channels c;
  const auto radial = [](glm::dvec3 centre, auto profile) {
    return sampled_field(kDims, {1, 1, 1}, SampleType::uint16,
                         [=](const glm::dvec3& x) { return profile(glm::length(x - centre)); });
  };
  c.fields = {
      radial({19.5, 17.5, 13.5},
             [](double r) { return 500 + 500 * std::pow(std::clamp((r - 8) / 8, -1.0, 1.0), 3); }),
      radial({28, 17.5, 13.5}, [](double r) { return 60000 * std::min(1.0, r * r / 900); })};
  for (int i = 0; i < 2; ++i) {
    protocol::ChannelSpec spec;
    spec.channel = i;
    const double top = c.fields[static_cast<std::size_t>(i)]->range[1];
    spec.colormap.points = {{0, 1.0 * i, 1.0 - i, 1, 0.15}, {top, 1.0 * i, 1.0 - i, 1, 0.15}};
    c.scene.channels.push_back(spec);
  }
  c.scene.render.mode = Mode::iso;
  c.scene.render.iso.values = {500};
  c.scene.camera.zoom = 1.5;
  c.scene.image.width = c.scene.image.height = 64;
  expect_as_reference("iso_two_ranges", c, c.scene, 40.0, 48);
}

INSTANTIATE_TEST_SUITE_P(Channels, Methods, ::testing::ValuesIn(kMethods),
                         [](const auto& info) { return info.param; });

}  // namespace
}  // namespace ivie
