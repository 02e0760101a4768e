// Tests of the view-aligned 3-D texture slicer against the reference renderer (synthetic
// volumes, axis and oblique views, both projections, mip, the camera inside) and against the
// analytic opacity of a constant slab; one texture upload across colour maps. Skips without GL.
// Depends on: renderer/slices3d, reference, metrics, imageio, tests/gl/gl_test.h, GoogleTest.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "renderer/core/errors.h"
#include "renderer/imageio/imageio.h"
#include "renderer/methods/methods.h"
#include "renderer/metrics/metrics.h"
#include "renderer/reference/reference.h"
#include "renderer/slices3d/slices3d.h"
#include "renderer/volume/synthetic.h"
#include "tests/common/method_test.h"
#include "tests/common/sample_scenes.h"
#include "tests/gl/gl_test.h"

namespace ivie {
namespace {

RenderParams params_for(const Field& f, double az, double el, Projection proj) {
  RenderParams p;
  p.camera = orbit_camera(render_box(f), az, el, 1.0, proj);
  p.width = p.height = 96;
  const double top = f.range[1];
  p.colormap.points = {
      {0.1 * top, 0, 0, 0, 0}, {0.5 * top, 1.0, 0.6, 0.2, 0.15}, {top, 0.3, 0.8, 1.0, 0.5}};
  return p;
}

class Slices3d : public ::testing::Test {
 protected:
  void SetUp() override {
    try {
      context_.emplace(gl::Context::create());
    } catch (const UserError& e) {
      GTEST_SKIP() << "no GL context can be made: " << e.what();
    }
  }
  // Renders with slices3d and the reference; PSNR of the pair (PNGs when IVIE_TEST_OUT names a
  // folder).
  double psnr_vs_reference(const std::string& name, const RenderInput& in, const RenderParams& p) {
    Slices3dRenderer r(*context_);
    return test::psnr_vs_reference(r, name, in, p);
  }
  std::optional<gl::Context> context_;
};

TEST_F(Slices3d, ConstantSlabMatchesAnalyticOpacity) {
  // A constant field seen along z: the planes' corrected opacities multiply to
  // A = 1 - (1 - a)^(L / unit) = 1 - exp(-tau L) with tau = -ln(1 - a) / unit, whatever the count.
  test::ConstantSlab slab = test::constant_slab(32);
  const auto& field = slab.field;
  RenderParams& p = slab.params;
  const double expect = slab.expected;
  Slices3dRenderer r(*context_);
  for (int slices : {0, 7, 40}) {
    p.slices = slices;
    const Image img = r.render({field, nullptr}, p).image;
    // Float accumulation over at most 40 planes, then one 8-bit rounding: half a level.
    for (int y = 0; y < 32; y += 5)
      for (int x = 0; x < 32; x += 5)
        EXPECT_NEAR(img.pixel(x, y)[0], expect, 0.51) << slices << ": " << x << "," << y;
  }
}

TEST_F(Slices3d, PerspectiveSlabLengthPerPixel) {
  // The same slab seen from 5.5 units above its top face with a 60 degree field of view: a ray
  // at angle theta to forward that enters the top face and leaves the bottom one crosses
  // 5 / cos(theta) world units, so A = 1 - (1 - a)^(10 / cos(theta)) (up to 20 levels more than
  // on the axis: the per-pixel correction, not the plane spacing alone, must be applied).
  const test::ConstantSlab slab = test::constant_slab(32);
  const auto& field = slab.field;
  RenderParams p = slab.params;
  p.camera = Camera{};  // perspective
  p.camera.center = {7.5, 7.5, 0};
  p.camera.eye = {7.5, 7.5, 10.5};
  p.camera.fov_y_deg = 60;
  const double a = 0.1;  // constant_slab()'s opacity
  const Image img = Slices3dRenderer(*context_).render({field, nullptr}, p).image;
  const CameraRays rays(p.camera, p.width, p.height);
  int checked = 0;
  for (int y = 0; y < 32; ++y)
    for (int x = 0; x < 32; ++x) {
      const Ray r = rays.ray(x, y);
      const glm::dvec3 d = glm::normalize(r.dir);
      const glm::dvec3 exit = r.origin + (10.5 / -d.z) * d;  // on the bottom face z = 0
      if (exit.x < 0 || exit.x > 15 || exit.y < 0 || exit.y > 15) continue;  // leaves by a side
      const double expect = 255.0 * (1.0 - std::pow(1.0 - a, 10.0 / -d.z));
      // Float accumulation over 10 planes and one 8-bit rounding: half a level, plus a tenth
      // for the float per-pixel length.
      EXPECT_NEAR(img.pixel(x, y)[0], expect, 0.6) << x << "," << y;
      ++checked;
    }
  EXPECT_GT(checked, 100);  // the test covers a wide spread of angles, not only the axis
}

TEST_F(Slices3d, MatchesReferenceOverViews) {
  auto blob = gaussian_blob({48, 40, 32}, {1, 1, 1}, SampleType::uint8, 8.0, 250.0);
  auto cells = synthetic_fluorescence({48, 40, 32}, {1, 1, 1}, 4000.0);
  // Planes one unit apart against the reference's 0.25-unit midpoint rule, float trilinear
  // weights (llvmpipe). Smooth blob: measured 67.2-69.7 dB, bound 60; a slab length 1.5x too
  // long measured 37.7-38.0 dB, texel centres off by half a voxel 38.2-47.9 dB. Noisy
  // fluorescence (voxel-scale noise, where one-unit planes and 0.25-unit steps differ most):
  // measured 47.9-54.5 dB, bound 45 (the still-frame target is 40).
  const struct {
    const char* name;
    std::shared_ptr<const Field> field;
    double bound;
  } cases[] = {{"blob", blob, 60.0}, {"fluo", cells, 45.0}};
  for (const auto& c : cases)
    for (Projection proj : {Projection::orthographic, Projection::perspective})
      for (double az : {0.0, 30.0, 45.0}) {
        const RenderParams p = params_for(*c.field, az, az == 0 ? 0 : 20, proj);
        const std::string id = std::string(c.name) + "_" + std::to_string(int(az)) +
                               (proj == Projection::perspective ? "p" : "o");
        EXPECT_GT(psnr_vs_reference(id, {c.field, nullptr}, p), c.bound) << id;
      }
}

TEST_F(Slices3d, MipAndCameraInside) {
  auto field = synthetic_fluorescence({48, 40, 32}, {1, 1, 1}, 4000.0);
  RenderParams p = params_for(*field, 30, 20, Projection::perspective);
  p.mode = Mode::mip;
  // The maximum over planes one unit apart misses noise peaks the reference's 0.25-unit samples
  // find (measured 44.7 dB): 40.
  EXPECT_GT(psnr_vs_reference("mip", {field, nullptr}, p), 40.0);
  p.mode = Mode::composite;
  p.camera.eye = field->box().center();
  p.camera.center = p.camera.eye + glm::dvec3(1, 0.3, 0.2);
  p.camera.up = {0, 0, 1};
  p.camera.fov_y_deg = 60;
  // Planes start at depth 0 as the reference's rays start at the eye (measured 58.0 dB): 50.
  // With a 60 degree view, dropping the per-pixel 1 / cos slab length measured 36.6 dB here.
  EXPECT_GT(psnr_vs_reference("inside", {field, nullptr}, p), 50.0);
  p.mode = Mode::isosurface;  // planes at fixed depths cannot find crossings: a clear refusal
  p.surfaces = {{1000, {1, 1, 1}, 1}};
  try {
    methods::require_supported("slices3d", p);
    ADD_FAILURE() << "isosurface accepted";
  } catch (const UserError& e) {
    EXPECT_EQ(e.code(), "unsupported");
    EXPECT_EQ(e.field(), "render.mode");
  }
}

// The microscopy sample model against the reference. Planes one unit apart against the
// reference's 0.25-unit steps on smooth spots measured 67-70 dB single-channel (above); the
// bounds below are 45 dB where the same holds, lower where noted.
TEST_F(Slices3d, ChannelsShadingClipping) {
  test::TwoChannels t = test::two_channels();
  // Per-sample mixing with a'_c for a one-unit slab (0.25 in the reference): the overlap's
  // colour weights move by ~2% (measured 57 dB); mixing after compositing costs ~25 dB.
  EXPECT_GT(psnr_vs_reference("channels_composite", t.input, t.params), 45.0);
  for (Mode m : {Mode::mip, Mode::minip, Mode::average}) {
    t.params.mode = m;
    if (m == Mode::minip)
      for (ChannelParams& c : t.params.channels) c.colormap.points.front()[0] = 0;
    // Blended (value, flag) pairs per channel, colours added in the last pass (measured
    // 63 / 58 / 57 dB for mip / minip / average).
    EXPECT_GT(psnr_vs_reference(std::string("channels_") + to_string(m), t.input, t.params), 45.0)
        << to_string(m);
  }
  t = test::two_channels();
  t.params.shading.enabled = true;
  // On-the-fly central differences as the reference's (measured 59 dB): 45.
  EXPECT_GT(psnr_vs_reference("shading_channels", t.input, t.params), 45.0);
  const Box b = render_box(*t.a);
  t.params.clip.box = Box{b.lo + glm::dvec3(6, 3, 4), b.hi - glm::dvec3(10, 2, 5)};
  t.params.clip.planes = {{1, 1, 0, -30}, {0, -0.3, 1, -4}};
  // The planes cover only the clip box; the planes' cut is per pixel while the reference's rays
  // start exactly on it, so a slab at the cut is up to a unit off (measured 50 dB): 40.
  EXPECT_GT(psnr_vs_reference("clip_shaded", t.input, t.params), 40.0);
}

TEST_F(Slices3d, ChannelsShareUploadsAndNonFinite) {
  test::TwoChannels t = test::two_channels(32);
  Slices3dRenderer r(*context_);
  r.render(t.input, t.params);
  t.params.channels[1].colormap.points.back()[4] = 0.9;
  r.render(t.input, t.params);
  EXPECT_EQ(r.stats().texture_uploads, 2);  // one texture per channel, kept across maps
  auto f = test::nonfinite_spots({40, 36, 28});
  RenderParams p = params_for(*f, 30, 20, Projection::perspective);
  p.colormap.points = {{6000, 0, 0, 0, 0}, {30000, 1, 0.6, 0.2, 0.15}, {60000, 0.3, 0.8, 1, 0.5}};
  // ±Inf voxels clamped to the finite range, NaN transparent where it reaches (raycast's rule);
  // the reference renders the clamped field (measured 53 dB).
  const Image a = r.render({f, nullptr}, p).image;
  const Image ref = ReferenceRenderer().render(RenderInput(test::clamp_infinities(*f)), p).image;
  test::maybe_write("nonfinite", "slices3d", a, ref);
  std::printf("nonfinite: PSNR %.2f dB\n", metrics::psnr(a, ref));
  EXPECT_GT(metrics::psnr(a, ref), 40.0);
}

TEST_F(Slices3d, OneUploadAcrossColourMaps) {
  auto field = gaussian_blob({32, 32, 32}, {1, 1, 1}, SampleType::uint8, 6.0, 250.0);
  RenderParams p = params_for(*field, 30, 20, Projection::perspective);
  Slices3dRenderer r(*context_);
  const Image first = r.render({field, nullptr}, p).image;
  p.colormap.points = {{0, 0, 0, 0, 0}, {250, 0.2, 1.0, 0.4, 0.8}};
  const Image second = r.render({field, nullptr}, p).image;
  EXPECT_EQ(r.stats().texture_uploads, 1);
  EXPECT_GT(metrics::max_abs_error(first, second), 20);  // the new colour map did take effect
  // ... and is the reference's image of the new map, not a stale mix (the blob's 60 dB bound).
  EXPECT_GT(metrics::psnr(second, ReferenceRenderer().render({field, nullptr}, p).image), 60.0);
}

// Issue 23: a GL frame over --max-frame-ms ran to its end. Two channels at 512² (the footprint
// rule's planes: several pieces of whole plane triangles) poll between pieces and stop at once.
TEST_F(Slices3d, StopsBetweenPiecesWhenCancelled) {
  const test::TwoChannels t = test::two_channels(512);
  Slices3dRenderer r(*context_);
  test::expect_stops_between_pieces(r, t.input, t.params);
}

}  // namespace
}  // namespace ivie
