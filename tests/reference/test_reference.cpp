// Tests of the reference ray caster against analytic results (Beer-Lambert, linear ramps) and an
// independent 1-D emission-absorption integrator along rays that follow voxel columns.
// Depends on: renderer/reference, GoogleTest.
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

#include "renderer/reference/reference.h"
#include "renderer/volume/synthetic.h"

using namespace ivie;

namespace {

// Linear outputs are stored as float: 1e-6 is ~10 float ulps at 1, yet a thousand times smaller
// than any sampling or geometry mistake (those move pixels by 1e-3 or more).
constexpr double kFloatTol = 1e-6;

// An orthographic camera looking along `dir` at the box centre.
Camera ortho(const Box& b, glm::dvec3 dir, glm::dvec3 up, double parallel_scale) {
  Camera c;
  c.center = b.center();
  c.eye = c.center - glm::normalize(dir) * (4.0 * b.radius() + 1.0);
  c.up = up;
  c.projection = Projection::orthographic;
  c.parallel_scale = parallel_scale;
  return c;
}

RenderParams params_for(const Camera& cam, int w, int h, ColorMap map) {
  RenderParams p;
  p.camera = cam;
  p.width = w;
  p.height = h;
  p.colormap = std::move(map);
  return p;
}

ColorMap constant_map(glm::dvec4 c) { return ColorMap{{{0, c.r, c.g, c.b, c.a}}}; }

// A colour map with varied colour and opacity, so classification errors show.
ColorMap varied_map(double lo, double hi) {
  const double m = 0.5 * (lo + hi);
  return ColorMap{{{lo, 0.1, 0.2, 0.9, 0.0}, {m, 0.9, 0.3, 0.1, 0.15}, {hi, 1.0, 1.0, 0.6, 0.4}}};
}

// Independent 1-D emission-absorption along a ray of length `len`: midpoint samples at spacing
// dt (the last step cut at the exit), opacity `rgba(s).a` per unit distance, front to back.
glm::dvec3 composite_1d(const std::function<glm::dvec4(double)>& rgba, double len, double dt,
                        double unit, glm::dvec3 bg) {
  glm::dvec3 color(0.0);
  double transmit = 1.0;
  for (double s0 = 0; s0 < len; s0 += dt) {
    const double s1 = std::min(s0 + dt, len);
    const glm::dvec4 c = rgba(0.5 * (s0 + s1));
    const double a = 1.0 - std::pow(1.0 - c.a, (s1 - s0) / unit);
    color += transmit * a * glm::dvec3(c);
    transmit *= 1.0 - a;
  }
  return color + transmit * bg;
}

// Piecewise-linear interpolation of samples at spacing h: what trilinear is along a grid line.
double lerp_samples(const std::vector<double>& v, double h, double z) {
  const double x = std::clamp(z / h, 0.0, static_cast<double>(v.size() - 1));
  const auto i = std::min(static_cast<std::size_t>(x), v.size() - 2);
  return v[i] + (x - static_cast<double>(i)) * (v[i + 1] - v[i]);
}

glm::dvec3 rgb(const ImageF& im, int x, int y) {
  const float* p = im.pixel(x, y);
  return {p[0], p[1], p[2]};
}

double max_diff(glm::dvec3 a, glm::dvec3 b) {
  const glm::dvec3 d = glm::abs(a - b);
  return std::max({d.x, d.y, d.z});
}

}  // namespace

