// What the rendering-method tests share: the analytic constant slab and the comparison of a
// method's image with the reference renderer's. Depends on: renderer/{reference,metrics,imageio},
// renderer/volume.
#pragma once
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>

#include "renderer/imageio/imageio.h"
#include "renderer/metrics/metrics.h"
#include "renderer/reference/reference.h"
#include "renderer/volume/volume.h"

namespace ivie::test {

// A constant uint8 slab (16x16x11 voxels of 100, spacing 1x1x0.5: 10 unit distances thick) seen
// down -z orthographically, the image showing only its interior, opacity `a` per unit: every
// ray's optical depth is exact, so its 8-bit red channel is `expected` = 255·(1 − (1 − a)^10).
struct ConstantSlab {
  std::shared_ptr<const Field> field;
  RenderParams params;
  double expected = 0;
};

inline ConstantSlab constant_slab(int image_size, double a = 0.1) {
  Field f = make_field({16, 16, 11}, {1, 1, 0.5}, SampleType::uint8);
  for (auto& v : f.samples_mut<std::uint8_t>()) v = 100;
  finish_field(f);
  ConstantSlab s;
  s.field = std::make_shared<const Field>(std::move(f));
  RenderParams& p = s.params;
  p.width = p.height = image_size;
  p.camera.projection = Projection::orthographic;
  p.camera.center = s.field->box().center();
  p.camera.eye = p.camera.center + glm::dvec3(0, 0, 50);
  p.camera.parallel_scale = 4;  // inside the 15x15 face
  p.colormap.points = {{0, 1, 1, 1, a}, {255, 1, 1, 1, a}};
  s.expected = 255.0 * (1.0 - std::pow(1.0 - a, 10.0));
  return s;
}

// Writes a method's image, the reference's and their difference when IVIE_TEST_OUT names a
// folder, to look at a failure.
inline void maybe_write(const std::string& name, const std::string& method, const Image& a,
                        const Image& reference) {
  const char* dir = std::getenv("IVIE_TEST_OUT");
  if (!dir) return;
  std::filesystem::create_directories(dir);
  const std::string base = std::string(dir) + "/" + name;
  imageio::write_image(base + "_" + method + ".png", a);
  imageio::write_image(base + "_reference.png", reference);
  imageio::write_image(base + "_diff.png", metrics::difference_image(a, reference, 4.0));
}

// Renders `method` and the reference on the same input and returns the PSNR of the pair, printed
// with the max error (maybe_write()s the pair).
inline double psnr_vs_reference(Renderer& method, const std::string& name, const RenderInput& in,
                                const RenderParams& p) {
  const Image a = method.render(in, p).image, b = ReferenceRenderer().render(in, p).image;
  maybe_write(name, method.method(), a, b);
  const double db = metrics::psnr(a, b);
  std::printf("%s: PSNR %.2f dB, max error %d\n", name.c_str(), db, metrics::max_abs_error(a, b));
  return db;
}

// A GL frame big enough for several pieces (gl::draw_in_pieces) polls p.cancelled between them
// and draws the same image as in one piece (the blend order is kept); one whose `cancelled`
// answers true stops at its first poll; and the next frame after a stopped one is whole.
inline void expect_stops_between_pieces(Renderer& method, const RenderInput& in, RenderParams p) {
  p.cancelled = {};
  const Image whole = method.render(in, p).image;
  int polls = 0;
  p.cancelled = [&] { return ++polls, false; };
  const Image pieces = method.render(in, p).image;
  ASSERT_GE(polls, 1) << "the frame was drawn in one piece: make it bigger";
  EXPECT_EQ(metrics::max_abs_error(pieces, whole), 0) << "pieces draw what one draw does";
  int asked = 0;
  p.cancelled = [&] { return ++asked, true; };
  const RenderResult stopped = method.render(in, p);
  EXPECT_EQ(asked, 1) << "it went on after the frame was cancelled";
  EXPECT_EQ(stopped.image.width, p.width);
  EXPECT_EQ(stopped.image.height, p.height);
  p.cancelled = {};
  EXPECT_EQ(metrics::max_abs_error(method.render(in, p).image, whole), 0)
      << "a frame after a stopped one is whole";
  std::printf("%s: %d pieces\n", method.method().c_str(), polls + 1);
}

}  // namespace ivie::test
