// Tests of the reference's microscopy features against analytic results: channel mixing
// (composite and additive), minip/average, headlight shading on a linear field, iso-surfaces of
// a sphere, and clip planes and boxes (exact thickness). Depends on: renderer/reference, sample.
#include <gtest/gtest.h>

#include <cmath>

#include "renderer/reference/reference.h"
#include "renderer/sample/sample.h"
#include "renderer/volume/synthetic.h"

using namespace ivie;

namespace {

// Linear outputs are floats: 1e-6 is ~10 float ulps at 1, far below any formula mistake.
constexpr double kFloatTol = 1e-6;

// An orthographic camera looking down -z at the box centre (image x = world +x, row 0 = +y top);
// parallel_scale = half the box's y extent + 0.5, so each pixel column has a known world x.
RenderParams face_on(const Box& b, int size) {
  RenderParams p;
  p.camera.center = b.center();
  p.camera.eye = b.center() + glm::dvec3(0, 0, 4 * b.radius() + 1);
  p.camera.up = {0, 1, 0};
  p.camera.projection = Projection::orthographic;
  p.camera.parallel_scale = 0.5 * (b.hi.y - b.lo.y) + 0.5;
  p.width = p.height = size;
  return p;
}

// World x of pixel column px under face_on().
double pixel_x(const RenderParams& p, int px) {
  return p.camera.center.x +
         (px + 0.5 - p.width / 2.0) / (p.height / 2.0) * p.camera.parallel_scale;
}

glm::dvec3 rgb(const ImageF& im, int x, int y) {
  const float* q = im.pixel(x, y);
  return {q[0], q[1], q[2]};
}

double max_diff(glm::dvec3 a, glm::dvec3 b) {
  const glm::dvec3 d = glm::abs(a - b);
  return std::max({d.x, d.y, d.z});
}

std::shared_ptr<const Field> constant(Dims d, double v) {
  return sampled_field(d, {1, 1, 1}, SampleType::float32, [v](const glm::dvec3&) { return v; });
}

ColorMap constant_map(glm::dvec4 c) { return ColorMap{{{0, c.r, c.g, c.b, c.a}}}; }

// Beer–Lambert through a constant slab of length `len` (unit distances) with opacity a per unit.
double absorbed(double a, double len) { return 1.0 - std::pow(1.0 - a, len); }

}  // namespace

TEST(ReferenceMicroscopy, TwoConstantChannelsMixAsTheContractSays) {
  const auto f = constant({8, 8, 17}, 1.0);  // z extent 16 unit distances
  RenderParams p = face_on(f->box(), 16);
  const glm::dvec4 ca(1, 0.2, 0, 0.3), cb(0, 0.5, 1, 0.1);
  p.channels = {{constant_map(ca), {}}, {constant_map(cb), {}}};
  RenderInput in(f);
  in.channels = {f, f};
  const ImageF im = ReferenceRenderer(1).render_linear(in, p).linear;
  // Every step is 0.25 units (16 is a multiple): per step a'_c = 1 - (1 - a_c)^0.25; the mixed
  // sample has colour sum a'_c c_c / sum a'_c and opacity 1 - prod (1 - a'_c), the same at every
  // step, so the pixel is that colour times 1 - ((1 - a_a)(1 - a_b))^16.
  const double aa = absorbed(ca.a, 0.25), ab = absorbed(cb.a, 0.25);
  const glm::dvec3 mixed = (aa * glm::dvec3(ca) + ab * glm::dvec3(cb)) / (aa + ab);
  const glm::dvec3 want = mixed * (1.0 - std::pow((1 - ca.a) * (1 - cb.a), 16.0));
  EXPECT_LT(max_diff(rgb(im, 8, 8), want), kFloatTol);
  // A hidden-by-transparency channel changes nothing: one channel alone is the plain render.
  p.channels[1].colormap = constant_map({0, 0.5, 1, 0});
  const glm::dvec3 alone = glm::dvec3(ca) * absorbed(ca.a, 16);
  EXPECT_LT(max_diff(rgb(ReferenceRenderer(1).render_linear(in, p).linear, 8, 8), alone),
            kFloatTol);
}