// A constant density seen face-on: every covered pixel is c * (1 - (1-a)^(L/unit)) over the
// background, every other pixel the background, whatever the step.
TEST(Reference, ConstantDensityIsBeerLambert) {
  const Spacing sp{1.0, 1.0, 2.0};
  const auto f = sampled_field({17, 17, 9}, sp, SampleType::uint8, [](const glm::dvec3&) { return 50; });
  const glm::dvec4 c(1.0, 0.5, 0.25, 0.05);
  const glm::dvec3 bg(0.1, 0.2, 0.3);
  const double depth = 16.0;  // (9 - 1) * 2, unit 1
  const Box box = f->box();
  for (double step : {0.25, 0.1, 0.37}) {
    RenderParams p = params_for(ortho(box, {0, 0, -1}, {0, 1, 0}, 12.0), 24, 24, constant_map(c));
    p.background = bg;
    p.step = step;
    const ImageF im = ReferenceRenderer().render_linear({f, nullptr}, p).linear;
    const glm::dvec3 inside = glm::dvec3(c) * (1 - std::pow(1 - c.a, depth)) + std::pow(1 - c.a, depth) * bg;
    int covered = 0;
    for (int y = 0; y < 24; ++y)
      for (int x = 0; x < 24; ++x) {
        const double wx = 8 + (x + 0.5) - 12, wy = 8 - ((y + 0.5) - 12);
        const bool in = wx > 0 && wx < 16 && wy > 0 && wy < 16;
        covered += in;
        ASSERT_LT(max_diff(rgb(im, x, y), in ? inside : bg), kFloatTol) << x << "," << y << " step " << step;
      }
    EXPECT_EQ(covered, 16 * 16);
  }
}

// Along the cube's diagonal the centre ray crosses side * sqrt(3).
TEST(Reference, ConstantDensityAlongTheDiagonal) {
  const auto f = sampled_field({11, 11, 11}, {1, 1, 1}, SampleType::uint8, [](const glm::dvec3&) { return 1; });
  const glm::dvec4 c(0.8, 0.9, 1.0, 0.03);
  RenderParams p = params_for(ortho(f->box(), {-1, -1, -1}, {0, 1, 0}, 10.0), 33, 33, constant_map(c));
  const ImageF im = ReferenceRenderer().render_linear({f, nullptr}, p).linear;
  const double len = 10.0 * std::sqrt(3.0);
  EXPECT_LT(max_diff(rgb(im, 16, 16), glm::dvec3(c) * (1 - std::pow(1 - c.a, len))), kFloatTol);
}

// Rays along voxel columns see the piecewise-linear profile of the column: the 3-D caster must
// equal the 1-D integrator at the same step, and converge to the fine integral at second order.
TEST(Reference, ColumnsMatchTheOneDimensionalIntegral) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(0.0, 100.0);
  const Dims dims{9, 9, 12};
  const Spacing sp{1.0, 1.0, 0.5};  // unit 0.5: the step is in units of the smallest spacing
  std::vector<double> values(9 * 9 * 12);
  for (double& v : values) v = u(rng);
  const auto f = sampled_field(dims, sp, SampleType::float32, [&](const glm::dvec3& x) {
    const auto i = std::lround(x.x), j = std::lround(x.y), k = std::lround(x.z / 0.5);
    return values[static_cast<std::size_t>((k * 9 + j) * 9 + i)];
  });
  const ColorMap map = varied_map(0, 100);
  const glm::dvec3 bg(0.05, 0.0, 0.1);
  const double depth = 11 * 0.5, unit = 0.5;
  // 9 pixels over parallel scale 4.5: pixel centres land on the columns x, y = 0..8.
  const Camera cam = ortho(f->box(), {0, 0, -1}, {0, 1, 0}, 4.5);
  auto profile = [&](int i, int j) {
    std::vector<double> col(12);
    for (int k = 0; k < 12; ++k) col[static_cast<std::size_t>(k)] = values[static_cast<std::size_t>((k * 9 + j) * 9 + i)];
    // The ray enters at the top (z = depth) and runs down.
    return [col, depth, &map](double s) { return map.at(lerp_samples(col, 0.5, depth - s)); };
  };
  std::vector<double> errors;
  for (double step : {1.0, 0.5, 0.25}) {
    RenderParams p = params_for(cam, 9, 9, map);
    p.background = bg;
    p.step = step;
    const ImageF im = ReferenceRenderer().render_linear({f, nullptr}, p).linear;
    double worst = 0;
    for (int y = 0; y < 9; ++y)
      for (int x = 0; x < 9; ++x) {
        const auto rgba = profile(x, 8 - y);
        ASSERT_LT(max_diff(rgb(im, x, y), composite_1d(rgba, depth, step * unit, unit, bg)), kFloatTol);
        worst = std::max(worst, max_diff(rgb(im, x, y), composite_1d(rgba, depth, unit / 512, unit, bg)));
      }
    errors.push_back(worst);
  }
  // Midpoint sampling is second order: halving the step divides the error by about 4 (3 leaves
  // room for the kinks of the piecewise-linear profile).
  EXPECT_GT(errors[0], 1e-4);  // the coarse step must be measurably wrong, or the test says nothing
  EXPECT_LT(errors[1], errors[0] / 3);
  EXPECT_LT(errors[2], errors[1] / 3);
}

