// Tests of the shear-warp renderer: an analytic slab, agreement with the reference ray caster over
// views, projections, spacings and modes, skipping that changes nothing, degenerate inputs.
// Depends on: renderer/shearwarp, renderer/reference, renderer/metrics, renderer/imageio, GoogleTest.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>

#include "renderer/imageio/imageio.h"
#include "renderer/metrics/metrics.h"
#include "renderer/reference/reference.h"
#include "renderer/shearwarp/factor.h"
#include "renderer/shearwarp/shearwarp.h"

namespace ivie {
namespace {

// A fluorescence-like test field: a few Gaussian spots of different sizes on a dim background.
std::shared_ptr<const Field> spots(Dims dims, Spacing spacing, SampleType type = SampleType::uint8) {
  Field f = make_field(dims, spacing, type);
  const double peak = type == SampleType::uint8 ? 250.0 : 60000.0;
  const double blobs[4][4] = {{0.3, 0.4, 0.5, 0.18}, {0.7, 0.6, 0.4, 0.12}, {0.5, 0.25, 0.7, 0.1},
                              {0.45, 0.7, 0.3, 0.08}};
  for (std::int64_t k = 0; k < dims[2]; ++k)
    for (std::int64_t j = 0; j < dims[1]; ++j)
      for (std::int64_t i = 0; i < dims[0]; ++i) {
        const double p[3] = {static_cast<double>(i) / static_cast<double>(std::max<std::int64_t>(dims[0] - 1, 1)),
                             static_cast<double>(j) / static_cast<double>(std::max<std::int64_t>(dims[1] - 1, 1)),
                             static_cast<double>(k) / static_cast<double>(std::max<std::int64_t>(dims[2] - 1, 1))};
        double v = 0.04 * peak;
        for (const auto& b : blobs) {
          const double d2 = (p[0] - b[0]) * (p[0] - b[0]) + (p[1] - b[1]) * (p[1] - b[1]) + (p[2] - b[2]) * (p[2] - b[2]);
          v += peak * 0.9 * std::exp(-d2 / (2 * b[3] * b[3]));
        }
        v = std::min(v, peak);
        const auto idx = static_cast<std::size_t>((k * dims[1] + j) * dims[0] + i);
        if (type == SampleType::uint8) f.samples_mut<std::uint8_t>()[idx] = static_cast<std::uint8_t>(v);
        else if (type == SampleType::uint16) f.samples_mut<std::uint16_t>()[idx] = static_cast<std::uint16_t>(v);
        else f.samples_mut<float>()[idx] = static_cast<float>(v);
      }
  finish_field(f);
  return std::make_shared<const Field>(std::move(f));
}

RenderParams params_for(const Field& f, double az, double el, Projection proj, int size = 96) {
  RenderParams p;
  p.camera = orbit_camera(f.box(), az, el, 1.0, proj);
  p.width = p.height = size;
  const double top = f.range[1];
  p.colormap.points = {{0.1 * top, 0, 0, 0, 0}, {0.5 * top, 1.0, 0.6, 0.2, 0.15}, {top, 0.3, 0.8, 1.0, 0.5}};
  return p;
}

// Writes the pair when IVIE_TEST_OUT names a folder, to look at a failure.
void maybe_write(const std::string& name, const Image& a, const Image& b) {
  const char* dir = std::getenv("IVIE_TEST_OUT");
  if (!dir) return;
  std::filesystem::create_directories(dir);
  imageio::write_image(std::string(dir) + "/" + name + "_shearwarp.png", a);
  imageio::write_image(std::string(dir) + "/" + name + "_reference.png", b);
}

double psnr_vs_reference(const std::string& name, const RenderInput& in, const RenderParams& p,
                         ShearWarpOptions opt = {}) {
  ShearWarpRenderer sw(opt);
  ReferenceRenderer ref;
  const Image a = sw.render(in, p).image, b = ref.render(in, p).image;
  maybe_write(name, a, b);
  const double db = metrics::psnr(a, b);
  std::printf("%s: PSNR %.2f dB, max error %d\n", name.c_str(), db, metrics::max_abs_error(a, b));
  return db;
}

TEST(ShearWarp, ConstantSlabMatchesAnalyticOpacity) {
  // A constant field seen along z: every ray through the slab has optical depth L / unit, so
  // A = 1 - (1 - a)^(L / unit) exactly (the trapezoid rule is exact on a constant).
  Field f = make_field({16, 16, 11}, {1, 1, 0.5}, SampleType::uint8);
  for (auto& s : f.samples_mut<std::uint8_t>()) s = 100;
  finish_field(f);
  auto field = std::make_shared<const Field>(std::move(f));
  RenderParams p;
  p.width = p.height = 64;
  p.camera.projection = Projection::orthographic;
  p.camera.center = field->box().center();
  p.camera.eye = p.camera.center + glm::dvec3(0, 0, 50);
  p.camera.parallel_scale = 4;  // the image sees only the slab's interior
  const double a = 0.1;
  p.colormap.points = {{0, 1, 1, 1, a}, {255, 1, 1, 1, a}};
  ShearWarpRenderer sw;
  const Image img = sw.render({field, nullptr}, p).image;
  const double length = (11 - 1) * 0.5 / 0.5;  // in units (the smallest spacing, 0.5)
  const double expect = 255.0 * (1.0 - std::pow(1.0 - a, length));
  for (int y = 0; y < 64; y += 7)
    for (int x = 0; x < 64; x += 7)
      EXPECT_NEAR(img.pixel(x, y)[0], expect, 0.51) << x << "," << y;  // 8-bit rounding only
}

TEST(ShearWarp, MatchesReferenceOrthographic) {
  auto field = spots({48, 40, 32}, {1, 1, 1});
  for (double az : {0.0, 30.0, 45.0, 120.0}) {
    const RenderParams p = params_for(*field, az, az == 0 ? 0 : 20, Projection::orthographic);
    // Shear-warp samples once per slice (the reference 4 times per unit) and interpolates twice
    // (bilinear in the slice, bilinear in the warp): on this smooth field that costs a few 8-bit
    // steps RMS, so 30 dB (RMSE 8) leaves room; a wrong shear or opacity correction gives < 20 dB.
    EXPECT_GT(psnr_vs_reference("ortho_az" + std::to_string(int(az)), {field, nullptr}, p), 30.0) << az;
  }
}

TEST(ShearWarp, MatchesReferencePerspective) {
  auto field = spots({48, 40, 32}, {1, 1, 1});
  for (double az : {0.0, 30.0, 45.0, 200.0}) {
    const RenderParams p = params_for(*field, az, 25, Projection::perspective);
    // Same bound as orthographic: the per-plane scale keeps the sampling the same order.
    EXPECT_GT(psnr_vs_reference("persp_az" + std::to_string(int(az)), {field, nullptr}, p), 30.0) << az;
  }
}

}  // namespace
}  // namespace ivie