TEST(ReferenceMicroscopy, ProjectionsAddTheChannels) {
  // A ramp v = z along the ray (0..16): mip = the last midpoint, minip = the first, average =
  // the mean of a linear function (exact under the midpoint rule) = 8.
  const auto ramp = sampled_field({4, 4, 17}, {1, 1, 1}, SampleType::float32,
                                  [](const glm::dvec3& x) { return x.z; });
  RenderParams p = face_on(ramp->box(), 8);
  const ColorMap grey{{{0, 0, 0, 0, 1}, {16, 1, 1, 1, 1}}};  // colour v / 16, opaque
  p.background = {0.1, 0.2, 0.3};
  RenderInput in(ramp);
  in.channels = {ramp};
  p.channels = {{grey, {}}};
  const double dt = 0.25;
  for (auto [mode, want] : {std::pair{Mode::mip, (16 - dt / 2) / 16},
                            std::pair{Mode::minip, dt / 2 / 16}, std::pair{Mode::average, 0.5}}) {
    p.mode = mode;
    EXPECT_LT(
        max_diff(rgb(ReferenceRenderer(1).render_linear(in, p).linear, 4, 4), glm::dvec3(want)),
        kFloatTol)
        << to_string(mode);
  }
  // Two channels: colours added (a_c c_c each), the background under prod (1 - a_c), clamped.
  const auto one = constant({4, 4, 17}, 1.0);
  in.channels = {one, one};
  p.mode = Mode::mip;
  p.channels = {{constant_map({0.6, 0.1, 0, 0.5}), {}}, {constant_map({0.8, 0, 0.4, 0.25}), {}}};
  const glm::dvec3 want = glm::min(
      0.5 * glm::dvec3(0.6, 0.1, 0) + 0.25 * glm::dvec3(0.8, 0, 0.4) + 0.5 * 0.75 * p.background,
      glm::dvec3(1.0));
  EXPECT_LT(max_diff(rgb(ReferenceRenderer(1).render_linear(in, p).linear, 4, 4), want), kFloatTol);
}

TEST(ReferenceMicroscopy, ShadingOfALinearFieldIsTheHeadlightFormula) {
  // f = x + z: the normal is (1, 0, 1)/sqrt 2 everywhere, the light (0, 0, 1), n.l = 1/sqrt 2.
  // The clip box keeps every sample at least a voxel from the faces, where central differences
  // would read clamped neighbours.
  const auto f = sampled_field({16, 16, 16}, {1, 1, 1}, SampleType::float32,
                               [](const glm::dvec3& x) { return x.x + x.z; });
  RenderParams p = face_on(f->box(), 32);
  const glm::dvec3 c(0.5, 0.4, 0.3);
  p.colormap = constant_map({c, 0.2});
  p.shading.enabled = true;
  p.clip.box = Box{{2, 2, 3}, {13, 13, 12}};
  const ImageF im = ReferenceRenderer(1).render_linear(RenderInput(f), p).linear;
  const double nl = 1 / std::sqrt(2.0);
  const glm::dvec3 lit = c * (0.3 + 0.7 * nl) + 0.2 * std::pow(nl, 16);
  const glm::dvec3 want = lit * absorbed(0.2, 9);  // 9 units between the box's z planes
  int checked = 0;
  for (int x = 0; x < p.width; ++x) {
    const double wx = pixel_x(p, x);
    if (wx < 2.5 || wx > 12.5) continue;
    EXPECT_LT(max_diff(rgb(im, x, 16), want), kFloatTol) << "column " << x;
    ++checked;
  }
  EXPECT_GT(checked, 10);
  // A constant field has no gradient: unshaded (the colour itself).
  const auto flat = constant({8, 8, 9}, 3.0);
  p = face_on(flat->box(), 8);
  p.colormap = constant_map({c, 0.2});
  p.shading.enabled = true;
  EXPECT_LT(max_diff(rgb(ReferenceRenderer(1).render_linear(RenderInput(flat), p).linear, 4, 4),
                     c * absorbed(0.2, 8)),
            kFloatTol);
}