// MIP of a ramp v = x seen along y is the ramp itself, blended over the background by its alpha.
TEST(Reference, MipOfARampIsTheRamp) {
  const auto f = sampled_field({21, 7, 5}, {1, 1, 1}, SampleType::float32, [](const glm::dvec3& x) { return x.x; });
  const ColorMap map{{{0, 0, 0, 0, 0}, {20, 1, 1, 1, 1}}};
  RenderParams p = params_for(ortho(f->box(), {0, -1, 0}, {0, 0, 1}, 10.0), 40, 40, map);
  p.mode = Mode::mip;
  p.background = {0.2, 0.2, 0.2};
  const ImageF im = ReferenceRenderer().render_linear({f, nullptr}, p).linear;
  for (int x = 0; x < 40; ++x) {
    const double wx = 10 - ((x + 0.5) / 40 * 20 - 10);  // image right is world -x here
    const double t = wx / 20;
    ASSERT_LT(max_diff(rgb(im, x, 20), glm::dvec3(t * t + (1 - t) * 0.2)), kFloatTol) << x;
  }
}

// iso and boundary modes against the 1-D integrator along a ramp v = x seen along -x.
TEST(Reference, IsoAndBoundaryMatchTheOneDimensionalIntegral) {
  const auto f = sampled_field({25, 5, 5}, {1, 1, 1}, SampleType::float32, [](const glm::dvec3& x) { return x.x; });
  const auto g = sampled_field({25, 5, 5}, {1, 1, 1}, SampleType::float32,
                               [](const glm::dvec3& x) { return 0.3 * x.x; });
  const ColorMap map = varied_map(0, 24);
  const Camera cam = ortho(f->box(), {-1, 0, 0}, {0, 1, 0}, 2.0);
  RenderParams p = params_for(cam, 3, 3, map);
  p.mode = Mode::iso;
  p.iso.values = {5, 11};
  p.iso.width = 1.5;
  const double step = 0.25;
  const glm::dvec3 iso = rgb(ReferenceRenderer().render_linear({f, nullptr}, p).linear, 1, 1);
  const glm::dvec3 iso_1d = composite_1d(
      [&](double s) {
        const double v = 24 - s;
        glm::dvec4 c = map.at(v);
        c.a *= std::max({0.0, 1 - std::abs(v - 5) / 1.5, 1 - std::abs(v - 11) / 1.5});
        return c;
      },
      24, step, 1.0, glm::dvec3(0));
  EXPECT_LT(max_diff(iso, iso_1d), kFloatTol);
  EXPECT_GT(iso.r + iso.g + iso.b, 0.01);

  p.mode = Mode::boundary;
  p.boundary.threshold = 1.0;
  p.boundary.scale = 0;  // default: max gradient (7.2) - threshold
  const glm::dvec3 bnd = rgb(ReferenceRenderer().render_linear({f, g}, p).linear, 1, 1);
  const glm::dvec3 bnd_1d = composite_1d(
      [&](double s) {
        glm::dvec4 c = map.at(24 - s);
        c.a *= std::clamp((0.3 * (24 - s) - 1.0) / 6.2, 0.0, 1.0);
        return c;
      },
      24, step, 1.0, glm::dvec3(0));
  EXPECT_LT(max_diff(bnd, bnd_1d), kFloatTol);
  EXPECT_GT(bnd.r + bnd.g + bnd.b, 0.01);
}

