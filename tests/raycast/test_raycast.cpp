// Tests of the GL ray caster against the reference: an analytic slab, views and projections, the
// modes, sample types, the camera inside, extreme opacities, and skipping that changes nothing.
// Skips when no GL context can be made. Depends on: renderer/raycast, reference, metrics,
// imageio, filters (gradient), tests/gl/gl_test.h, GoogleTest.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "renderer/filters/evaluator.h"
#include "renderer/imageio/imageio.h"
#include "renderer/metrics/metrics.h"
#include "renderer/raycast/raycast.h"
#include "renderer/reference/reference.h"
#include "renderer/volume/synthetic.h"
#include "tests/common/method_test.h"
#include "tests/common/sample_scenes.h"
#include "tests/gl/gl_test.h"

namespace ivie {
namespace {

// Three Gaussian cells of different sizes on a dim background, sampled in world units.
std::shared_ptr<const Field> cells(Dims dims, Spacing spacing,
                                   SampleType type = SampleType::uint8) {
  const double peak = type == SampleType::uint8 ? 250.0 : 60000.0;
  glm::dvec3 size;
  for (int a = 0; a < 3; ++a) size[a] = static_cast<double>(dims[a] - 1) * spacing[a];
  return sampled_field(dims, spacing, type, [=](const glm::dvec3& x) {
    const glm::dvec3 u = x / glm::max(size, glm::dvec3(1e-9));
    const double blobs[3][4] = {
        {0.3, 0.4, 0.5, 0.18}, {0.7, 0.6, 0.4, 0.12}, {0.5, 0.25, 0.7, 0.1}};
    double v = 0.04 * peak;
    for (const auto& b : blobs) {
      const glm::dvec3 d = u - glm::dvec3(b[0], b[1], b[2]);
      v += 0.9 * peak * std::exp(-glm::dot(d, d) / (2 * b[3] * b[3]));
    }
    return std::min(v, peak);
  });
}

RenderParams params_for(const Field& f, double az, double el, Projection proj, int size = 96) {
  RenderParams p;
  p.camera = orbit_camera(render_box(f), az, el, 1.0, proj);
  p.width = p.height = size;
  const double top = f.range[1];
  p.colormap.points = {
      {0.1 * top, 0, 0, 0, 0}, {0.5 * top, 1.0, 0.6, 0.2, 0.15}, {top, 0.3, 0.8, 1.0, 0.5}};
  return p;
}

class Raycast : public ::testing::Test {
 protected:
  void SetUp() override {
    try {
      context_.emplace(gl::Context::create());
    } catch (const UserError& e) {
      GTEST_SKIP() << "no GL context can be made: " << e.what();
    }
  }
  // Renders with the ray caster and the reference; PSNR of the pair (written when IVIE_TEST_OUT
  // names a folder).
  double psnr_vs_reference(const std::string& name, const RenderInput& in, const RenderParams& p,
                           RaycastOptions opt = {}) {
    RaycastRenderer rc(*context_, opt);
    return test::psnr_vs_reference(rc, name, in, p);
  }
  std::optional<gl::Context> context_;
};

TEST_F(Raycast, ConstantSlabMatchesAnalyticOpacity) {
  // The optical depth is L / unit whatever the step, so A = 1 - (1 - a)^(L / unit) up to float
  // rounding of the per-step correction.
  const test::ConstantSlab slab = test::constant_slab(32);
  RaycastRenderer rc(*context_);
  const Image img = rc.render({slab.field, nullptr}, slab.params).image;
  for (int y = 0; y < 32; y += 5)
    for (int x = 0; x < 32; x += 5)
      EXPECT_NEAR(img.pixel(x, y)[0], slab.expected, 0.51) << x << "," << y;
}

TEST_F(Raycast, MatchesReferenceOverViews) {
  auto field = cells({48, 40, 32}, {1, 1, 1});
  for (Projection proj : {Projection::orthographic, Projection::perspective})
    for (double az : {0.0, 30.0, 45.0, 200.0}) {
      const RenderParams p = params_for(*field, az, az == 0 ? 0 : 20, proj);
      // Same midpoint rule as the reference at twice its step (0.5 vs 0.25 units) on a smooth
      // field, with GPU-precision trilinear weights: measured 70-73 dB (llvmpipe); 50 dB (RMSE
      // 0.8 steps) leaves room for a GPU's 8-bit filtering weights, while a wrong ray, texel
      // offset or opacity correction costs far more.
      EXPECT_GT(psnr_vs_reference("view_" + std::to_string(int(az)) +
                                      (proj == Projection::perspective ? "p" : "o"),
                                  {field, nullptr}, p),
                50.0)
          << az;
    }
}

TEST_F(Raycast, PreIntegrationResolvesSharpColourMaps) {
  // Smooth cells under a map with two one-unit steps: the samples (half a unit apart) alias the
  // steps; segments between them classified whole do not (renderer/sample/preintegrate.h). The
  // truth is the reference at a step of 0.02 units (its default 0.25 is itself only 44 dB
  // here). Measured at 96 x 96 (llvmpipe): pre-integrated 56.5-58.2 dB, post 40.3 dB. On smooth
  // maps pre-integration costs accuracy far above the 40 dB bar (68.5-68.8 against 76.3 dB:
  // the value between two samples is taken linear).
  const auto field = cells({48, 40, 32}, {1, 1, 1});
  for (const Projection proj : {Projection::orthographic, Projection::perspective}) {
    RenderParams p = params_for(*field, 30, 20, proj);
    p.colormap.points = {
        {60, 0, 0, 0, 0}, {61, 1, 0.5, 0.2, 0.9}, {200, 1, 0.5, 0.2, 0.9}, {201, 0.2, 0.5, 1, 0.3}};
    p.classification = Classification::preintegrated;  // raycast's default is post
    RenderParams fine = p;
    fine.step = 0.02;
    const Image truth = ReferenceRenderer().render({field, nullptr}, fine).image;
    RaycastRenderer rc(*context_);
    const Image pre = rc.render({field, nullptr}, p).image;
    p.classification = Classification::post;
    const Image post = rc.render({field, nullptr}, p).image;
    test::maybe_write(proj == Projection::perspective ? "sharp_map_p" : "sharp_map_o", "raycast",
                      pre, truth);
    EXPECT_GT(metrics::psnr(pre, truth), 50.0);
    EXPECT_GT(metrics::psnr(pre, truth), metrics::psnr(post, truth) + 8.0);
  }
}

TEST_F(Raycast, AnisotropicAndTypes) {
  auto aniso = cells({40, 36, 12}, {0.5, 0.5, 2.0});
  // z spacing 4x: texture coordinates and the unit distance (0.5) per axis; same 50 dB bound.
  EXPECT_GT(psnr_vs_reference("aniso", {aniso, nullptr},
                              params_for(*aniso, 30, 15, Projection::perspective)),
            50.0);
  for (SampleType t : {SampleType::uint16, SampleType::float32}) {
    auto field = cells({40, 36, 24}, {1, 1, 1}, t);
    EXPECT_GT(psnr_vs_reference(std::string("type_") + to_string(t), {field, nullptr},
                                params_for(*field, 45, 30, Projection::orthographic)),
              50.0);
  }
}

TEST_F(Raycast, Modes) {
  auto field = cells({48, 40, 32}, {1, 1, 1});
  const RenderInput in{field, filters::gradient_magnitude(*field)};
  RenderParams p = params_for(*field, 30, 20, Projection::perspective);
  p.mode = Mode::mip;
  // The maximum of samples 0.5 units apart on smooth cells (measured 67 dB): 50 dB as composite.
  EXPECT_GT(psnr_vs_reference("mip", in, p), 50.0);
  p.mode = Mode::iso;
  p.iso.values = {120, 200};
  p.iso.width = 20;
  // A band 20 units wide is a thin shell: twice the reference's step samples it more coarsely
  // (measured 57 dB), hence 45.
  EXPECT_GT(psnr_vs_reference("iso", in, p), 45.0);
  p.mode = Mode::boundary;
  p.colormap.points = {{0, 1.0, 0.8, 0.4, 0.6}, {255, 0.4, 0.8, 1.0, 0.6}};
  EXPECT_GT(psnr_vs_reference("boundary", in, p), 50.0);  // the gradient is one more smooth field
}

TEST_F(Raycast, CameraInsideAndExtremes) {
  auto field = cells({48, 40, 32}, {1, 1, 1});
  RenderParams p = params_for(*field, 0, 0, Projection::perspective);
  p.camera.eye = field->box().center();
  p.camera.center = p.camera.eye + glm::dvec3(1, 0.3, 0.2);
  p.camera.up = {0, 0, 1};
  p.camera.fov_y_deg = 60;
  // Rays start at the eye (t0 clamped to 0) as in the reference (measured 65 dB): 50 dB.
  EXPECT_GT(psnr_vs_reference("inside", {field, nullptr}, p), 50.0);
  p = params_for(*field, 30, 20, Projection::perspective);
  p.background = {0.2, 0.4, 0.6};
  p.colormap.points = {{0, 0.9, 0.5, 0.1, 1e-6}, {255, 0.1, 0.5, 0.9, 1e-6}};
  EXPECT_GT(psnr_vs_reference("faint", {field, nullptr}, p), 50.0);  // a NaN would read 0 and fail
  // Opacity 1: the first sample decides; it sits half a step inside the box in both renderers,
  // but on the silhouette rays graze the box and float and double disagree (measured 57 dB): 45.
  p.colormap.points = {{0, 0.9, 0.5, 0.1, 1.0}, {255, 0.1, 0.5, 0.9, 1.0}};
  EXPECT_GT(psnr_vs_reference("solid", {field, nullptr}, p), 45.0);
}

TEST_F(Raycast, DimensionOne) {
  // A single image is a slab one unit thick (docs/reference.md): the box, not the texture,
  // gives its thickness; the texture clamps to the one layer. Measured 73-84 dB; the bound is lower
  // for the slab's edges, where rays graze a box one unit thick (two samples here, four in the
  // reference): 40 dB.
  auto plane = cells({40, 32, 1}, {1, 1, 1});
  auto wall = cells({1, 32, 24}, {1, 1, 1});
  for (double az : {0.0, 40.0, 90.0}) {
    EXPECT_GT(psnr_vs_reference("dim1_z_" + std::to_string(int(az)), {plane, nullptr},
                                params_for(*plane, az, 10, Projection::orthographic)),
              40.0)
        << az;
    EXPECT_GT(psnr_vs_reference("dim1_x_" + std::to_string(int(az)), {wall, nullptr},
                                params_for(*wall, az, 10, Projection::perspective)),
              40.0)
        << az;
  }
}

TEST_F(Raycast, ExtremeStepsAndZoom) {
  auto field = cells({48, 40, 32}, {1, 1, 1});
  RenderParams p = params_for(*field, 30, 20, Projection::perspective, 48);
  // 50 samples per unit (about 4000 on the longest ray): tiny per-step opacities, float
  // accumulation over thousands of steps; the image must not drift from the reference.
  p.step = 0.02;
  EXPECT_GT(psnr_vs_reference("step0.02", {field, nullptr}, p), 50.0);
  p.step = 0;
  p.camera = orbit_camera(field->box(), 30, 20, 8.0, Projection::perspective);
  // 8x zoom: each voxel covers many pixels, the same rays as the reference: 50 dB.
  EXPECT_GT(psnr_vs_reference("zoom8", {field, nullptr}, p), 50.0);
  p.camera = orbit_camera(field->box(), 30, 20, 0.05, Projection::orthographic);
  p.width = p.height = 7;
  // 1/20 zoom: the volume covers under a pixel; nearly all background.
  EXPECT_GT(psnr_vs_reference("zoom_tiny", {field, nullptr}, p), 40.0);
}

TEST_F(Raycast, SkippingChangesNothing) {
  auto field = cells({64, 64, 48}, {1, 1, 1});
  RenderParams p = params_for(*field, 30, 20, Projection::perspective);
  // Sparse: only the cores of the cells are visible, so most bricks are empty.
  p.colormap.points = {{0.6 * field->range[1], 0, 0, 0, 0}, {field->range[1], 1, 0.8, 0.3, 0.4}};
  RaycastOptions none;
  none.skip_empty = false;
  none.early_termination = false;
  RaycastRenderer fast(*context_), slow(*context_, none);
  const Image a = fast.render({field, nullptr}, p).image,
              b = slow.render({field, nullptr}, p).image;
  EXPECT_GT(fast.stats().bricks_visible, 0);
  EXPECT_LT(fast.stats().bricks_visible, fast.stats().bricks / 2);  // it does skip
  // Skipped samples contribute exactly 0; termination at 0.999 moves a channel by at most 0.001:
  // one 8-bit step at most after rounding.
  EXPECT_LE(metrics::max_abs_error(a, b), 1);
  EXPECT_EQ(fast.stats().texture_uploads, 1);
  fast.render({field, nullptr}, p);
  EXPECT_EQ(fast.stats().texture_uploads, 1);  // an unchanged field is not uploaded again
}

// The microscopy sample model (CONTRACT "Microscopy scene fields") against the reference. Where
// the method's step (0.5 units) and the reference's (0.25) give the same integral up to sampling
// error the bound is 45 dB; the measured figure is beside each.
TEST_F(Raycast, ChannelsCompositeAndAdditive) {
  test::TwoChannels t = test::two_channels();
  // Per-sample mixing (a' = 1 - prod(1 - a'_c), colours weighted by a'_c): measured 63 dB. The
  // weights a'_c depend on the step (0.5 here, 0.25 in the reference), so the colour of an
  // overlap moves by ~1%: 45 dB still catches a channel mixed after compositing (~25 dB).
  EXPECT_GT(psnr_vs_reference("channels_composite", t.input, t.params), 45.0);
  for (Mode m : {Mode::mip, Mode::minip, Mode::average}) {
    t.params.mode = m;
    // minip: the minimum is the background level nearly everywhere; maps from 0 show it.
    if (m == Mode::minip)
      for (ChannelParams& c : t.params.channels) c.colormap.points.front()[0] = 0;
    // One value per channel along the ray, colours added: the max/min/mean of smooth samples
    // 0.5 units apart (measured 67 / 74 / 86 dB for mip / minip / average).
    EXPECT_GT(psnr_vs_reference(std::string("channels_") + to_string(m), t.input, t.params), 45.0)
        << to_string(m);
  }
}

TEST_F(Raycast, ChannelsShareUploads) {
  test::TwoChannels t = test::two_channels(32);
  RaycastRenderer rc(*context_);
  rc.render(t.input, t.params);
  EXPECT_EQ(rc.stats().texture_uploads, 2);              // one 3-D texture per channel
  t.params.channels[1].colormap.points.back()[4] = 0.9;  // only one channel's map changes
  t.params.mode = Mode::mip;
  rc.render(t.input, t.params);
  t.params.channels[0].colormap.points.front()[0] += 5;
  rc.render(t.input, t.params);
  EXPECT_EQ(rc.stats().texture_uploads, 2);  // the tables change, the textures stay
}

// One volume channel shown twice, under two colour maps (two bands of one stain): its brick
// ranges are computed once and stay for the next frame (the second frame used to read a
// moved-from range table and crash), and the mix matches the reference.
TEST_F(Raycast, OneFieldShownByTwoChannels) {
  test::TwoChannels t = test::two_channels(32);
  t.input.channels[1] = t.input.channels[0];
  RaycastRenderer rc(*context_);
  const Image first = rc.render(t.input, t.params).image;
  EXPECT_EQ(rc.render(t.input, t.params).image, first);
  t.params.channels[1].colormap.points.back()[4] = 0.9;
  const Image other = rc.render(t.input, t.params).image;
  EXPECT_NE(other, first);
  // As ChannelsCompositeAndAdditive: the step differs from the reference's by 2x (45 dB).
  EXPECT_GT(psnr_vs_reference("channels_same_field", t.input, t.params), 45.0);
}

TEST_F(Raycast, Shading) {
  test::TwoChannels t = test::two_channels();
  t.params.shading.enabled = true;
  // On-the-fly central differences one voxel apart, as the reference: the same normals up to
  // float rounding, the remaining error is the step (measured 65 dB two channels, 72 one, 69
  // orthographic).
  EXPECT_GT(psnr_vs_reference("shading_channels", t.input, t.params), 45.0);
  RenderParams one = t.params;
  one.channels.clear();
  one.shading.specular = 0.6, one.shading.shininess = 40;  // a sharp highlight
  EXPECT_GT(psnr_vs_reference("shading_one", RenderInput(t.a), one), 45.0);
  one.camera.projection = Projection::orthographic;  // the headlight along -forward
  EXPECT_GT(psnr_vs_reference("shading_ortho", RenderInput(t.a), one), 45.0);
  // Precomputed gradients (RGB16F, trilinear) equal the on-the-fly differences up to half-float
  // rounding of the normal (~5e-4): at most one 8-bit step.
  RaycastOptions on_the_fly;
  on_the_fly.gradient_textures = false;
  RaycastRenderer textured(*context_), fly(*context_, on_the_fly);
  EXPECT_LE(metrics::max_abs_error(textured.render(t.input, t.params).image,
                                   fly.render(t.input, t.params).image),
            1);
  // A point map (the chain's intensity table) is not interpolated like the field: on the fly
  // then, still the reference's normals (measured 66 dB).
  one.point_map.table = {0, 40000, 52000, 60000};
  one.point_map.lo = 0, one.point_map.hi = 250;
  one.colormap.points = {{8000, 1, 0.8, 0.4, 0}, {60000, 1, 0.8, 0.4, 0.4}};
  EXPECT_GT(psnr_vs_reference("shading_point_map", RenderInput(t.a), one), 45.0);
}

TEST_F(Raycast, Clipping) {
  test::TwoChannels t = test::two_channels();
  const Box b = render_box(*t.a);
  t.params.clip.box = Box{b.lo + glm::dvec3(6, 3, 4), b.hi - glm::dvec3(10, 2, 5)};
  t.params.clip.planes = {{1, 1, 0, -30}, {0, -0.3, 1, -4}};
  // The kept part of each ray is one interval, sampled from its start like the reference
  // (measured 64-66 dB): a clip tested per sample instead would put the cut faces off by up to a
  // step, ~35 dB.
  EXPECT_GT(psnr_vs_reference("clip", t.input, t.params), 45.0);
  t.params.mode = Mode::mip;
  EXPECT_GT(psnr_vs_reference("clip_mip", t.input, t.params), 45.0);
  t.params.mode = Mode::composite;
  t.params.shading.enabled = true;
  EXPECT_GT(psnr_vs_reference("clip_shaded", t.input, t.params), 45.0);
}

TEST_F(Raycast, IsoSurfaces) {
  test::TwoChannels t = test::two_channels();
  RenderParams p = t.params;
  p.channels.clear();
  p.mode = Mode::isosurface;
  const double top = t.a->range[1];
  p.surfaces = {{0.3 * top, {0.9, 0.8, 0.3}, 0.4}, {0.7 * top, {0.3, 0.6, 1.0}, 1.0}};
  // First crossing per surface, bisected to 1/256 of the step then the linear root (the
  // reference bisects to double precision): the hit moves by ~1e-3 voxel, the shading with it;
  // silhouettes where the step (twice the reference's) misses a grazing crossing cost most
  // (measured: identical 8-bit images, both views). The target is 35 dB on real data;
  // 40 here leaves room for GPUs' texture filtering.
  EXPECT_GT(psnr_vs_reference("isosurface", RenderInput(t.a), p), 40.0);
  p.shading.enabled = true, p.shading.specular = 0.5;
  p.clip.planes = {{0, 0, -1, 16}};  // cut open: the inner surface shows through the outer
  EXPECT_GT(psnr_vs_reference("isosurface_clip", RenderInput(t.a), p), 40.0);
}

TEST_F(Raycast, NonFiniteAndWideRange) {
  auto f = test::nonfinite_spots({40, 36, 28});
  RenderParams p = params_for(*f, 30, 20, Projection::perspective, 64);
  const double top = 60000.0;
  p.colormap.points = {
      {0.1 * top, 0, 0, 0, 0}, {0.5 * top, 1, 0.6, 0.2, 0.15}, {top, 0.3, 0.8, 1, 0.5}};
  // IVIE's rule: a ±Inf voxel is clamped to the field's finite range before interpolation (a
  // saturated voxel), a NaN voxel makes the samples it touches transparent. The reference
  // renders the clamped field (NaN kept); the speckle left is where float and double
  // filtering disagree on which samples a NaN reaches; measured 65 dB, mip 58).
  RenderInput clamped(test::clamp_infinities(*f));
  RaycastRenderer rc(*context_);
  auto vs_clamped = [&](const std::string& name) {
    const Image a = rc.render({f, nullptr}, p).image;
    const Image b = ReferenceRenderer().render(clamped, p).image;
    test::maybe_write(name, "raycast", a, b);
    std::printf("%s: PSNR %.2f dB\n", name.c_str(), metrics::psnr(a, b));
    return metrics::psnr(a, b);
  };
  EXPECT_GT(vs_clamped("nonfinite"), 40.0);
  p.mode = Mode::mip;
  EXPECT_GT(vs_clamped("nonfinite_mip"), 40.0);
  auto w = test::wide_range_spots({40, 36, 28});
  p = params_for(*w, 30, 20, Projection::perspective, 64);
  // A map over [1e-12, 1e-10] of data over [1e-30, 1e30]: the tables span the map's points, so
  // its 4096 entries resolve it (a table over the data range had one entry per 2e26), and the
  // shader filters the float texture itself (exact_filtering: the texture unit's 8-bit weights
  // misplace values by 1/512 of a cell's spread, here up to 1e26; llvmpipe filters float
  // textures in float, so only a GPU shows that). Measured 45 dB: the map's ramp is one voxel
  // thick in this data, so float and double trilinear values differ visibly at its edge; 40.
  p.colormap.points = {{1e-12, 0, 0, 0, 0}, {5e-11, 0.2, 0.5, 1, 0.1}, {1e-10, 1, 0.9, 0.5, 0.3}};
  EXPECT_GT(psnr_vs_reference("wide_range", {w, nullptr}, p), 40.0);
}

// Issue 23: a GL frame over --max-frame-ms ran to its end (29.5 s against a 10 s limit). A
// 512² frame (about 4e7 samples, ten times gl::kFirstPieceSamples: several pieces of rows)
// polls between its pieces and stops at the first that finds it cancelled.
TEST_F(Raycast, StopsBetweenPiecesWhenCancelled) {
  auto field = cells({48, 40, 32}, {1, 1, 1});
  RaycastRenderer rc(*context_);
  test::expect_stops_between_pieces(rc, {field, nullptr},
                                    params_for(*field, 30, 20, Projection::perspective, 512));
}

}  // namespace
}  // namespace ivie
