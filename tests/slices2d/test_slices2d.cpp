// slices2d on a real GL context against analytic results: constant slabs (1 - exp(-tau L), per
// pixel in perspective, inside the volume), mip maxima, interpolated slices, 16-bit and float
// data, iso and boundary modes, the texture cache, edge cases. Depends on: renderer/slices2d,
// renderer/reference (render_box), renderer/imageio (PNGs to look at), GoogleTest.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <functional>

#include "renderer/imageio/imageio.h"
#include "renderer/methods/methods.h"
#include "renderer/reference/reference.h"
#include "renderer/slices2d/slices2d.h"
#include "renderer/volume/synthetic.h"
#include "tests/common/method_test.h"
#include "tests/common/sample_scenes.h"
#include "tests/gl/gl_test.h"

namespace ivie {
namespace {

using Value = std::function<double(std::int64_t, std::int64_t, std::int64_t)>;

std::shared_ptr<const Field> field_of(Dims d, Spacing s, SampleType t, const Value& value) {
  Field f = make_field(d, s, t);
  std::size_t at = 0;
  for (std::int64_t k = 0; k < d[2]; ++k)
    for (std::int64_t j = 0; j < d[1]; ++j)
      for (std::int64_t i = 0; i < d[0]; ++i, ++at) {
        const double v = value(i, j, k);
        if (t == SampleType::uint8)
          f.samples_mut<std::uint8_t>()[at] = static_cast<std::uint8_t>(v);
        if (t == SampleType::uint16)
          f.samples_mut<std::uint16_t>()[at] = static_cast<std::uint16_t>(v);
        if (t == SampleType::float32) f.samples_mut<float>()[at] = static_cast<float>(v);
      }
  finish_field(f);
  return std::make_shared<const Field>(std::move(f));
}

std::shared_ptr<const Field> constant(Dims d, Spacing s, SampleType t, double v) {
  return field_of(d, s, t, [v](auto, auto, auto) { return v; });
}

// A camera at `distance` from the box centre in direction `from`, looking at the centre.
Camera look_from(const Field& f, glm::dvec3 from, double distance, Projection pr,
                 glm::dvec3 up = {0, 1, 0}) {
  Camera c;
  c.center = f.box().center();
  c.eye = c.center + distance * glm::normalize(from);
  c.up = up;
  c.projection = pr;
  c.fov_y_deg = 40;
  c.parallel_scale = 0.75 * f.box().radius();
  return c;
}

// The ray's path through `box` (t >= 0) and whether both ends lie on the faces normal to `axis`
// (then a slice renderer covers it exactly; a ray leaving through a side crosses a partial slab).
double path_through(const Box& box, const Ray& r, int axis, bool& ends_on_axis_faces) {
  double t0 = 0, t1 = HUGE_VAL;
  int enter = -1, leave = -1;
  for (int a = 0; a < 3; ++a) {
    if (r.dir[a] == 0) continue;
    double ta = (box.lo[a] - r.origin[a]) / r.dir[a], tb = (box.hi[a] - r.origin[a]) / r.dir[a];
    if (ta > tb) std::swap(ta, tb);
    if (ta > t0) t0 = ta, enter = a;
    if (tb < t1) t1 = tb, leave = a;
  }
  ends_on_axis_faces = enter == axis && leave == axis;
  return std::max(t1 - t0, 0.0);
}

// The contract's composite of a constant colour c with opacity a per unit over a path of length L
// in unit distances: A = 1 - (1 - a)^L = 1 - exp(-tau L); pixel = c A + (1 - A) bg.
glm::dvec3 slab_color(glm::dvec3 c, double a, double length_units, glm::dvec3 bg) {
  const double alpha = 1.0 - std::pow(1.0 - a, length_units);
  return c * alpha + (1.0 - alpha) * bg;
}

// Tolerance for an analytic pixel: the slab's trapezoid quadrature is exact for a constant field,
// so what is left is the 8-bit rounding of both sides (<= 0.5 each way, one step in all) and float
// arithmetic (~1e-6 of full scale, far below a step).
constexpr int kAnalyticTolerance = 1;

void expect_pixel(const Image& img, int x, int y, glm::dvec3 expected, int tolerance,
                  const std::string& what) {
  const std::uint8_t* px = img.pixel(x, y);
  for (int k = 0; k < 3; ++k)
    ASSERT_NEAR(px[k], to_byte(expected[k]), tolerance)
        << what << " pixel (" << x << "," << y << ") channel " << k << " expected "
        << expected[k] * 255.0;
}

// Writes a render under /tmp/gl/ for eyes (not an assertion).
void save(const Image& img, const std::string& name) {
  std::error_code ec;
  std::filesystem::create_directories("/tmp/gl", ec);
  if (!ec) imageio::write_image("/tmp/gl/" + name + ".png", img);
}

class Slices2d : public ::testing::Test {
 protected:
  void SetUp() override {
    context_ = gl::test::try_context(gl::Backend::automatic, why_);
    if (!context_) GTEST_SKIP() << "no GL context can be made: " << why_;
    renderer_ = std::make_unique<Slices2dRenderer>(*context_);
  }
  void TearDown() override { renderer_.reset(); }

  RenderResult render(const std::shared_ptr<const Field>& f, const RenderParams& p,
                      std::shared_ptr<const Field> gradient = nullptr) {
    return renderer_->render({f, std::move(gradient)}, p);
  }