// A dimension of 1 is a slab one unit thick centred on its plane; a dimension of 2 is an
// ordinary box one spacing thick.
TEST(Reference, ThinVolumes) {
  const glm::dvec4 c(1.0, 0.5, 0.25, 0.3);
  // unit 0.5: the single z plane is a slab 0.5 thick, i.e. one unit: opacity exactly a.
  const auto one = sampled_field({5, 5, 1}, {0.5, 0.5, 3.0}, SampleType::uint8, [](const glm::dvec3&) { return 9; });
  EXPECT_DOUBLE_EQ(render_box(*one).hi.z - render_box(*one).lo.z, 0.5);
  const ImageF face = ReferenceRenderer()
                          .render_linear({one, nullptr}, params_for(ortho(render_box(*one), {0, 0, -1}, {0, 1, 0}, 1.0),
                                                                    4, 4, constant_map(c)))
                          .linear;
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 4; ++x) ASSERT_LT(max_diff(rgb(face, x, y), glm::dvec3(c) * c.a), kFloatTol);
  // Edge-on along x the slab is 2 wide (4 units) and 0.5 high: rows inside see 1 - (1-a)^4.
  const ImageF edge = ReferenceRenderer()
                          .render_linear({one, nullptr}, params_for(ortho(render_box(*one), {-1, 0, 0}, {0, 0, 1}, 1.0),
                                                                    8, 8, constant_map(c)))
                          .linear;
  int rows_hit = 0;
  for (int y = 0; y < 8; ++y) {
    const double wz = 1.0 - (y + 0.5) / 4.0;  // world z of the row; the slab is |z| < 0.25
    const glm::dvec3 want = std::abs(wz) < 0.25 ? glm::dvec3(c) * (1 - std::pow(1 - c.a, 4)) : glm::dvec3(0);
    rows_hit += std::abs(wz) < 0.25;
    ASSERT_LT(max_diff(rgb(edge, 3, y), want), kFloatTol) << y;
  }
  EXPECT_EQ(rows_hit, 2);

  const auto two = sampled_field({5, 5, 2}, {1, 1, 1}, SampleType::uint8, [](const glm::dvec3&) { return 9; });
  const ImageF im2 = ReferenceRenderer()
                         .render_linear({two, nullptr}, params_for(ortho(two->box(), {0, 0, -1}, {0, 1, 0}, 1.0), 4,
                                                                   4, constant_map(c)))
                         .linear;
  EXPECT_LT(max_diff(rgb(im2, 2, 2), glm::dvec3(c) * c.a), kFloatTol);
}

// A perspective camera inside a constant cube: each ray runs from the eye to the nearest face.
TEST(Reference, CameraInsideTheVolume) {
  const auto f = sampled_field({33, 33, 33}, {1, 1, 1}, SampleType::uint8, [](const glm::dvec3&) { return 1; });
  const glm::dvec4 c(1.0, 1.0, 1.0, 0.02);
  Camera cam;
  cam.eye = {16, 16, 16};
  cam.center = {16, 16, 0};
  cam.up = {0, 1, 0};
  cam.fov_y_deg = 100;
  const RenderParams p = params_for(cam, 31, 31, constant_map(c));
  const ImageF im = ReferenceRenderer().render_linear({f, nullptr}, p).linear;
  const CameraRays rays(cam, 31, 31);
  for (int y = 0; y < 31; ++y)
    for (int x = 0; x < 31; ++x) {
      const glm::dvec3 d = rays.ray(x, y).dir;
      const double len = std::min({16 / std::abs(d.x), 16 / std::abs(d.y), 16 / std::abs(d.z)});
      ASSERT_LT(max_diff(rgb(im, x, y), glm::dvec3(1 - std::pow(1 - c.a, len))), kFloatTol) << x << "," << y;
    }
}

