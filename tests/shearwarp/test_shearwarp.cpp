// Tests of the shear-warp renderer: an analytic slab, agreement with the reference ray caster over
// views, projections, spacings and modes, skipping that changes nothing, degenerate inputs.
// Depends on: renderer/shearwarp, renderer/reference, renderer/metrics, renderer/imageio,
// GoogleTest.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "renderer/filters/evaluator.h"
#include "renderer/imageio/imageio.h"
#include "renderer/metrics/metrics.h"
#include "renderer/reference/reference.h"
#include "renderer/shearwarp/factor.h"
#include "renderer/shearwarp/shearwarp.h"
#include "renderer/volume/synthetic.h"
#include "tests/common/method_test.h"
#include "tests/common/sample_scenes.h"

namespace ivie {
namespace {

// A fluorescence-like test field: a few Gaussian spots of different sizes on a dim background.
std::shared_ptr<const Field> spots(Dims dims, Spacing spacing,
                                   SampleType type = SampleType::uint8) {
  Field f = make_field(dims, spacing, type);
  const double peak = type == SampleType::uint8 ? 250.0 : 60000.0;
  const double blobs[4][4] = {
      {0.3, 0.4, 0.5, 0.18}, {0.7, 0.6, 0.4, 0.12}, {0.5, 0.25, 0.7, 0.1}, {0.45, 0.7, 0.3, 0.08}};
  for (std::int64_t k = 0; k < dims[2]; ++k)
    for (std::int64_t j = 0; j < dims[1]; ++j)
      for (std::int64_t i = 0; i < dims[0]; ++i) {
        const double p[3] = {
            static_cast<double>(i) / static_cast<double>(std::max<std::int64_t>(dims[0] - 1, 1)),
            static_cast<double>(j) / static_cast<double>(std::max<std::int64_t>(dims[1] - 1, 1)),
            static_cast<double>(k) / static_cast<double>(std::max<std::int64_t>(dims[2] - 1, 1))};
        double v = 0.04 * peak;
        for (const auto& b : blobs) {
          const double d2 = (p[0] - b[0]) * (p[0] - b[0]) + (p[1] - b[1]) * (p[1] - b[1]) +
                            (p[2] - b[2]) * (p[2] - b[2]);
          v += peak * 0.9 * std::exp(-d2 / (2 * b[3] * b[3]));
        }
        v = std::min(v, peak);
        const auto idx = static_cast<std::size_t>((k * dims[1] + j) * dims[0] + i);
        if (type == SampleType::uint8)
          f.samples_mut<std::uint8_t>()[idx] = static_cast<std::uint8_t>(v);
        else if (type == SampleType::uint16)
          f.samples_mut<std::uint16_t>()[idx] = static_cast<std::uint16_t>(v);
        else
          f.samples_mut<float>()[idx] = static_cast<float>(v);
      }
  finish_field(f);
  return std::make_shared<const Field>(std::move(f));
}

RenderParams params_for(const Field& f, double az, double el, Projection proj, int size = 96) {
  RenderParams p;
  p.camera = orbit_camera(f.box(), az, el, 1.0, proj);
  p.width = p.height = size;
  const double top = f.range[1];
  p.colormap.points = {
      {0.1 * top, 0, 0, 0, 0}, {0.5 * top, 1.0, 0.6, 0.2, 0.15}, {top, 0.3, 0.8, 1.0, 0.5}};
  return p;
}

double psnr_vs_reference(const std::string& name, const RenderInput& in, const RenderParams& p,
                         ShearWarpOptions opt = {}) {
  ShearWarpRenderer sw(opt);
  return test::psnr_vs_reference(sw, name, in, p);
}

TEST(ShearWarp, PreIntegrationRendersBinarySkeletonsCloserToTheReference) {
  // One sample per layer over-weights the 255 voxels of a one-voxel line (issue 10); segments
  // between layers, classified whole, follow the ramp the reference samples finely. Measured at
  // 96 x 96: pre-integrated 35.5-40.5 dB, post-classified 34.7-38.1, 0.7-2.7 dB better on every
  // view. What is left is in-plane: the intermediate image (one pixel per output pixel) is
  // resampled once more by the warp; at two intermediate pixels per output pixel the same views
  // are 43-48 dB (post 38-39), at about three times the compositing time.
  const auto skeleton = binary_skeleton({48, 48, 48});
  double gain = 0;
  for (const Projection proj : {Projection::orthographic, Projection::perspective})
    for (const double az : {0.0, 30.0, 70.0}) {
      RenderParams p = params_for(*skeleton, az, 20, proj);
      p.colormap.points = {{0, 0, 0, 0, 0}, {255, 1, 1, 1, 0.4}};
      const std::string name = std::string(proj == Projection::orthographic ? "ortho" : "persp") +
                               "_skeleton_az" + std::to_string(static_cast<int>(az));
      const double pre = psnr_vs_reference(name, {skeleton, nullptr}, p);
      p.classification = Classification::post;
      const double post = psnr_vs_reference(name + "_post", {skeleton, nullptr}, p);
      EXPECT_GT(pre, 35.0) << name;
      EXPECT_GT(pre, post + 0.4) << name;
      gain += (pre - post) / 6;
    }
  EXPECT_GT(gain, 1.5);  // 1.9 dB on average
}

TEST(ShearWarp, ConstantSlabMatchesAnalyticOpacity) {
  // Every ray through the slab has optical depth L / unit, so A = 1 - (1 - a)^(L / unit)
  // exactly (the trapezoid rule is exact on a constant).
  const test::ConstantSlab slab = test::constant_slab(64);
  ShearWarpRenderer sw;
  const Image img = sw.render({slab.field, nullptr}, slab.params).image;
  for (int y = 0; y < 64; y += 7)
    for (int x = 0; x < 64; x += 7)
      EXPECT_NEAR(img.pixel(x, y)[0], slab.expected, 0.51) << x << "," << y;  // 8-bit rounding only
}

TEST(ShearWarp, MatchesReferenceOrthographic) {
  auto field = spots({48, 40, 32}, {1, 1, 1});
  for (double az : {0.0, 30.0, 45.0, 120.0}) {
    const RenderParams p = params_for(*field, az, az == 0 ? 0 : 20, Projection::orthographic);
    // Shear-warp samples once per slice (the reference 4 times per unit) and interpolates twice
    // (bilinear in the slice, bilinear in the warp): on this smooth field that costs a few 8-bit
    // steps RMS, so 30 dB (RMSE 8) leaves room; a wrong shear or opacity correction gives < 20 dB.
    EXPECT_GT(psnr_vs_reference("ortho_az" + std::to_string(int(az)), {field, nullptr}, p), 30.0)
        << az;
  }
}

TEST(ShearWarp, MatchesReferencePerspective) {
  auto field = spots({48, 40, 32}, {1, 1, 1});
  for (double az : {0.0, 30.0, 45.0, 200.0}) {
    const RenderParams p = params_for(*field, az, 25, Projection::perspective);
    // Same bound as orthographic: the per-plane scale keeps the sampling the same order.
    EXPECT_GT(psnr_vs_reference("persp_az" + std::to_string(int(az)), {field, nullptr}, p), 30.0)
        << az;
  }
}

TEST(ShearWarp, AnisotropicSpacing) {
  // z spacing 4x the in-plane one (a microscope stack): the principal axis and the opacity
  // correction must use voxel units; the 30 dB bound is the same as above.
  auto field = spots({40, 36, 12}, {0.5, 0.5, 2.0});
  for (Projection proj : {Projection::orthographic, Projection::perspective})
    for (double az : {0.0, 30.0, 70.0}) {
      const RenderParams p = params_for(*field, az, 15, proj);
      EXPECT_GT(psnr_vs_reference("aniso_az" + std::to_string(int(az)), {field, nullptr}, p), 30.0)
          << az;
    }
}

TEST(ShearWarp, SliceCountKeepsTheImage) {
  // Opacity correction makes the image independent of the plane count up to sampling error:
  // twice the planes (trilinear planes between the slices) stays within the 30 dB bound, half of
  // them loses detail along the axis, hence the looser 25 dB.
  auto field = spots({48, 40, 32}, {1, 1, 1});
  RenderParams p = params_for(*field, 30, 20, Projection::orthographic);
  p.slices = 64;
  EXPECT_GT(psnr_vs_reference("slices64", {field, nullptr}, p), 30.0);
  p.slices = 16;
  EXPECT_GT(psnr_vs_reference("slices16", {field, nullptr}, p), 25.0);
  // 4096 planes (128 per voxel): per-plane opacities near 1e-4 and float accumulation over
  // thousands of planes must not drift (issue 6's stress case); same 30 dB bound.
  p.slices = 4096;
  EXPECT_GT(psnr_vs_reference("slices4096", {field, nullptr}, p), 30.0);
}

TEST(ShearWarp, DimensionOne) {
  // A single image is a slab one unit thick (docs/reference.md): face-on it shows opacity a,
  // edge-on a thin layer. Few pixels are covered, so the bound is on the whole image: 30 dB.
  auto plane = spots({40, 32, 1}, {1, 1, 1});
  auto wall = spots({1, 32, 24}, {1, 1, 1});
  for (double az : {0.0, 40.0, 90.0}) {
    EXPECT_GT(psnr_vs_reference("dim1_z_az" + std::to_string(int(az)), {plane, nullptr},
                                params_for(*plane, az, 10, Projection::orthographic)),
              30.0)
        << az;
    EXPECT_GT(psnr_vs_reference("dim1_x_az" + std::to_string(int(az)), {wall, nullptr},
                                params_for(*wall, az, 10, Projection::perspective)),
              30.0)
        << az;
  }
}

TEST(ShearWarp, ThinAnisotropicLayersSeenObliquely) {
  // One and two layers 0.8 apart over a 0.5 grid at 35 degrees: in voxel units the view follows x
  // more than z, and slicing across the layer showed stripes (22.6 / 26.6 dB in the stability
  // sweep). Kept principal, the thin axis gives 38-41 dB (22-31 without); 30 dB is the
  // DimensionOne bound.
  for (std::int64_t nz : {1, 2}) {
    auto layer = spots({40, 32, nz}, {0.5, 0.5, 0.8});
    for (Projection proj : {Projection::orthographic, Projection::perspective})
      EXPECT_GT(psnr_vs_reference("thin_nz" + std::to_string(nz), {layer, nullptr},
                                  params_for(*layer, 35, 20, proj)),
                30.0)
          << "nz = " << nz;
  }
}

TEST(ShearWarp, CameraInsideTheVolume) {
  // Perspective from the centre looking along an oblique direction: only what lies in front of
  // the eye counts. Near the eye a plane's perspective scale is large, so the bound is 25 dB.
  auto field = spots({48, 40, 32}, {1, 1, 1});
  RenderParams p = params_for(*field, 0, 0, Projection::perspective);
  p.camera.eye = field->box().center();
  p.camera.center = p.camera.eye + glm::dvec3(1, 0.3, 0.2);
  p.camera.up = {0, 0, 1};
  p.camera.fov_y_deg = 60;
  EXPECT_GT(psnr_vs_reference("inside_persp", {field, nullptr}, p), 25.0);
  // Orthographic: rays start on the image plane through the eye, which cuts the volume in two.
  p.camera.projection = Projection::orthographic;
  p.camera.parallel_scale = 20;
  EXPECT_GT(psnr_vs_reference("inside_ortho", {field, nullptr}, p), 25.0);
}

TEST(ShearWarp, MipAndIsoModes) {
  auto field = spots({48, 40, 32}, {1, 1, 1});
  RenderParams p = params_for(*field, 30, 20, Projection::perspective);
  p.mode = Mode::mip;
  // The maximum of one sample per slice misses peaks between slices: 30 dB on smooth spots.
  EXPECT_GT(psnr_vs_reference("mip", {field, nullptr}, p), 30.0);
  p.mode = Mode::iso;
  p.iso.values = {120, 200};
  p.iso.width = 20;
  EXPECT_GT(psnr_vs_reference("iso", {field, nullptr}, p), 30.0);
}

TEST(ShearWarp, BoundaryMode) {
  // The paper's boundary detection: opacity times clamp((|grad| - threshold) / scale, 0, 1), the
  // gradient trilinear like the scalar. Both projections, the default scale and an explicit one.
  auto field = spots({48, 40, 32}, {1, 1, 1});
  const RenderInput in{field, filters::gradient_magnitude(*field)};
  for (Projection proj : {Projection::orthographic, Projection::perspective}) {
    RenderParams p = params_for(*field, 30, 20, proj);
    p.colormap.points = {{0, 1.0, 0.8, 0.4, 0.6}, {255, 0.4, 0.8, 1.0, 0.6}};
    const Image composite = ShearWarpRenderer().render(in, p).image;
    p.mode = Mode::boundary;
    const std::string name = proj == Projection::orthographic ? "boundary_ortho" : "boundary_persp";
    // The gradient is one more smooth trilinear field sampled like the scalar: the 30 dB bound of
    // the composite tests holds.
    EXPECT_GT(psnr_vs_reference(name, in, p), 30.0);
    p.boundary.threshold = 0.3 * in.gradient->range[1];
    p.boundary.scale = 0.2 * in.gradient->range[1];
    EXPECT_GT(psnr_vs_reference(name + "_thr", in, p), 30.0);
    // Not vacuous: with an opaque-ish map, hiding the low-gradient interiors changes the image a
    // lot.
    EXPECT_LT(metrics::psnr(ShearWarpRenderer().render(in, p).image, composite), 20.0);
  }
}

TEST(ShearWarp, SampleTypesAndPointMap) {
  for (SampleType t : {SampleType::uint16, SampleType::float32}) {
    auto field = spots({40, 36, 24}, {1, 1, 1}, t);
    RenderParams p = params_for(*field, 45, 30, Projection::orthographic);
    EXPECT_GT(psnr_vs_reference(std::string("type_") + to_string(t), {field, nullptr}, p), 30.0);
    // A decreasing intensity table inverts the field: the background becomes bright.
    p.point_map.table = {field->range[1], 0.0};
    p.point_map.lo = field->range[0];
    p.point_map.hi = field->range[1];
    p.colormap.points = {{0.0, 1, 1, 1, 0.0}, {field->range[1], 1, 1, 1, 0.02}};
    EXPECT_GT(psnr_vs_reference(std::string("pointmap_") + to_string(t), {field, nullptr}, p),
              30.0);
  }
}

TEST(ShearWarp, SkippingChangesNothing) {
  auto field = spots({48, 40, 32}, {1, 1, 1});
  RenderParams p = params_for(*field, 30, 20, Projection::perspective);
  ShearWarpOptions all, none;
  none.skip_empty = false;
  none.early_termination = false;
  ShearWarpRenderer fast(all), slow(none);
  const Image a = fast.render({field, nullptr}, p).image;
  const std::int64_t skipped = fast.last_stats().samples;
  const Image b = slow.render({field, nullptr}, p).image;
  EXPECT_LT(skipped, slow.last_stats().samples);  // it did skip something
  // Empty space contributes exactly zero; early termination at 0.999 moves a channel by at most
  // 0.001 (a quarter step), so a rounded pixel moves by at most one step.
  EXPECT_LE(metrics::max_abs_error(a, b), 1);
  // A dense opaque map: early termination is what skips here, same bound.
  p.colormap.points = {{0, 1, 1, 1, 0.9}, {255, 1, 1, 1, 0.9}};
  const Image c = fast.render({field, nullptr}, p).image;
  const std::int64_t terminated = fast.last_stats().samples;
  const Image d = slow.render({field, nullptr}, p).image;
  EXPECT_LT(terminated, slow.last_stats().samples / 2);
  EXPECT_LE(metrics::max_abs_error(c, d), 1);
}

// A drag's motion frames (fewer planes, a camera that moves every frame) and the stills between
// them reuse the skipping structures: pre-integration's dilated ranges used to be rebuilt
// whenever the ray slope moved them, 150 ms of a 2 ms frame at 256^3. Skipping with the coarser
// dilation still changes nothing.
TEST(ShearWarp, ADragRebuildsNoSkippingStructures) {
  auto field = spots({64, 56, 48}, {1, 1, 1});
  ShearWarpRenderer sw;
  ShearWarpOptions none;
  none.skip_empty = false;
  none.early_termination = false;
  ShearWarpRenderer slow(none);
  const auto frame = [&](double az, int slices) {
    RenderParams p = params_for(*field, az, 20, Projection::orthographic);
    p.slices = slices;
    const Image a = sw.render({field, nullptr}, p).image;
    EXPECT_LE(metrics::max_abs_error(a, slow.render({field, nullptr}, p).image), 1)
        << "az " << az << " slices " << slices;
    return sw.last_stats().skip_builds;
  };
  // The first motion frame and the first still build theirs.
  EXPECT_GT(frame(20, 12), 0);
  EXPECT_GT(frame(20, 0), 0);
  const int axis = sw.last_stats().axis;
  int builds = 0;
  for (double az = 22; az <= 36; az += 2) builds += frame(az, 12);
  builds += frame(36, 0);
  for (double az = 34; az >= 24; az -= 2) builds += frame(az, 12);
  EXPECT_EQ(sw.last_stats().axis, axis) << "the drag must stay on one principal axis";
  EXPECT_EQ(builds, 0);
}

// The fraction of pixels where any channel differs by more than `tol` 8-bit steps.
double fraction_off(const Image& a, const Image& b, int tol) {
  int off = 0;
  for (std::size_t i = 0; i < a.rgba.size(); i += 4)
    for (std::size_t k = 0; k < 3; ++k)
      if (std::abs(int(a.rgba[i + k]) - int(b.rgba[i + k])) > tol) {
        ++off;
        break;
      }
  return off / double(a.width * a.height);
}

TEST(ShearWarp, ExtremeOpacitiesStayFinite) {
  // Opacity 1e-6 (nearly nothing) and 1 (a solid box: the first sample decides). A NaN would come
  // out as 0 in the 8-bit image and disagree with the reference.
  auto field = spots({48, 40, 32}, {1, 1, 1});
  RenderParams p = params_for(*field, 30, 20, Projection::perspective);
  p.background = {0.2, 0.4, 0.6};
  p.colormap.points = {{0, 0.9, 0.5, 0.1, 1e-6}, {255, 0.1, 0.5, 0.9, 1e-6}};
  EXPECT_GT(psnr_vs_reference("faint", {field, nullptr}, p), 30.0);
  // The solid box's silhouette is a hard edge in the reference and one intermediate pixel of
  // bilinear blend here: only pixels on the silhouette (its perimeter, about 3% of this image)
  // may differ by more than 2 steps.
  p.colormap.points = {{0, 0.9, 0.5, 0.1, 1.0}, {255, 0.1, 0.5, 0.9, 1.0}};
  ShearWarpRenderer sw;
  ReferenceRenderer ref;
  const Image a = sw.render({field, nullptr}, p).image, b = ref.render({field, nullptr}, p).image;
  test::maybe_write("solid", "shearwarp", a, b);
  EXPECT_LT(fraction_off(a, b, 2), 0.04);
  EXPECT_GT(metrics::psnr(a, b), 27.0);  // the silhouette pixels alone stay above this
}

TEST(ShearWarp, ZoomAndTinyImages) {
  auto field = spots({48, 40, 32}, {1, 1, 1});
  RenderParams p = params_for(*field, 30, 20, Projection::perspective);
  p.camera = orbit_camera(field->box(), 30, 20, 8.0, Projection::perspective);
  // 8x zoom: the intermediate image follows the output's pixels (no cap) and the planes the
  // pixel footprint (4 per voxel), so little of the warp's magnification is left: measured
  // 65.3 dB (28 dB with the intermediate image capped at 2 px per voxel and one plane per voxel).
  EXPECT_GT(psnr_vs_reference("zoom8", {field, nullptr}, p), 55.0);
  p.camera = orbit_camera(field->box(), 30, 20, 0.05, Projection::orthographic);
  p.width = p.height = 7;
  // At 1/20 zoom the volume covers under a pixel: the image is nearly all background.
  EXPECT_GT(psnr_vs_reference("zoom_tiny", {field, nullptr}, p), 30.0);
}

TEST(ShearWarp, ZoomedInStillsShowNoPlaneStripes) {
  // Smooth spots on 24 layers seen obliquely at zoom 4 under a sharp map: a step between planes
  // spans several pixels, and one plane per layer shows each as a band (the Golgi stack in the
  // browser, issue 10). Full quality steps about a pixel along the ray (footprint_factor, up to
  // 4 planes per layer). Measured at 128²: 57.8 dB against 49.2 with one plane per layer.
  const auto f = test::spots({48, 48, 24}, {1, 1, 1}, SampleType::uint8,
                             {{0.4, 0.45, 0.5, 0.2}, {0.65, 0.6, 0.45, 0.12}});
  RenderParams p = params_for(*f, 35, 25, Projection::perspective, 128);
  p.camera = orbit_camera(f->box(), 35, 25, 4.0, Projection::perspective);
  p.colormap.points = {{100, 1, 1, 1, 0}, {130, 1, 0.8, 0.6, 0.9}};
  const double full = psnr_vs_reference("zoom4_full", {f, nullptr}, p);
  p.slices = 24;
  const double per_layer = psnr_vs_reference("zoom4_per_layer", {f, nullptr}, p);
  EXPECT_GT(full, 52.0);
  EXPECT_GT(full, per_layer + 6.0);
}

TEST(ShearWarp, AMapOverATinyPartOfTheRangeIsResolved) {
  // Data over 1e-30 .. 1e30, a map over [1e-12, 1e-10]: the plain loops' table spans the map's
  // points (the sample model's tables), not the data (one entry per 2e26: 9.9 dB before), and
  // segments that cross its ends are cut there. Measured 38.1 dB (post 37.8) at 96² against the
  // reference at its default step, which is itself not converged on this data (the map's ramp
  // is one voxel thick; tests/accuracy's suite compares with a finer reference: 43.6 dB).
  const auto w = test::wide_range_spots({40, 36, 28});
  RenderParams p = params_for(*w, 30, 20, Projection::perspective);
  p.colormap.points = {{1e-12, 0, 0, 0, 0}, {5e-11, 0.2, 0.5, 1, 0.1}, {1e-10, 1, 0.9, 0.5, 0.3}};
  EXPECT_GT(psnr_vs_reference("wide_range", {w, nullptr}, p), 34.0);
  p.classification = Classification::post;
  EXPECT_GT(psnr_vs_reference("wide_range_post", {w, nullptr}, p), 34.0);
}

}  // namespace
}  // namespace ivie
