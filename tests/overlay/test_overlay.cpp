// The burned-in scale bar has the length its label says (measured through the camera's rays,
// not the overlay's formula), the triad's arrows point where the camera projects the world axes,
// the box outline lands on the box's projected edges; the font's glyphs. Writes PNGs to
// $TMPDIR/ivie_overlay to look at. Depends on: renderer/overlay, renderer/imageio, GoogleTest.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <glm/gtc/matrix_transform.hpp>
#include <numbers>

#include "renderer/imageio/imageio.h"
#include "renderer/overlay/font.h"
#include "renderer/overlay/overlay.h"

using namespace ivie;

namespace {

void save(const Image& image, const std::string& name) {
  const auto dir = std::filesystem::temp_directory_path() / "ivie_overlay";
  std::filesystem::create_directories(dir);
  imageio::write_image((dir / (name + ".png")).string(), image);
}

bool is(const Image& im, int x, int y, int r, int g, int b) {
  const std::uint8_t* p = im.pixel(x, y);
  return p[0] == r && p[1] == g && p[2] == b;
}

// The longest horizontal run of pure white pixels in the image: the bar (the label's strokes
// are at most 5 font pixels long).
int longest_white_run(const Image& im) {
  int best = 0;
  for (int y = 0; y < im.height; ++y)
    for (int x = 0, run = 0; x < im.width; ++x) {
      run = is(im, x, y, 255, 255, 255) ? run + 1 : 0;
      best = std::max(best, run);
    }
  return best;
}

// World distance per pixel where the camera's rays cross the plane through `at` facing the
// camera: two rays 100 pixels apart on the image's middle row.
double measured_world_per_pixel(const Camera& c, int w, int h, glm::dvec3 at) {
  const CameraRays rays(c, w, h);
  const glm::dvec3 n = rays.forward();
  auto hit = [&](double x) {
    const Ray r = rays.ray(x, h / 2.0);
    return r.origin + r.dir * (glm::dot(at - r.origin, n) / glm::dot(r.dir, n));
  };
  return glm::length(hit(w / 2.0 + 50) - hit(w / 2.0 - 50)) / 100.0;
}

const Box kBox{{0, 0, 0}, {40, 30, 20}};

// An opaque black frame, as renderers return over the default background.
Image black(int w, int h) {
  Image im(w, h);
  for (std::size_t i = 3; i < im.rgba.size(); i += 4) im.rgba[i] = 255;
  return im;
}

}  // namespace

TEST(Overlay, LengthLabelsAreRoundNumbersWithTheUnit) {
  EXPECT_EQ(overlay::length_label(20, "µm"), "20 µm");
  EXPECT_EQ(overlay::length_label(0.5, "µm"), "0.5 µm");
  EXPECT_EQ(overlay::length_label(0.02, "mm"), "0.02 mm");
  EXPECT_EQ(overlay::length_label(1000, ""), "1000");
}

TEST(Overlay, OrthographicScaleBarHasItsLengthInPixels) {
  Camera c;
  c.projection = Projection::orthographic;
  c.center = kBox.center();
  c.eye = c.center + glm::dvec3(0, 0, 100);
  c.parallel_scale = 50;  // 100 world units over 200 rows: 0.5 per pixel
  const int w = 200, h = 200;
  const double wpp = measured_world_per_pixel(c, w, h, c.center);
  ASSERT_NEAR(wpp, 0.5, 1e-12);
  // A quarter of the width is 25 units: the largest 1-2-5 length below is 20, i.e. 40 pixels.
  const auto bar = overlay::scale_bar(c, w, h, kBox, "µm");
  EXPECT_EQ(bar.length, 20);
  EXPECT_EQ(bar.label, "20 µm");
  Image im = black(w, h);
  overlay::draw(im, c, kBox, "µm", {.scale_bar = true});
  save(im, "scale_bar_ortho");
  EXPECT_EQ(longest_white_run(im), static_cast<int>(std::lround(20 / wpp)));
}

TEST(Overlay, PerspectiveScaleBarIsMeasuredAtTheBoxCentre) {
  const Camera c = orbit_camera(kBox, 30, 20, 1.3);
  const int w = 320, h = 240;
  const double wpp = measured_world_per_pixel(c, w, h, kBox.center());
  // The largest 1-2-5 length at most a quarter of the width, computed here from the rays.
  const double longest = 0.25 * w * wpp;
  double expect = 0;
  for (double p = 1e-6; p < 1e6; p *= 10)
    for (double m : {1.0, 2.0, 5.0})
      if (m * p <= longest) expect = m * p;
  const auto bar = overlay::scale_bar(c, w, h, kBox, "µm");
  EXPECT_NEAR(bar.length, expect, 1e-9 * expect);
  Image im = black(w, h);
  overlay::draw(im, c, kBox, "µm", {.scale_bar = true, .axes = true, .box = true});
  save(im, "all_perspective");
  // The bar's pixels: its length over the measured size of a pixel, to the pixel.
  EXPECT_EQ(longest_white_run(im), static_cast<int>(std::lround(expect / wpp)));
}