// Tiny zoom: the volume covers a pixel or so and every ray that misses is the exact background;
// huge zoom: the image is the centre ray's colour everywhere.
TEST(Reference, TinyAndHugeZoom) {
  const auto f = gaussian_blob({16, 16, 16}, {1, 1, 1}, SampleType::float32, 4.0, 100.0);
  const ColorMap map = varied_map(0, 100);
  const glm::dvec3 bg(0.3, 0.1, 0.2);
  const Box box = f->box();
  RenderParams far = params_for(orbit_camera(box, 30, 20, 1e-3, Projection::orthographic), 101, 101, map);
  far.background = bg;
  const ImageF im = ReferenceRenderer().render_linear({f, nullptr}, far).linear;
  const double pixel = 2 * far.camera.parallel_scale / 101;  // world size of a pixel
  int hit = 0;
  for (int y = 0; y < 101; ++y)
    for (int x = 0; x < 101; ++x) {
      const double off = pixel * std::hypot(x - 50, y - 50);
      const bool is_bg = max_diff(rgb(im, x, y), bg) < kFloatTol;
      if (off > box.radius() + pixel) {
        ASSERT_TRUE(is_bg) << x << "," << y;
      }
      hit += !is_bg;
    }
  EXPECT_GE(hit, 1);

  const RenderParams near = params_for(orbit_camera(box, 30, 20, 1e4), 16, 16, map);
  const ImageF zoomed = ReferenceRenderer().render_linear({f, nullptr}, near).linear;
  // The 16 pixels span 2 * d * tan(0.0015 deg) = 0.001 world units at the centre: over that the
  // blob (sigma 4) changes by far less than 1e-4.
  for (int y = 0; y < 16; ++y)
    for (int x = 0; x < 16; ++x) ASSERT_LT(max_diff(rgb(zoomed, x, y), rgb(zoomed, 8, 8)), 1e-4);
  EXPECT_GT(max_diff(rgb(zoomed, 8, 8), glm::dvec3(0)), 0.05);
}

// Full-range 16-bit noise in every mode: every value finite and in [0, 1]; the thread count does
// not change a single bit; the 8-bit image is round(clamp(x) * 255) of the linear one.
TEST(Reference, FullRangeSixteenBitIsFiniteAndDeterministic) {
  std::mt19937 rng(3);
  std::vector<double> noise(13 * 11 * 9);
  for (double& v : noise) v = (rng() & 1) ? 65535.0 : static_cast<double>(rng() % 65536);
  const auto f = sampled_field({13, 11, 9}, {0.7, 0.7, 1.3}, SampleType::uint16,
                               [&](const glm::dvec3& x) {
                                 const auto i = std::lround(x.x / 0.7), j = std::lround(x.y / 0.7),
                                            k = std::lround(x.z / 1.3);
                                 return noise[static_cast<std::size_t>((k * 11 + j) * 13 + i)];
                               });
  EXPECT_EQ(f->range[1], 65535.0);
  for (Mode mode : {Mode::composite, Mode::mip, Mode::iso, Mode::boundary}) {
    RenderParams p = params_for(orbit_camera(f->box(), 45, 45, 1.3), 23, 17, varied_map(0, 65535));
    p.mode = mode;
    p.iso.values = {30000};
    const RenderInput in{f, f};
    const ReferenceImage one = ReferenceRenderer(1).render_linear(in, p);
    const ReferenceImage three = ReferenceRenderer(3).render_linear(in, p);
    EXPECT_EQ(one.linear.rgba, three.linear.rgba) << to_string(mode);
    for (float v : one.linear.rgba) ASSERT_TRUE(std::isfinite(v) && v >= 0 && v <= 1) << to_string(mode);
    const RenderResult r = ReferenceRenderer().render(in, p);
    EXPECT_EQ(r.image, to_image8(one.linear));
    EXPECT_EQ(r.slices, one.samples_longest);
    EXPECT_GT(r.slices, 0);
  }
}