  std::string why_;
  std::optional<gl::Context> context_;
  std::unique_ptr<Slices2dRenderer> renderer_;
};

RenderParams params(const Camera& cam, int w = 96, int h = 96) {
  RenderParams p;
  p.camera = cam;
  p.width = w;
  p.height = h;
  return p;
}

// A ball of value 200 fading to 0 at radius 0.4 of the box: a shape with empty corners.
std::shared_ptr<const Field> ball(Dims d, Spacing s) {
  return field_of(d, s, SampleType::uint8, [d](auto i, auto j, auto k) {
    auto centred = [&](std::int64_t n, int a) {
      return (static_cast<double>(n) + 0.5) / static_cast<double>(d[a]) - 0.5;
    };
    const double x = centred(i, 0), y = centred(j, 1), z = centred(k, 2);
    return std::max(0.0, 200.0 * (1.0 - std::sqrt(x * x + y * y + z * z) / 0.4));
  });
}

TEST_F(Slices2d, ReportsWhatItIs) {
  EXPECT_EQ(renderer_->method(), "slices2d");
  EXPECT_EQ(renderer_->device(), context_->renderer());
}

TEST_F(Slices2d, BackgroundExactWhereRaysMissAndContentWhereTheyHit) {
  const auto f = ball({24, 20, 16}, {1, 1.2, 1.5});
  RenderParams p = params(orbit_camera(f->box(), 30, 20, 0.7), 128, 96);
  p.colormap.points = {{0, 1, 1, 1, 0}, {200, 1, 0.5, 0.2, 0.3}};
  // 0.2, 0.4, 0.6 are exactly 51, 102, 153 in 8 bits: no rounding tie to argue about.
  p.background = {0.2, 0.4, 0.6};
  for (Mode mode : {Mode::composite, Mode::mip}) {
    p.mode = mode;
    const RenderResult r = render(f, p);
    save(r.image, std::string("background_") + to_string(mode));
    const CameraRays rays(p.camera, p.width, p.height);
    Box grown = render_box(*f);
    grown.lo -= 0.02 * grown.radius(), grown.hi += 0.02 * grown.radius();
    int missed = 0, hit = 0;
    for (int y = 0; y < p.height; ++y)
      for (int x = 0; x < p.width; ++x) {
        bool unused;
        const std::uint8_t* px = r.image.pixel(x, y);
        ASSERT_EQ(px[3], 255);
        if (path_through(grown, rays.ray(x, y), 0, unused) > 0) continue;
        ++missed;
        ASSERT_EQ(px[0], 51) << x << "," << y;
        ASSERT_EQ(px[1], 102) << x << "," << y;
        ASSERT_EQ(px[2], 153) << x << "," << y;
      }
    const std::uint8_t* c = r.image.pixel(p.width / 2, p.height / 2);
    hit = c[0] != 51 || c[1] != 102 || c[2] != 153;
    EXPECT_GT(missed, p.width * p.height / 4) << "the view should leave background around the box";
    EXPECT_TRUE(hit) << "the ball's centre must show";
  }
}

TEST_F(Slices2d, RowZeroIsTheTop) {
  // Opaque only in the top half (high y): with up = +y the upper image rows show it.
  const auto f = field_of({16, 16, 16}, {1, 1, 1}, SampleType::uint8,
                          [](auto, auto j, auto) { return j >= 8 ? 200.0 : 0.0; });
  RenderParams p = params(look_from(*f, {0, 0, 1}, 60, Projection::orthographic), 32, 32);
  p.colormap.points = {{0, 1, 1, 1, 0}, {100, 1, 1, 1, 0}, {200, 1, 1, 1, 0.5}};
  const RenderResult r = render(f, p);
  EXPECT_GT(r.image.pixel(16, 8)[0], 100);
  EXPECT_EQ(r.image.pixel(16, 24)[0], 0);
}

TEST_F(Slices2d, ConstantSlabMatchesBeerLambertOrthographic) {
  // 40x40x6 voxels of spacing (1, 1, 0.8): thickness 4 along z, unit 0.8.
  const auto f = constant({40, 40, 6}, {1, 1, 0.8}, SampleType::uint8, 100);
  const glm::dvec3 c{0.9, 0.6, 0.3}, bg{0.1, 0.1, 0.2};
  const double a = 0.15;
  for (double tilt_deg : {0.0, 30.0, 40.0}) {
    const double t = tilt_deg * std::numbers::pi / 180;
    RenderParams p =
        params(look_from(*f, {std::sin(t), 0, std::cos(t)}, 100, Projection::orthographic));
    p.colormap.points = {{0, c.r, c.g, c.b, a}, {255, c.r, c.g, c.b, a}};
    p.background = bg;
    for (int slices : {0, 3, 11, 40}) {
      p.slices = slices;
      const RenderResult r = render(f, p);
      // Full quality: at least one slice per layer (more where the step along the ray spans
      // two pixels or more: slices2d::plan_slices' footprint rule).
      if (slices > 0)
        EXPECT_EQ(r.slices, slices);
      else
        EXPECT_GE(r.slices, 6);
      ASSERT_EQ(renderer_->stats().axis, 2);
      // The central ray crosses both z faces: path = thickness / cos(tilt).
      const glm::dvec3 want = slab_color(c, a, 4.0 / std::cos(t) / 0.8, bg);
      expect_pixel(r.image, 48, 48, want, kAnalyticTolerance,
                   "tilt " + std::to_string(tilt_deg) + " slices " + std::to_string(slices));
    }
  }
}

TEST_F(Slices2d, ConstantSlabMatchesBeerLambertPerPixelInPerspective) {
  // A wide thin slab seen from close by: rays fan out to ~25 degrees, each with its own path.
  const auto f = constant({64, 64, 5}, {1, 1, 1}, SampleType::uint16, 1000);
  const glm::dvec3 c{0.2, 0.8, 0.5}, bg{0, 0, 0};
  const double a = 0.3;
  Camera cam = look_from(*f, {0.2, 0.1, 1}, 40, Projection::perspective);
  cam.fov_y_deg = 50;
  RenderParams p = params(cam, 80, 80);
  p.colormap.points = {{0, c.r, c.g, c.b, a}};
  const RenderResult r = render(f, p);
  save(r.image, "slab_perspective");
  const CameraRays rays(cam, p.width, p.height);
  int checked = 0;
  for (int y = 0; y < p.height; y += 5)
    for (int x = 0; x < p.width; x += 5) {
      bool through;
      const double length = path_through(render_box(*f), rays.ray(x, y), 2, through);
      if (!through) continue;
      ++checked;
      expect_pixel(r.image, x, y, slab_color(c, a, length, bg), kAnalyticTolerance, "perspective");
    }
  EXPECT_GT(checked, 100);
}

TEST_F(Slices2d, CameraInsideAConstantVolume) {
  // The eye inside the box, looking out obliquely with a wide field of view: every ray's path
  // runs from the eye to where it leaves. Slices behind the eye must be clipped, and both runs of
  // the front-to-back order are drawn.
  const auto f = constant({20, 20, 20}, {1, 1, 1}, SampleType::uint8, 50);
  const glm::dvec3 c{1, 1, 1}, bg{0, 0, 0};
  const double a = 0.05;
  Camera cam;
  cam.eye = {9.5, 9.0, 8.0};
  cam.center = cam.eye + glm::dvec3(0.6, 0.7, 0.8);
  cam.fov_y_deg = 100;
  RenderParams p = params(cam, 64, 64);
  p.colormap.points = {{0, c.r, c.g, c.b, a}};
  const RenderResult r = render(f, p);
  save(r.image, "inside");
  const int axis = renderer_->stats().axis;
  const CameraRays rays(cam, p.width, p.height);
  int checked = 0;
  for (int y = 0; y < p.height; y += 3)
    for (int x = 0; x < p.width; x += 3) {
      const Ray ray = rays.ray(x, y);
      bool unused;
      const double length = path_through(render_box(*f), ray, axis, unused);
      // Exiting through a face normal to the slicing axis: the slices cover the path exactly but
      // for the last partial spacing before the eye, at most one spacing of 20 (+-1 step).
      const glm::dvec3 exit = ray.origin + length * ray.dir;
      if (std::abs(exit[axis] - 0) > 1e-6 && std::abs(exit[axis] - 19) > 1e-6) continue;
      ++checked;
      const double lo =
          slab_color(c, a, std::max(length - 1.0 / std::abs(ray.dir[axis]), 0.0), bg).r;
      const double hi = slab_color(c, a, length + 1.0 / std::abs(ray.dir[axis]), bg).r;
      const int got = r.image.pixel(x, y)[0];
      ASSERT_GE(got, to_byte(lo) - 1) << x << "," << y;
      ASSERT_LE(got, to_byte(hi) + 1) << x << "," << y;
    }
  EXPECT_GT(checked, 50);
}

TEST_F(Slices2d, IntermediateSlicesInterpolateBetweenLayers) {
  // Two layers, 0 and 200; only values near 100 are visible. Two slices sit on the layers and
  // show nothing; three slices put one at z = 0.5 where the value is 100, with weight 1
  // and a spacing of half the layer distance.
  const auto f = field_of({16, 16, 2}, {1, 1, 2}, SampleType::uint8,
                          [](auto, auto, auto k) { return k == 0 ? 0.0 : 200.0; });
  RenderParams p = params(look_from(*f, {0, 0, 1}, 50, Projection::orthographic), 32, 32);
  const glm::dvec3 c{1, 0.5, 0};
  p.colormap.points = {{80, c.r, c.g, c.b, 0}, {100, c.r, c.g, c.b, 0.6}, {120, c.r, c.g, c.b, 0}};
  p.classification =
      Classification::post;  // the samples alone (pre-integrated, 0 -> 200 shows 100)
  p.slices = 2;
  expect_pixel(render(f, p).image, 16, 16, {0, 0, 0}, 0, "on the layers");
  p.slices = 3;
  expect_pixel(render(f, p).image, 16, 16, slab_color(c, 0.6, 1.0, {0, 0, 0}), kAnalyticTolerance,
               "between the layers");
}

TEST_F(Slices2d, MipShowsTheColourOfTheMaximum) {
  // Value 20 everywhere and a 6x6x6 block of 180: rays through the block's inner 4x4 columns meet
  // 180 exactly (bilinear between equal texels), the others 20.
  const auto f = field_of({16, 16, 16}, {1, 1, 1}, SampleType::uint8, [](auto i, auto j, auto k) {
    return i >= 5 && i < 11 && j >= 5 && j < 11 && k >= 5 && k < 11 ? 180.0 : 20.0;
  });
  RenderParams p = params(look_from(*f, {0, 0, 1}, 50, Projection::orthographic), 30, 30);
  p.camera.parallel_scale = 7.5;  // one pixel per voxel: pixel x sees world x = x
  p.mode = Mode::mip;
  p.background = {0, 0, 1};
  p.colormap.points = {{0, 1, 0, 0, 1}, {100, 0, 1, 0, 0.5}, {200, 1, 1, 1, 1}};
  const RenderResult r = render(f, p);
  // At the maximum 180 the map is (0.8, 1, 0.8, 0.9), blended over the blue background.
  const glm::dvec4 at180 = p.colormap.at(180), at20 = p.colormap.at(20);
  auto over = [&](glm::dvec4 m) { return glm::dvec3(m) * m.a + (1.0 - m.a) * p.background; };
  // Pixel 7.5 + 0.5 = world 8 lies in the block; pixel 2 at world 2.5 outside it. The image's
  // row 0 is the top (world y high).
  // 8-bit rounding only: the maximum and the map are exact (one step).
  expect_pixel(r.image, 15, 15, over(at180), 1, "mip in the block");
  expect_pixel(r.image, 3, 3, over(at20), 1, "mip outside the block");

  // The maximum of the point-mapped value, not the map of the maximum: 180 -> 10, 20 -> 90.
  p.point_map.table = {100, 0};
  p.point_map.lo = 0, p.point_map.hi = 200;
  const RenderResult mapped = render(f, p);
  expect_pixel(mapped.image, 15, 15, over(p.colormap.at(90)), 1, "mip of the mapped value");
}

TEST_F(Slices2d, MipSkipsOnlyTilesBelowTheFirstOpaqueValue) {
  // x < 32: 0 (below every opaque value: skippable). Elsewhere 30 (red, opaque) in layers 0..3,
  // and in layers 4..7 a block of 80 (transparent) over rows 16..48: rays through the block have
  // the maximum 80 and show the background. Skipping the block's tiles because 80 is transparent
  // would leave the maximum 30, red: wrong.
  const auto f = field_of({64, 64, 8}, {1, 1, 1}, SampleType::uint8, [](auto i, auto j, auto k) {
    if (i < 32) return 0.0;
    return k >= 4 && j >= 16 && j <= 48 ? 80.0 : 30.0;
  });
  Camera cam;
  cam.center = {31.5, 31.5, 3.5};
  cam.eye = {31.5, 31.5, 80};
  cam.projection = Projection::orthographic;
  cam.parallel_scale = 32;  // pixel x at world x, row y at world 63 - y
  RenderParams p = params(cam, 64, 64);
  p.mode = Mode::mip;
  p.background = {0, 0, 1};
  p.colormap.points = {{15, 0, 0, 0, 0}, {20, 1, 0, 0, 1},  {40, 1, 0, 0, 1},
                       {50, 0, 0, 0, 0}, {150, 0, 0, 0, 0}, {180, 0, 1, 0, 1}};
  const RenderResult r = render(f, p);
  EXPECT_GT(renderer_->stats().rectangles, renderer_->stats().drawn) << "x < 32 should be skipped";
  expect_pixel(r.image, 10, 32, {0, 0, 1}, 0, "all 0: background");
  expect_pixel(r.image, 48, 63 - 8, {1, 0, 0}, 0, "maximum 30");
  expect_pixel(r.image, 48, 63 - 32, {0, 0, 1}, 0, "maximum 80 is transparent");
}

TEST_F(Slices2d, PointMapAndAColourMapOutsideTheRange) {
  // A constant field of 100 (range [100, 100]) with control points far outside it.
  const auto f = constant({12, 12, 8}, {1, 1, 1}, SampleType::uint8, 100);
  RenderParams p = params(look_from(*f, {0, 0, 1}, 40, Projection::orthographic), 24, 24);
  p.colormap.points = {{-1000, 0, 0, 0, 0}, {1000, 1, 1, 1, 0.4}};
  const glm::dvec4 m = p.colormap.at(100);
  expect_pixel(render(f, p).image, 12, 12, slab_color(glm::dvec3(m), m.a, 7, {0, 0, 0}),
               kAnalyticTolerance, "colour map outside the range");
  // A decreasing point map: 100 -> 200 * (1 - 100/255).
  p.point_map.table = {200, 0};
  p.point_map.lo = 0, p.point_map.hi = 255;
  const glm::dvec4 pm = p.colormap.at(p.point_map(100));
  expect_pixel(render(f, p).image, 12, 12, slab_color(glm::dvec3(pm), pm.a, 7, {0, 0, 0}),
               kAnalyticTolerance, "point map");
}

TEST_F(Slices2d, SixteenBitDataKeepsFullPrecision) {
  // Two halves at 65100 and 65400 under a colour ramp over [65000, 65535]: as 8-bit texels both
  // would be 253/254 (steps of 257 data units), missing the colours by up to a fifth of the ramp.
  const auto f = field_of({32, 16, 6}, {1, 1, 1}, SampleType::uint16, [](auto i, auto j, auto) {
    if (i == 0 && j == 0) return 0.0;  // the full 16-bit range, as microscopy data has
    return i < 16 ? 65100.0 : 65400.0;
  });
  RenderParams p = params(look_from(*f, {0, 0, 1}, 80, Projection::orthographic), 64, 32);
  p.camera.parallel_scale = 8;
  p.colormap.points = {{65000, 1, 0, 0, 0.2}, {65535, 0, 0, 1, 0.2}};
  const RenderResult r = render(f, p);
  for (auto [x, v] : {std::pair{12, 65100.0}, std::pair{52, 65400.0}}) {
    const glm::dvec4 m = p.colormap.at(v);
    expect_pixel(r.image, x, 16, slab_color(glm::dvec3(m), m.a, 5, {0, 0, 0}), kAnalyticTolerance,
                 "16-bit value " + std::to_string(v));
  }
}

TEST_F(Slices2d, FloatData) {
  const auto f = constant({10, 10, 10}, {2, 2, 2}, SampleType::float32, -3.25);
  RenderParams p =
      params(look_from(*f, {0, 1, 0}, 80, Projection::orthographic, {0, 0, 1}), 24, 24);
  p.colormap.points = {{-4, 0, 1, 1, 0.1}, {-3, 1, 1, 0, 0.3}};
  const glm::dvec4 m = p.colormap.at(-3.25);
  expect_pixel(render(f, p).image, 12, 12, slab_color(glm::dvec3(m), m.a, 18.0 / 2.0, {0, 0, 0}),
               kAnalyticTolerance, "float");
  EXPECT_EQ(renderer_->stats().axis, 1);
}

TEST_F(Slices2d, IsoShowsOnlyTheBand) {
  const auto f = constant({12, 12, 8}, {1, 1, 1}, SampleType::uint8, 100);
  RenderParams p = params(look_from(*f, {0, 0, 1}, 40, Projection::orthographic), 24, 24);
  p.mode = Mode::iso;
  p.colormap.points = {{0, 1, 1, 1, 0.5}};
  p.iso.width = 20;
  p.iso.values = {90};  // band factor 1 - 10/20 = 0.5
  expect_pixel(render(f, p).image, 12, 12, slab_color({1, 1, 1}, 0.25, 7, {0, 0, 0}),
               kAnalyticTolerance, "inside the band");
  p.iso.values = {150};
  expect_pixel(render(f, p).image, 12, 12, {0, 0, 0}, 0, "outside the band");
}

TEST_F(Slices2d, BoundaryScalesOpacityByTheGradient) {
  const auto f = constant({12, 12, 8}, {1, 1, 1}, SampleType::uint8, 100);
  const auto g = constant({12, 12, 8}, {1, 1, 1}, SampleType::float32, 7);
  RenderParams p = params(look_from(*f, {0, 0, 1}, 40, Projection::orthographic), 24, 24);
  p.mode = Mode::boundary;
  p.colormap.points = {{0, 1, 1, 1, 0.6}};
  p.boundary.threshold = 5;
  p.boundary.scale = 8;  // factor (7 - 5) / 8 = 0.25
  expect_pixel(render(f, p, g).image, 12, 12, slab_color({1, 1, 1}, 0.15, 7, {0, 0, 0}),
               kAnalyticTolerance, "boundary");
  p.boundary.threshold = 8;
  expect_pixel(render(f, p, g).image, 12, 12, {0, 0, 0}, 0, "below the threshold");
}

TEST_F(Slices2d, FrontToBackFromEverySide) {
  // Four nearly opaque bands along z (green, red, blue, white): whatever is in front hides the
  // rest, so a wrong draw order shows the wrong colour. Compared with the reference ray caster.
  const auto f = field_of({16, 16, 16}, {1, 1, 1}, SampleType::uint8,
                          [](auto, auto, auto k) { return 50.0 * static_cast<double>(1 + k / 4); });
  RenderParams p = params(Camera{}, 40, 40);
  p.colormap.points = {
      {50, 0, 1, 0, 0.9}, {100, 1, 0, 0, 0.9}, {150, 0, 0, 1, 0.9}, {200, 1, 1, 1, 0.9}};
  // The eye inside the blue band (layers 8..11), rays heading both up (blue, then white) and down
  // (blue, then red). Not on a band's edge: there the path from the eye to the first slice runs
  // through interpolated colours no slice holds, a real limit of slicing, not of the order.
  Camera inside;
  inside.eye = {7.5, 7.5, 9.5};
  inside.center = inside.eye + glm::dvec3(0.6, 0.6, 0.64);
  inside.fov_y_deg = 100;
  const ReferenceRenderer reference;
  for (const Camera& cam : {look_from(*f, {0, 0.3, 1}, 60, Projection::orthographic),
                            look_from(*f, {0, 0.3, -1}, 60, Projection::orthographic),
                            look_from(*f, {0.2, 0, 1}, 40, Projection::perspective),
                            look_from(*f, {0.2, 0, -1}, 40, Projection::perspective), inside}) {
    p.camera = cam;
    const Image got = render(f, p).image;
    ASSERT_EQ(renderer_->stats().axis, 2);
    const Image want = to_image8(reference.render_linear({f, nullptr}, p).linear);
    // Thin bands at the layers' resolution: sampling differences at band edges reach tens of
    // steps on a few pixels, but a wrong order swaps whole colours (hundreds of steps) over a
    // large part of the image. Rays nearly parallel to the slices are left out: from an eye
    // between two slices they can leave the box through a side before meeting a slice (the
    // partial-slab limit of slicing, docs/slices2d.md), whatever the order. Measured on llvmpipe:
    // 0.1 to 2.4 steps with the right order; 5.2 (inside) to 81 (orthographic) with a wrong one.
    const CameraRays rays(cam, p.width, p.height);
    double sum = 0;
    int counted = 0;
    for (int y = 0; y < p.height; ++y)
      for (int x = 0; x < p.width; ++x) {
        if (std::abs(rays.ray(x, y).dir.z) < 0.15) continue;
        ++counted;
        for (int k = 0; k < 3; ++k) sum += std::abs(got.pixel(x, y)[k] - want.pixel(x, y)[k]);
      }
    EXPECT_LT(sum / (3.0 * counted), 3.5)
        << "eye " << cam.eye.x << "," << cam.eye.y << "," << cam.eye.z;
  }
}

TEST_F(Slices2d, ColourMapChangeUploadsOnlyTheLut) {
  const auto f = ball({16, 16, 16}, {1, 1, 1});
  RenderParams p = params(orbit_camera(f->box(), 10, 10, 1), 48, 48);
  p.colormap.points = {{0, 1, 1, 1, 0}, {200, 1, 1, 1, 0.5}};
  p.classification =
      Classification::post;  // the look-up-table path (pre-integrated frames take the sample model)
  render(f, p);
  const Slices2dStats first = renderer_->stats();
  EXPECT_EQ(first.texture_uploads, 1u) << "only the stack in view is uploaded";
  EXPECT_EQ(first.lut_uploads, 1u);
  const Image before = render(f, p).image;
  EXPECT_EQ(renderer_->stats().lut_uploads, 1u) << "an unchanged colour map is not uploaded again";
  p.colormap.points = {{0, 1, 0, 0, 0}, {200, 1, 0, 0, 0.5}};
  const Image after = render(f, p).image;
  EXPECT_EQ(renderer_->stats().texture_uploads, 1u)
      << "a colour-map change must not reload textures";
  EXPECT_EQ(renderer_->stats().lut_uploads, 2u);
  EXPECT_NE(before, after);
  // Another view on another axis uploads that axis once; a new field uploads again.
  p.camera = orbit_camera(f->box(), 90, 0, 1);
  render(f, p);
  render(f, p);
  EXPECT_EQ(renderer_->stats().texture_uploads, 2u);
  render(ball({16, 16, 16}, {1, 1, 1}), p);
  EXPECT_EQ(renderer_->stats().texture_uploads, 3u);
}

TEST_F(Slices2d, TrimKeepsWhatTheLastFrameDrewWithinTheBound) {
  const auto a = ball({16, 16, 16}, {1, 1, 1}), b = ball({16, 16, 16}, {1, 1, 1});
  RenderParams p = params(orbit_camera(a->box(), 10, 10, 1), 32, 32);
  p.colormap.points = {{0, 1, 1, 1, 0}, {200, 1, 1, 1, 0.5}};
  render(a, p);
  const std::size_t one = renderer_->resident_bytes();
  EXPECT_GE(one, 16u * 16 * 16);  // one 8-bit stack of 16^3 texels at least
  renderer_->trim(0);             // what the last frame drew stays, whatever the bound
  EXPECT_EQ(renderer_->resident_bytes(), one);
  render(b, p);
  EXPECT_EQ(renderer_->resident_bytes(), 2 * one);
  renderer_->trim(one);  // a's stack was not drawn by the last frame: it goes
  EXPECT_EQ(renderer_->resident_bytes(), one);
  const auto uploads = renderer_->stats().texture_uploads;
  render(b, p);
  EXPECT_EQ(renderer_->stats().texture_uploads, uploads) << "b's stack stayed resident";
}

TEST_F(Slices2d, StackFlipsAt45DegreesAndTheImagesAgree) {
  const auto f = ball({24, 24, 24}, {1, 1, 1});
  RenderParams p = params(orbit_camera(f->box(), 44.9, 0, 1), 64, 64);
  p.colormap.points = {{0, 1, 1, 1, 0}, {200, 1, 0.8, 0.5, 0.3}};
  const Image a = render(f, p).image;
  EXPECT_EQ(renderer_->stats().axis, 2);
  p.camera = orbit_camera(f->box(), 45.1, 0, 1);
  const Image b = render(f, p).image;
  EXPECT_EQ(renderer_->stats().axis, 0);
  // Both sides approximate the same integral with slices of equal spacing: a smooth ball differs
  // by a few steps at most (the accuracy tests bound it against the reference).
  int worst = 0;
  for (std::size_t i = 0; i < a.rgba.size(); ++i)
    worst = std::max(worst, std::abs(a.rgba[i] - b.rgba[i]));
  EXPECT_LE(worst, 6);
}

TEST_F(Slices2d, SkipsTransparentSlicesAtTheEnds) {
  // Only z layers 10..13 hold anything visible.
  const auto f = field_of({16, 16, 24}, {1, 1, 1}, SampleType::uint8,
                          [](auto, auto, auto k) { return k >= 10 && k <= 13 ? 150.0 : 0.0; });
  RenderParams p = params(look_from(*f, {0, 0, 1}, 60, Projection::orthographic), 32, 32);
  p.colormap.points = {{50, 1, 1, 1, 0}, {150, 1, 1, 1, 0.5}};
  p.classification =
      Classification::post;  // the samples alone: pre-integrated, the ramps at both ends show too
  const RenderResult r = render(f, p);
  EXPECT_EQ(r.slices, 24);
  // Slices 9..14 touch a visible layer through interpolation (on layers: 10..13 only).
  EXPECT_EQ(renderer_->stats().drawn, 4);
  // Interior trimming changes nothing: the analytic slab of 4 layers with half-weight ends
  // would differ; here every drawn slice is a full-weight interior one: path 4 units.
  expect_pixel(r.image, 16, 16, slab_color({1, 1, 1}, 0.5, 4, {0, 0, 0}), kAnalyticTolerance,
               "trimmed");
}

TEST_F(Slices2d, SkippedTilesLeaveNoSeams) {
  // A constant slab with a transparent 40x40 corner: the slices are drawn as runs of tiles. Pixel
  // centres sit exactly on world integers, so on every tile edge (multiples of 16): a pixel drawn
  // twice or not at all there would be off the analytic value by far more than a step.
  const auto f = field_of({100, 100, 6}, {1, 1, 1}, SampleType::uint8,
                          [](auto i, auto j, auto) { return i < 40 && j < 40 ? 0.0 : 100.0; });
  Camera cam;
  cam.center = {50, 50, 2.5};
  cam.eye = {50, 50, 80};
  cam.projection = Projection::orthographic;
  cam.parallel_scale = 50.5;  // 101 pixels over [-0.5, 100.5]: pixel x at world x
  RenderParams p = params(cam, 101, 101);
  p.colormap.points = {{50, 1, 1, 1, 0}, {100, 1, 1, 1, 0.3}};
  const RenderResult r = render(f, p);
  EXPECT_GT(renderer_->stats().rectangles, renderer_->stats().drawn)
      << "the transparent corner should split slices into runs";
  const glm::dvec3 want = slab_color({1, 1, 1}, 0.3, 5, {0, 0, 0});
  for (int y = 0; y <= 100; ++y)
    for (int x = 0; x <= 100; ++x) {
      const int j = 100 - y;  // row 0 is the top: world y = 100
      if ((x <= 41 && j <= 41) || x == 0 || j == 0 || x >= 99 || j >= 99) continue;  // box [0, 99]
      expect_pixel(r.image, x, y, want, kAnalyticTolerance, "seam");
    }
}

TEST_F(Slices2d, DimensionOneAndTwo) {
  const glm::dvec3 c{1, 1, 1};
  for (std::int64_t nz : {1, 2}) {
    const auto f = constant({20, 20, nz}, {1, 1, 1.5}, SampleType::uint8, 100);
    RenderParams p = params(look_from(*f, {0, 0, 1}, 50, Projection::orthographic), 32, 32);
    p.colormap.points = {{0, c.r, c.g, c.b, 0.4}};
    const RenderResult r = render(f, p);
    // nz = 1: one slice; nz = 2: one per unit distance over the 1.5 thickness (ceil(1.5) + 1).
    EXPECT_EQ(r.slices, nz == 1 ? 1 : 3);
    // nz = 1: a slab one unit (1.0) thick; nz = 2: the box's 1.5.
    expect_pixel(r.image, 16, 16, slab_color(c, 0.4, nz == 1 ? 1.0 : 1.5, {0, 0, 0}),
                 kAnalyticTolerance, "nz = " + std::to_string(nz));
    // Edge-on and every other view must not crash.
    for (double az : {90.0, 45.0, 0.0})
      for (double el : {0.0, 89.0}) {
        p.camera = orbit_camera(f->box(), az, el, 1);
        EXPECT_NO_THROW(render(f, p));
      }
  }
  const auto line = constant({1, 1, 7}, {1, 1, 1}, SampleType::uint8, 9);
  EXPECT_NO_THROW(render(line, params(orbit_camera(line->box(), 30, 30, 1))));
}

TEST_F(Slices2d, PreIntegrationRendersBinarySkeletonsAsTheReferenceDoes) {
  // One-voxel lines of 0 and 255 (issue 10: 25-26 dB): a slice on a layer sees the 255 voxels
  // at full weight where the trilinear field between layers is a ramp; the segment between two
  // slices, classified whole, is that ramp. Measured at 96 x 96 (llvmpipe): pre-integrated
  // 46.2-51.0 dB, the samples alone 36.4-37.6.
  const auto skeleton = binary_skeleton({48, 48, 48});
  for (const Projection proj : {Projection::orthographic, Projection::perspective})
    for (const double az : {0.0, 30.0, 70.0}) {
      RenderParams p = params(orbit_camera(skeleton->box(), az, 20, 1.0, proj), 96, 96);
      p.colormap.points = {{0, 0, 0, 0, 0}, {255, 1, 1, 1, 0.4}};
      p.classification = Classification::preintegrated;  // slices2d's default is post
      const std::string name = std::string(proj == Projection::orthographic ? "ortho" : "persp") +
                               "_skeleton_az" + std::to_string(static_cast<int>(az));
      const double pre = test::psnr_vs_reference(*renderer_, name, {skeleton, nullptr}, p);
      p.classification = Classification::post;
      const double post =
          test::psnr_vs_reference(*renderer_, name + "_post", {skeleton, nullptr}, p);
      EXPECT_GT(pre, 40.0) << name;
      EXPECT_GT(pre, post + 5.0) << name;
    }
}

TEST_F(Slices2d, ZoomedInStillsShowNoSliceStripes) {
  // Smooth spots on 24 layers seen obliquely at zoom 4: a step between layers spans several
  // pixels, and one slice per layer draws each layer as a band (the Golgi stack in the browser,
  // issue 10). The full-quality plan steps about a pixel along the ray instead (up to 4 slices
  // per layer). Measured at 128 x 128 (llvmpipe): 53.6 dB against 32.6 with one per layer.
  const auto f = test::spots({48, 48, 24}, {1, 1, 1}, SampleType::uint8,
                             {{0.4, 0.45, 0.5, 0.2}, {0.65, 0.6, 0.45, 0.12}});
  RenderParams p = params(orbit_camera(f->box(), 35, 25, 4.0), 128, 128);
  p.colormap.points = {{100, 1, 1, 1, 0}, {130, 1, 0.8, 0.6, 0.9}};  // a sharp map: edges show
  const double full = test::psnr_vs_reference(*renderer_, "zoom4_full", {f, nullptr}, p);
  p.slices = 24;
  const double per_layer = test::psnr_vs_reference(*renderer_, "zoom4_per_layer", {f, nullptr}, p);
  EXPECT_GT(full, 45.0);
  EXPECT_GT(full, per_layer + 6.0);
}

TEST_F(Slices2d, LargestImage) {
  // Zoomed out to half: the ball covers a sixteenth of the image, which keeps a 4096^2 frame on
  // llvmpipe near a second (its cost is the fragments drawn, ~30 ns each on one core).
  const auto f = ball({16, 16, 16}, {1, 1, 1});
  RenderParams p = params(orbit_camera(f->box(), 20, 10, 0.5), 512, 512);
  p.colormap.points = {{0, 1, 1, 1, 0}, {200, 1, 1, 1, 0.4}};
  const Image small = render(f, p).image;
  p.width = p.height = 4096;
  const RenderResult big = render(f, p);
  ASSERT_EQ(big.image.width, 4096);
  ASSERT_EQ(big.image.rgba.size(), 4096u * 4096u * 4u);
  // The same view at 8x the resolution: pixel centres differ by < 1/16 of a small pixel, and the
  // ball is smooth, so the centres agree to a couple of steps.
  int inside = 0;
  for (int y : {226, 246, 256, 266, 286})
    for (int x : {226, 246, 256, 266, 286}) {
      inside += small.pixel(x, y)[0] > 0;
      for (int k = 0; k < 3; ++k)
        EXPECT_NEAR(big.image.pixel(x * 8 + 4, y * 8 + 4)[k], small.pixel(x, y)[k], 2)
            << x << "," << y;
    }
  EXPECT_GT(inside, 5) << "the compared pixels should show the ball";
  EXPECT_EQ(big.image.pixel(0, 0)[0], 0);
  p.width = 4097;
  p.height = 16384 * 2;
  EXPECT_THROW(render(f, p), UserError);
}

// Issue 23: a 4096² slices2d frame answered after 29.5 s against a 10 s limit. Both paths draw
// their rectangles in pieces (about 3e7 fragments at 512² here) and stop at the first poll
// that finds the frame cancelled: the look-up-table path (one channel) and the sample model's
// (two channels).
TEST_F(Slices2d, StopsBetweenPiecesWhenCancelled) {
  const test::TwoChannels t = test::two_channels(512);
  test::expect_stops_between_pieces(*renderer_, t.input, t.params);
  RenderParams one = t.params;
  one.channels.clear();
  test::expect_stops_between_pieces(*renderer_, RenderInput(t.a), one);
}

}  // namespace

// The microscopy sample model (shared GLSL, renderer/sample/glsl.h) against the reference. The
// slices lie on voxel layers (one per layer, trapezoid ends) against the reference's 0.25-unit
// steps, so the bounds are the plain path's (tests above: ~40-50 dB on smooth data).
TEST_F(Slices2d, AClipBoxDrawsOnlyWhatItKeeps) {
  // The same region as a box and as its six planes: every fragment outside it is discarded
  // either way, so the images agree but for the fragments on the box's faces, where the rounding
  // of a position interpolated over another rectangle decides between kept and discarded
  // (measured 41.0 dB, the differences on the visible x face only); the box's slices and tiles
  // outside it are not drawn. It keeps 8 of the 28 layers along z: under half the slices.
  test::TwoChannels t = test::two_channels(128);
  const Box box{{5, 4, 6}, {25, 22, 14}};
  RenderParams planes = t.params;
  planes.clip.planes = test::box_planes(box);
  RenderParams boxed = t.params;
  boxed.clip.box = box;
  const Image by_planes = renderer_->render(t.input, planes).image;
  const int all = renderer_->stats().drawn;
  const Image by_box = renderer_->render(t.input, boxed).image;
  const int kept = renderer_->stats().drawn;
  test::maybe_write("clip_box", "slices2d", by_box, by_planes);
  std::printf("box against planes: %.1f dB, %d of %d slices\n", metrics::psnr(by_box, by_planes),
              kept, all);
  EXPECT_GT(metrics::psnr(by_box, by_planes), 38.0);
  EXPECT_LT(kept, 0.65 * all) << kept << " of " << all << " slices";
  EXPECT_GT(kept, 0);
}

TEST_F(Slices2d, FourChannelsMixAsTheReferenceDoes) {
  // Green, magenta, cyan and yellow spots that overlap in part: the sample model mixes them per
  // sample as the reference does (two channels measure 55-60 dB; 40 is the methods' still bar).
  test::TwoChannels t = test::two_channels();
  const Dims dims{40, 36, 28};
  const auto c = test::spots(dims, {1, 1, 1}, SampleType::uint8, {{0.5, 0.3, 0.6, 0.12}});
  const auto d = test::spots(dims, {1, 1, 1}, SampleType::uint8, {{0.4, 0.6, 0.4, 0.14}});
  const double top = t.a->range[1];
  ChannelParams cyan, yellow;
  cyan.colormap.points = {{0.15 * top, 0, 1, 1, 0}, {top, 0.2, 1, 1, 0.35}};
  yellow.colormap.points = {{0.15 * top, 1, 1, 0, 0}, {top, 1, 1, 0.2, 0.35}};
  t.input.channels = {t.a, t.b, c, d};
  t.params.channels = {t.params.channels[0], t.params.channels[1], cyan, yellow};
  EXPECT_GT(test::psnr_vs_reference(*renderer_, "channels4", t.input, t.params), 40.0);
  // Projections pack two channels per target: four are refused, naming the field.
  t.params.mode = Mode::mip;
  try {
    methods::require_supported("slices2d", t.params);
    ADD_FAILURE() << "four channels in mip accepted";
  } catch (const UserError& e) {
    EXPECT_EQ(e.code(), "unsupported");
    EXPECT_EQ(e.field(), "channels");
  }
}

TEST_F(Slices2d, MicroscopyFeaturesAgainstTheReference) {
  test::TwoChannels t = test::two_channels();
  auto vs_reference = [&](const std::string& name, const RenderInput& in, const RenderParams& p) {
    return test::psnr_vs_reference(*renderer_, name, in, p);
  };
  // Per-sample mixing of two channels (measured 54 dB): mixing after compositing costs ~25 dB.
  EXPECT_GT(vs_reference("channels_composite", t.input, t.params), 40.0);
  {
    // The sample-model path pre-integrated on request (segments of both channels, mixed):
    // measured 54.8 dB, shaded 54.4.
    RenderParams pre = t.params;
    pre.classification = Classification::preintegrated;
    EXPECT_GT(vs_reference("channels_composite_preintegrated", t.input, pre), 40.0);
    pre.shading.enabled = true;
    EXPECT_GT(vs_reference("channels_shaded_preintegrated", t.input, pre), 40.0);
  }
  for (Mode m : {Mode::mip, Mode::minip, Mode::average}) {
    t.params.mode = m;
    if (m == Mode::minip)
      for (ChannelParams& c : t.params.channels) c.colormap.points.front()[0] = 0;
    // project_pack() pairs per channel blended by max / min / sum (measured 64 / 67 / 64 dB).
    EXPECT_GT(vs_reference(std::string("channels_") + to_string(m), t.input, t.params), 40.0)
        << to_string(m);
  }
  t = test::two_channels();
  t.params.shading.enabled = true;
  // Gradients from in-layer differences (bilinear) and the neighbouring layers, as the
  // reference's central differences one voxel apart (measured 55 dB).
  EXPECT_GT(vs_reference("shading_channels", t.input, t.params), 40.0);
  const Box b = render_box(*t.a);
  t.params.clip.box = Box{b.lo + glm::dvec3(6, 3, 4), b.hi - glm::dvec3(10, 2, 5)};
  t.params.clip.planes = {{1, 1, 0, -30}, {0, -0.3, 1, -4}};
  // Cut per pixel on slices a layer apart (the reference's rays start on the cut): measured
  // 48 dB; 38.
  EXPECT_GT(vs_reference("clip_shaded", t.input, t.params), 38.0);
  auto f = test::nonfinite_spots({40, 36, 28});
  RenderParams p = t.params;
  p.channels.clear(), p.clip = {}, p.shading = {};
  p.colormap.points = {{6000, 0, 0, 0, 0}, {30000, 1, 0.6, 0.2, 0.15}, {60000, 0.3, 0.8, 1, 0.5}};
  // NaN and ±Inf: the model path (the look-up table over Field::range rendered black before):
  // against the reference of the clamped field (raycast's rule), measured 45 dB.
  const Image a = renderer_->render({f, nullptr}, p).image;
  const Image ref = ReferenceRenderer().render(RenderInput(test::clamp_infinities(*f)), p).image;
  test::maybe_write("nonfinite", "slices2d", a, ref);
  std::printf("nonfinite: PSNR %.2f dB\n", metrics::psnr(a, ref));
  EXPECT_GT(metrics::psnr(a, ref), 40.0);
  p.mode = Mode::isosurface;  // slices on fixed layers cannot find crossings: a clear refusal
  p.surfaces = {{30000, {1, 1, 1}, 1}};
  try {
    methods::require_supported("slices2d", p);
    ADD_FAILURE() << "isosurface accepted";
  } catch (const UserError& e) {
    EXPECT_EQ(e.code(), "unsupported");
    EXPECT_EQ(e.field(), "render.mode");
  }
}

}  // namespace ivie