TEST(ReferenceMicroscopy, SphereIsoSurfaceIsShadedByItsAnalyticNormal) {
  // f = |x - c|^2: trilinear interpolation of a quadratic only adds sum t_a (1 - t_a) h^2 <= 0.75
  // (h = 1), and the central differences of the voxel values are exactly 2 (x - c), which the
  // trilinear interpolation reproduces, so the shading normal is exactly radial at the found
  // point. The found radius is off by at most 0.75 / (2 R) = 0.03 voxels (R = 12), which bounds
  // the colour error by 0.012 where the offset from the axis is below 0.8 R; the measured worst
  // is 0.0015 (the bound assumes every t_a = 1/2), and the tolerance 0.003 keeps a margin of 2
  // while a wrong exponent (n.l^17: up to 0.0045) or factor still fails.
  const glm::dvec3 c(16, 16, 16);
  const double R = 12;
  const auto f =
      sampled_field({33, 33, 33}, {1, 1, 1}, SampleType::float32, [c](const glm::dvec3& x) {
        const glm::dvec3 d = x - c;
        return glm::dot(d, d);
      });
  RenderParams p = face_on(f->box(), 48);
  p.mode = Mode::isosurface;
  p.surfaces = {{R * R, {0.9, 0.6, 0.3}, 1.0}};
  const ImageF im = ReferenceRenderer().render_linear(RenderInput(f), p).linear;
  int checked = 0;
  for (int y = 0; y < p.height; ++y)
    for (int x = 0; x < p.width; ++x) {
      const double wx = pixel_x(p, x), wy = c.y - (y + 0.5 - p.height / 2.0) / (p.height / 2.0) *
                                                      p.camera.parallel_scale;
      const double rho = std::hypot(wx - c.x, wy - c.y);
      if (rho > 0.8 * R) {
        if (rho > R + 1) {
          EXPECT_LT(max_diff(rgb(im, x, y), glm::dvec3(0)), kFloatTol);
        }
        continue;
      }
      const double nl = std::sqrt(1 - rho * rho / (R * R));
      const glm::dvec3 want =
          glm::min(p.surfaces[0].color * (0.3 + 0.7 * nl) + 0.2 * std::pow(nl, 16), 1.0);
      EXPECT_LT(max_diff(rgb(im, x, y), want), 0.003) << x << "," << y;
      ++checked;
    }
  EXPECT_GT(checked, 500);
  // Two surfaces composited front to back by opacity: a half-opaque outer shell over the inner.
  p.surfaces = {{14.0 * 14.0, {0, 0, 1}, 0.5}, {R * R, {1, 0, 0}, 1.0}};
  p.shading = {true, 1.0, 0.0, 0.0, 1};  // ambient only: the colours themselves
  const glm::dvec3 mid = rgb(ReferenceRenderer().render_linear(RenderInput(f), p).linear, 24, 24);
  EXPECT_LT(max_diff(mid, {0.5, 0, 0.5}), kFloatTol);
}

TEST(ReferenceMicroscopy, ClipPlanesAndBoxesCutExactly) {
  // A constant slab 16 units deep; the plane z >= 3.37 (not on a step) leaves 12.63 units.
  const auto f = constant({16, 16, 17}, 1.0);
  RenderParams p = face_on(f->box(), 32);
  const glm::dvec3 c(0.2, 0.7, 0.9);
  p.colormap = constant_map({c, 0.1});
  p.clip.planes = {{0, 0, 1, -3.37}};
  const RenderInput in(f);
  EXPECT_LT(max_diff(rgb(ReferenceRenderer(1).render_linear(in, p).linear, 16, 16),
                     c * absorbed(0.1, 16 - 3.37)),
            kFloatTol);
  // An oblique plane x + z >= 9.5: the ray at x keeps z in [9.5 - x, 16].
  p.clip.planes = {{1, 0, 1, -9.5}};
  const ImageF im = ReferenceRenderer(1).render_linear(in, p).linear;
  for (int x = 0; x < p.width; ++x) {
    const double wx = pixel_x(p, x);
    if (wx < 0 || wx > 15) continue;
    const double len = 16 - std::clamp(9.5 - wx, 0.0, 16.0);
    EXPECT_LT(max_diff(rgb(im, x, 16), c * absorbed(0.1, len)), kFloatTol) << "column " << x;
  }
  // A box: its z extent inside, the background outside its x range.
  p.clip.planes.clear();
  p.clip.box = Box{{4.2, 0, 2.5}, {9.9, 15, 7.25}};
  const ImageF boxed = ReferenceRenderer(1).render_linear(in, p).linear;
  for (int x = 0; x < p.width; ++x) {
    const double wx = pixel_x(p, x);
    const glm::dvec3 want = wx >= 4.2 && wx <= 9.9 ? c * absorbed(0.1, 4.75) : glm::dvec3(0);
    EXPECT_LT(max_diff(rgb(boxed, x, 16), want), kFloatTol) << "column " << x;
  }
}

TEST(ReferenceMicroscopy, NonFiniteVoxelsAreTransparent) {
  // NaN samples classify as nothing; the trilinear blend spreads a NaN over its cells, so only a
  // ray far from it is compared.
  auto field = make_field({8, 8, 9}, {1, 1, 1}, SampleType::float32);
  auto s = field.samples_mut<float>();
  std::fill(s.begin(), s.end(), 1.0f);
  s[0] = std::nanf("");
  finish_field(field);
  const auto f = std::make_shared<const Field>(std::move(field));
  EXPECT_EQ(sample::finite_range(*f)[1], 1.0);
  RenderParams p = face_on(f->box(), 8);
  p.colormap = constant_map({1, 1, 1, 0.1});
  const ImageF im = ReferenceRenderer(1).render_linear(RenderInput(f), p).linear;
  EXPECT_LT(max_diff(rgb(im, 6, 2), glm::dvec3(absorbed(0.1, 8))), kFloatTol);
  EXPECT_TRUE(std::isfinite(rgb(im, 0, 7).x));
}