TEST(Overlay, TriadArrowsPointWhereTheCameraProjectsTheAxes) {
  for (const auto& [az, el] : {std::pair{30.0, 20.0}, {-120.0, 45.0}, {200.0, -30.0}}) {
    const Camera c = orbit_camera(kBox, az, el, 1.0);
    const int w = 256, h = 256;
    Image im = black(w, h);
    overlay::draw(im, c, kBox, "µm", {.axes = true});
    save(im, "axes_" + std::to_string(static_cast<int>(az)));
    const auto origin = overlay::layout(w, h).triad_origin;
    // The world axes in the camera's frame by GLM's lookAt (independent of the overlay's code);
    // the image's y grows downwards.
    const glm::dmat4 view = glm::lookAt(c.eye, c.center, c.up);
    for (int a = 0; a < 3; ++a) {
      glm::dvec4 e(0.0);
      e[a] = 1;
      const glm::dvec4 v = view * e;
      const glm::dvec2 expect(v.x, -v.y);
      if (glm::length(expect) < 0.3) continue;  // nearly end-on: too short to measure a direction
      glm::dvec2 sum(0.0);
      int n = 0;
      const auto* rgb = overlay::kAxisColors[a];
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x)
          if (is(im, x, y, rgb[0], rgb[1], rgb[2])) sum += glm::dvec2(x + 0.5, y + 0.5), ++n;
      ASSERT_GT(n, 20) << "axis " << a;
      const glm::dvec2 got = sum / double(n) - origin;
      // The centroid of the arrow, head and label lies on the arrow's line: within 8 degrees
      // (the head and the label's glyph shift it sideways by a few pixels over ~25).
      const double angle =
          std::acos(std::clamp(glm::dot(glm::normalize(got), glm::normalize(expect)), -1.0, 1.0));
      EXPECT_LT(angle * 180 / std::numbers::pi, 8.0)
          << "axis " << a << " az " << az << " el " << el;
    }
  }
}

TEST(Overlay, BoxOutlineLandsOnTheProjectedEdges) {
  Camera c;
  c.projection = Projection::orthographic;
  c.center = kBox.center();
  c.eye = c.center + glm::dvec3(0, 0, 100);
  c.parallel_scale = 25;  // 50 units over 100 rows: the 40 x 30 box is 80 x 60 pixels, centred
  Image im = black(100, 100);
  overlay::draw(im, c, kBox, "", {.box = true});
  save(im, "box");
  // Left edge at x = 10, top edge (world y = 30) at y = 20: on the border between two pixels,
  // so one of them is lit (60% of 220 over black); the inside stays black.
  EXPECT_GT(std::max(im.pixel(9, 50)[0], im.pixel(10, 50)[0]), 100);
  EXPECT_GT(std::max(im.pixel(50, 19)[0], im.pixel(50, 20)[0]), 100);
  EXPECT_GT(std::max(im.pixel(89, 50)[0], im.pixel(90, 50)[0]), 100);
  EXPECT_EQ(im.pixel(50, 50)[0], 0);
  EXPECT_EQ(im.pixel(30, 40)[0], 0);
}

TEST(Overlay, FontHasTheGlyphsLabelsUse) {
  const auto missing = overlay::glyph(U'\u2603');
  for (char32_t c : std::u32string(U"0123456789.-abcdefghijklmnopqrstuvwxyz\u00B5\u03BC"))
    EXPECT_NE(overlay::glyph(c), missing) << static_cast<int>(c);
  EXPECT_EQ(overlay::decode_utf8("5 µm"), std::u32string(U"5 \u00B5m"));
  EXPECT_EQ(overlay::text_width("5 µm", 2), (4 * 6 - 1) * 2);
  Image im = black(40, 12);
  overlay::draw_text(im, 1, 2, "1", {255, 255, 255}, 1);
  // '1''s stem is the glyph's middle column: x = 1 + 2 at rows 2..8.
  for (int y = 2; y < 9; ++y) EXPECT_TRUE(is(im, 3, y, 255, 255, 255)) << y;
  EXPECT_TRUE(is(im, 0, 0, 0, 0, 0));
}
