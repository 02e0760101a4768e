// The sample model's CPU form (renderer/sample/sample.h) against its GLSL form (glsl.h) on the
// same inputs, one fragment per input of a tiny GL program: opacity correction, the boundary
// factor, shading, clipping, the iso-surface crossing, projection ray values, channel mixing;
// NaN, ±Inf and zero-length steps included, two channels where the function mixes them. Skips
// where no GL context can be made. Depends on: renderer/sample, renderer/gl, GoogleTest.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "renderer/gl/objects.h"
#include "renderer/sample/glsl.h"
#include "renderer/sample/sample.h"
#include "tests/gl/gl_test.h"

namespace ivie {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Runs `defs` — GLSL (no #version) that defines `vec4 eval(int i)` — on fragments i = 0 .. n−1
// of an n x 1 RGBA32F target and reads the n results back. `set` sets the program's uniforms.
std::vector<glm::vec4> evaluate(const gl::Api& gl, const std::string& defs, int n,
                                const std::function<void(GLuint)>& set) {
  const std::string fragment = "#version 330 core\n" + defs +
                               "\nout vec4 out_color;\n"
                               "void main() { out_color = eval(int(gl_FragCoord.x)); }\n";
  gl::Program program = gl::make_program(gl, gl::kFullscreenVertex, fragment, "test_glsl");
  gl::Texture target = gl::Texture::create(gl);
  gl.ActiveTexture(GL_TEXTURE15);  // a unit no sampler of the program reads
  gl.BindTexture(GL_TEXTURE_2D, target.id());
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  gl.TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, n, 1, 0, GL_RGBA, GL_FLOAT, nullptr);
  gl::Framebuffer fbo = gl::Framebuffer::create(gl);
  gl.BindFramebuffer(GL_FRAMEBUFFER, fbo.id());
  gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, target.id(), 0);
  EXPECT_EQ(gl.CheckFramebufferStatus(GL_FRAMEBUFFER),
            static_cast<GLenum>(GL_FRAMEBUFFER_COMPLETE));
  gl::VertexArray vao = gl::VertexArray::create(gl);
  gl.BindVertexArray(vao.id());
  gl.UseProgram(program.id());
  set(program.id());
  gl.Viewport(0, 0, n, 1);
  gl.DrawArrays(GL_TRIANGLES, 0, 3);
  std::vector<glm::vec4> out(static_cast<std::size_t>(n));
  gl.ReadPixels(0, 0, n, 1, GL_RGBA, GL_FLOAT, out.data());
  gl::check_error(gl, "test_glsl evaluate");
  gl.BindFramebuffer(GL_FRAMEBUFFER, 0);
  return out;
}

// Uniform setters by name.
struct Set {
  const gl::Api& gl;
  GLuint program;
  GLint at(const std::string& name) const { return gl.GetUniformLocation(program, name.c_str()); }
  void f4(const std::string& name, const glm::dvec4& v) const {
    gl.Uniform4f(at(name), static_cast<float>(v.x), static_cast<float>(v.y),
                 static_cast<float>(v.z), static_cast<float>(v.w));
  }
  void f3(const std::string& name, const glm::dvec3& v) const {
    gl.Uniform3f(at(name), static_cast<float>(v.x), static_cast<float>(v.y),
                 static_cast<float>(v.z));
  }
  void f1(const std::string& name, double v) const {
    gl.Uniform1f(at(name), static_cast<float>(v));
  }
  void i1(const std::string& name, int v) const { gl.Uniform1i(at(name), v); }
};

std::string element(const char* name, std::size_t i) {
  return std::string(name) + "[" + std::to_string(i) + "]";
}

// The float the GLSL form computes against the double of the CPU form: float's precision on a
// value of that size, with room for llvmpipe's log/exp/pow (a few ulp) and for the float
// inputs (each a relative 6e-8 off).
void expect_close(double gpu, double cpu, double rel, double abs, const std::string& what) {
  if (std::isnan(cpu)) {
    // NaN never becomes visible in either form (a caller leaves !(a > 0) out).
    EXPECT_FALSE(gpu > 0) << what << ": " << gpu;
    return;
  }
  EXPECT_NEAR(gpu, cpu, abs + rel * std::abs(cpu)) << what;
}

TEST(SampleGlsl, CorrectedOpacityMatchesTheCpuForm) {
  IVIE_GL_CONTEXT_OR_SKIP(context, gl::Backend::automatic);
  const gl::Api& gl = context.gl();
  // Opacities per unit across the series' switch at 0.01, the ends and beyond them (clamped),
  // ±Inf and NaN; steps from zero length to a thousand units.
  const std::vector<double> as = {0.0,      1e-7, 1e-4, 0.005, 0.0099, 0.0101, 0.3, 0.9,
                                  0.999999, 1.0,  1.5,  -0.5,  kInf,   -kInf,  kNaN};
  const std::vector<double> ks = {0.0, 1e-4, 0.25, 1.0, 3.7, 1e3};
  struct Case {
    double a, k;
  };
  std::vector<Case> cases;
  for (double a : as)
    for (double k : ks) cases.push_back({a, k});
  const int n = static_cast<int>(cases.size());
  const std::string defs =
      sample::glsl::opacity_source() + "uniform vec2 u_in[" + std::to_string(n) + "];\n" + R"(
vec4 eval(int i) {
  vec2 x = u_in[i];
  return vec4(corrected(x.x, x.y), transmittance_log(x.x), opacity_of_log(-x.y), 0.0);
}
)";
  const auto got = evaluate(gl, defs, n, [&](GLuint program) {
    const Set s{gl, program};
    for (std::size_t i = 0; i < cases.size(); ++i)
      gl.Uniform2f(s.at(element("u_in", i)), static_cast<float>(cases[i].a),
                   static_cast<float>(cases[i].k));
  });
  for (std::size_t i = 0; i < cases.size(); ++i) {
    // The CPU form on the inputs as the GLSL form gets them (floats).
    const double a = static_cast<float>(cases[i].a), k = static_cast<float>(cases[i].k);
    const std::string what = "a = " + std::to_string(a) + ", k = " + std::to_string(k);
    // 1e-5 relative: float's log(1 − a) just above the series' switch (a = 0.0101) keeps 6e-8
    // of its 0.01 (6e-6 relative), and llvmpipe's log and exp add about as much.
    expect_close(got[i].x, sample::corrected_opacity(a, k), 2e-5, 1e-9, "corrected, " + what);
    if (a < 1.0 || std::isnan(a))  // ln 0 = −Inf: compared below as opacity 1
      expect_close(got[i].y, sample::transmittance_log(a), 2e-5, 1e-9, "log, " + what);
    expect_close(got[i].z, sample::opacity_of_log(-k), 2e-5, 1e-9, "opacity_of_log, " + what);
  }
  // Zero-length steps are transparent, but an opaque sample stays opaque at any length.
  EXPECT_EQ(sample::corrected_opacity(0.5, 0.0), 0.0);
  EXPECT_EQ(sample::corrected_opacity(1.0, 0.0), 1.0);
  // Opacity over tiny steps adds up like the continuous model: 1e4 steps of 1e-4 units.
  EXPECT_NEAR(sample::corrected_opacity(1e-6, 1e-4), 1e-10, 1e-16);
}

TEST(SampleGlsl, BoundaryFactorMatchesTheCpuForm) {
  IVIE_GL_CONTEXT_OR_SKIP(context, gl::Backend::automatic);
  const gl::Api& gl = context.gl();
  // Gradient magnitudes below, at and across the ramp and beyond it, ±Inf and NaN; a ramp (1/8,
  // as a default scale of 8 gives), a steep one and the step (inv_scale 0).
  const std::vector<double> gs = {-1.0, 0.0, 1.999, 2.0, 2.001, 3.0, 6.0, 9.9, 10.0, 11.0, 1e30,
                                  kInf, -kInf, kNaN};
  const std::vector<sample::BoundaryFactor> factors = {{2.0, 0.125}, {2.0, 1e4}, {2.0, 0.0}};
  struct Case {
    double g;
    sample::BoundaryFactor f;
  };
  std::vector<Case> cases;
  for (const auto& f : factors)
    for (double g : gs) cases.push_back({g, f});
  const int n = static_cast<int>(cases.size());
  const std::string defs =
      sample::glsl::boundary_source() + "uniform vec3 u_in[" + std::to_string(n) + "];\n" + R"(
vec4 eval(int i) { return vec4(boundary_factor(u_in[i].x, u_in[i].y, u_in[i].z), 0.0, 0.0, 0.0); }
)";
  const auto got = evaluate(gl, defs, n, [&](GLuint program) {
    const Set s{gl, program};
    for (std::size_t i = 0; i < cases.size(); ++i)
      s.f3(element("u_in", i), {cases[i].g, cases[i].f.threshold, cases[i].f.inv_scale});
  });
  for (std::size_t i = 0; i < cases.size(); ++i) {
    // The float form on the same floats: one subtraction, one product and a clamp, exact in both.
    const float cpu = cases[i].f(static_cast<float>(cases[i].g));
    const std::string what = "g = " + std::to_string(cases[i].g) +
                             ", threshold = " + std::to_string(cases[i].f.threshold) +
                             ", inv_scale = " + std::to_string(cases[i].f.inv_scale);
    if (std::isnan(cpu))  // the ramp passes NaN on; a NaN opacity is never drawn in either form
      EXPECT_FALSE(got[i].x > 0) << what << ": " << got[i].x;
    else
      EXPECT_EQ(got[i].x, cpu) << what;
    // The double form (the reference, shear-warp's general path) agrees to float precision.
    expect_close(cases[i].f(cases[i].g), cpu, 1e-6, 1e-7, "double, " + what);
  }
}

TEST(SampleGlsl, ShadeMatchesTheCpuForm) {
  IVIE_GL_CONTEXT_OR_SKIP(context, gl::Backend::automatic);
  const gl::Api& gl = context.gl();
  struct Case {
    glm::dvec3 c, g, l;
    double floor;
    Shading s;
  };
  Shading lit;
  lit.enabled = true;
  lit.ambient = 0.3, lit.diffuse = 0.7, lit.specular = 0.2, lit.shininess = 16;
  Shading glossy = lit;
  glossy.specular = 0.9, glossy.shininess = 3.5;
  const glm::dvec3 l = glm::normalize(glm::dvec3(0.3, -0.2, 0.9));
  const std::vector<Case> cases = {
      {{0.8, 0.4, 0.1}, {1, 2, 3}, l, 1e-3, lit},
      {{0.8, 0.4, 0.1}, {-1, -2, -3}, l, 1e-3, lit},         // |n·l|: both faces lit
      {{0.9, 0.9, 0.9}, {0.3, -0.2, 0.9}, l, 1e-3, glossy},  // clamped to 1
      {{0.2, 0.5, 1.0}, {1, 0, 0}, {0, 0, 1}, 1e-3, lit},    // n ⟂ l
      {{0.2, 0.5, 1.0}, {1e-5, 0, 0}, l, 1e-3, lit},         // below the floor: unshaded
      {{0.2, 0.5, 1.0}, {0, 0, 0}, l, 1e-3, lit},            // no gradient: unshaded
      {{0.2, 0.5, 1.0}, {kInf, 0, 0}, l, 1e-3, lit},         // infinite: unshaded
      {{0.2, 0.5, 1.0}, {kNaN, 1, 0}, l, 1e-3, lit},         // NaN: unshaded
      {{0.2, 0.5, 1.0}, {1e30, 2e30, -1e30}, l, 1e-3, lit},  // |g|² beyond float
      {{0.6, 0.6, 0.6}, {2, 1, 0.5}, glm::normalize(glm::dvec3(1, 1, 1)), 1e-6, glossy},
  };
  const int n = static_cast<int>(cases.size());
  const std::string N = std::to_string(n);
  const std::string defs =
      "#define TEST_N " + N + "\n" + sample::glsl::source(sample::glsl::Variant{}) + R"(
uniform vec4 u_c[TEST_N], u_g[TEST_N], u_l[TEST_N], u_k[TEST_N];
vec4 eval(int i) {
  return vec4(shade_with(u_c[i].rgb, u_g[i].xyz, u_l[i].xyz, u_c[i].w, u_k[i]), 0.0);
}
)";
  const auto got = evaluate(gl, defs, n, [&](GLuint program) {
    const Set s{gl, program};
    s.i1("s_tables", 1);  // a unit of its own: samplers of two types may not share one
    for (std::size_t i = 0; i < cases.size(); ++i) {
      const Case& c = cases[i];
      s.f4(element("u_c", i), glm::dvec4(c.c, c.floor));
      s.f4(element("u_g", i), glm::dvec4(c.g, 0.0));
      s.f4(element("u_l", i), glm::dvec4(c.l, 0.0));
      s.f4(element("u_k", i), {c.s.ambient, c.s.diffuse, c.s.specular, c.s.shininess});
    }
  });
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const Case& c = cases[i];
    const glm::dvec3 want = sample::shade(c.c, c.g, c.l, c.s, c.floor);
    // Colours in [0, 1]: float's 6e-8 on the inputs through pow(., 16) is 1e-6; llvmpipe's pow
    // (exp2(y·log2 x)) a few times more.
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(got[i][k], want[k], 1e-5) << "case " << i << " component " << k;
  }
  // Unshaded (!enabled) is the colour itself, whatever the gradient.
  EXPECT_EQ(sample::shade({0.1, 0.2, 0.3}, {1, 0, 0}, l, Shading{}, 1e-3),
            glm::dvec3(0.1, 0.2, 0.3));
}

TEST(SampleGlsl, ClipIntervalMatchesClipRay) {
  IVIE_GL_CONTEXT_OR_SKIP(context, gl::Backend::automatic);
  const gl::Api& gl = context.gl();
  Clip clip;
  clip.box = Box{{0.2, 0.1, 0.0}, {0.8, 0.9, 0.7}};
  clip.planes = {{1, 1, 0, -0.5}, {0, 0, -1, 0.6}};  // x + y >= 0.5, z <= 0.6
  struct Case {
    Ray r;
    double t0, t1;
  };
  const std::vector<Case> cases = {
      {{{-1, 0.5, 0.3}, {1, 0, 0}}, -kInf, kInf},   // through the box
      {{{0.5, 0.5, -1}, {0, 0, 1}}, 0.0, 10.0},     // cut by z <= 0.6
      {{{0.5, 0.5, 0.3}, {0, 1, 0}}, 0.0, 0.0},     // zero-length interval
      {{{0.5, 0.5, 0.3}, {0, 1, 0}}, 0.1, 0.1},     // zero-length, inside
      {{{-1, 0.95, 0.3}, {1, 0, 0}}, -kInf, kInf},  // parallel to y's slab, outside
      {{{0.1, 0.1, 0.3}, glm::normalize(glm::dvec3(1, 1, 0))}, 0.0, 5.0},  // enters via x + y
      {{{0.9, 0.9, 0.3}, glm::normalize(glm::dvec3(-1, -1, 0.2))}, 0.0, 5.0},
      {{{0.5, 0.5, 2}, {0, 0, 1}}, 0.0, 10.0},  // points away: misses
      {{{0.3, 0.3, 0.3}, glm::normalize(glm::dvec3(1, -1, 0))}, -kInf, kInf},  // along a plane
      {{{0.5, 0.5, 0.5}, glm::normalize(glm::dvec3(0.2, 0.3, -0.9))}, -2.0, 2.0},
  };
  const int n = static_cast<int>(cases.size());
  const std::string defs = "#define TEST_N " + std::to_string(n) + "\n" +
                           sample::glsl::source(sample::glsl::Variant{}) + R"(
uniform vec4 u_o[TEST_N], u_d[TEST_N];  // origin, t0; direction, t1
vec4 eval(int i) {
  float t0 = u_o[i].w, t1 = u_d[i].w;
  bool kept = clip_interval(u_o[i].xyz, u_d[i].xyz, t0, t1);
  return vec4(kept ? 1.0 : 0.0, t0, t1, 0.0);
}
)";
  const auto got = evaluate(gl, defs, n, [&](GLuint program) {
    const Set s{gl, program};
    s.i1("s_tables", 1);
    s.i1("s_clip_box", 1);
    s.f3("s_clip_lo", clip.box->lo);
    s.f3("s_clip_hi", clip.box->hi);
    s.i1("s_plane_count", static_cast<int>(clip.planes.size()));
    for (std::size_t k = 0; k < clip.planes.size(); ++k)
      s.f4(element("s_planes", k), clip.planes[k]);
    for (std::size_t i = 0; i < cases.size(); ++i) {
      s.f4(element("u_o", i), glm::dvec4(cases[i].r.origin, cases[i].t0));
      s.f4(element("u_d", i), glm::dvec4(cases[i].r.dir, cases[i].t1));
    }
  });
  for (std::size_t i = 0; i < cases.size(); ++i) {
    double t0 = cases[i].t0, t1 = cases[i].t1;
    const bool kept = sample::clip_ray(clip, cases[i].r, t0, t1);
    ASSERT_EQ(got[i].x == 1.0f, kept) << "case " << i;
    if (!kept) continue;
    // Ray parameters of order 1 in float: 1e-6.
    EXPECT_NEAR(got[i].y, t0, 1e-6) << "case " << i;
    EXPECT_NEAR(got[i].z, t1, 1e-6) << "case " << i;
  }
}

// The trilinear interpolation of one cell's corner values `v` (x fastest) at p in [0, 1]^3.
double trilinear_cell(const std::array<double, 8>& v, const glm::dvec3& p) {
  auto lerp = [](double a, double b, double t) { return a + t * (b - a); };
  const double x00 = lerp(v[0], v[1], p.x), x10 = lerp(v[2], v[3], p.x);
  const double x01 = lerp(v[4], v[5], p.x), x11 = lerp(v[6], v[7], p.x);
  return lerp(lerp(x00, x10, p.y), lerp(x01, x11, p.y), p.z);
}

TEST(SampleGlsl, IsoCrossingIsConvergedAndMatchesTheGlslForm) {
  // One 2 x 2 x 2 cell whose trilinear field is a cubic along the diagonal.
  const std::array<double, 8> v = {0.0, 3.0, 1.0, -2.0, 2.0, 0.5, 4.0, 9.0};
  const glm::dvec3 o(0.0), d = glm::normalize(glm::dvec3(1.0));
  const double tb = std::sqrt(3.0);
  auto f = [&](double t) { return trilinear_cell(v, o + t * d); };
  const std::vector<double> values = {0.5, 1.7, 2.2, 3.9};
  for (const double value : values) {
    // The root by 200 halvings of [0, tb]: exact in double.
    double lo = 0, hi = tb;
    for (int i = 0; i < 200; ++i)
      ((f(0.5 * (lo + hi)) < value) == (f(0) < value) ? lo : hi) = 0.5 * (lo + hi);
    const double u = sample::iso_crossing([&](double s) { return f(s * tb); }, f(0), f(tb), value);
    // Converged: within a few ulp of the step.
    EXPECT_NEAR(u * tb, lo, 1e-14) << value;
  }
  // A NaN end crosses nothing; a surface is drawn once; crossings come in ray order.
  std::vector<IsoSurface> surfaces(values.size());
  for (std::size_t k = 0; k < values.size(); ++k) surfaces[k].value = values[values.size() - 1 - k];
  std::vector<std::uint8_t> hit(surfaces.size(), 0);
  std::vector<std::pair<double, std::size_t>> found;
  auto along = [&](double s) { return f(s * tb); };
  sample::iso_crossings(along, kNaN, f(tb), surfaces, hit, found);
  EXPECT_TRUE(found.empty());
  sample::iso_crossings(along, f(0), f(tb), surfaces, hit, found);
  ASSERT_EQ(found.size(), surfaces.size());
  for (std::size_t k = 1; k < found.size(); ++k) EXPECT_LT(found[k - 1].first, found[k].first);
  sample::iso_crossings(along, f(0), f(tb), surfaces, hit, found);
  EXPECT_TRUE(found.empty());
  IsoSurface over;
  over.opacity = 1.7;
  EXPECT_EQ(sample::iso_opacity(over), 1.0);

  IVIE_GL_CONTEXT_OR_SKIP(context, gl::Backend::automatic);
  const gl::Api& gl = context.gl();
  // The cell as a 2 x 2 x 2 R32F texture of unit spacing, filtered in the shader (s_exact) so
  // the GLSL field is the same trilinear function in float.
  gl::Texture volume = gl::Texture::create(gl);
  gl.ActiveTexture(GL_TEXTURE0);
  gl.BindTexture(GL_TEXTURE_3D, volume.id());
  gl.TexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  gl.TexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  std::vector<float> texels(v.begin(), v.end());
  gl.TexImage3D(GL_TEXTURE_3D, 0, GL_R32F, 2, 2, 2, 0, GL_RED, GL_FLOAT, texels.data());
  sample::glsl::Variant variant;
  variant.mode = Mode::isosurface;
  const int n = static_cast<int>(values.size());
  const std::string defs =
      "#define TEST_N " + std::to_string(n) + "\n" + sample::glsl::source(variant) + R"(
uniform float u_value[TEST_N], u_tb;
vec4 eval(int i) {
  float fa = iso_field(vec3(0.0)), fb = iso_field(u_tb * normalize(vec3(1.0)));
  return vec4(iso_crossing(vec3(0.0), normalize(vec3(1.0)), 0.0, fa, u_tb, fb, u_value[i]), fa, fb, 0.0);
}
)";
  const auto got = evaluate(gl, defs, n, [&](GLuint program) {
    const Set s{gl, program};
    s.i1("s_volume0", 0);
    s.i1("s_tables", 1);
    s.i1("s_exact", 1);
    s.f3("s_voxel_inv", glm::dvec3(1.0));
    s.f3("s_vmax", glm::dvec3(1.0));
    s.f1("s_texel[0]", 1.0);
    s.f4("s_mapped[0]", {0.0, 0.0, -1.0, 0.0});  // identity point map
    s.f1("u_tb", tb);
    for (std::size_t i = 0; i < values.size(); ++i) s.f1(element("u_value", i), values[i]);
  });
  for (std::size_t i = 0; i < values.size(); ++i) {
    ASSERT_NEAR(got[i].y, f(0), 1e-6);
    ASSERT_NEAR(got[i].z, f(tb), 1e-5);
    const double u = sample::iso_crossing(along, f(0), f(tb), values[i]);
    // glsl::kIsoBisections (8) halvings and the linear root in float: the bracket is 1/256 of
    // the step, the root's error about its square (1.5e-5 of the step) on this cubic plus
    // float's 1e-7; 5e-5 of the step is ample and still fails a missing halving.
    EXPECT_NEAR(got[i].x, u * tb, 5e-5 * tb) << values[i];
  }
}

// A channel of w voxels along x (one row, unit spacing) as a w x 1 x 1 R32F 3-D texture on
// texture unit `unit`; read in the shader (s_exact), as the GL methods do for exact filtering.
gl::Texture channel_texture(const gl::Api& gl, const std::vector<double>& values, int unit) {
  gl::Texture t = gl::Texture::create(gl);
  gl.ActiveTexture(static_cast<GLenum>(GL_TEXTURE0 + unit));
  gl.BindTexture(GL_TEXTURE_3D, t.id());
  gl.TexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  gl.TexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  std::vector<float> texels(values.begin(), values.end());
  gl.TexImage3D(GL_TEXTURE_3D, 0, GL_R32F, static_cast<GLsizei>(values.size()), 1, 1, 0, GL_RED,
                GL_FLOAT, texels.data());
  return t;
}

// The channel's value at x (linear between voxels, clamped at the ends; NaN spreads to the
// cells it touches), as the shader's exact() reads it.
double linear_at(const std::vector<double>& values, double x) {
  const double last = static_cast<double>(values.size() - 1);
  const double g = std::clamp(x, 0.0, last);
  const auto i = static_cast<std::size_t>(std::min(std::floor(g), std::max(last - 1.0, 0.0)));
  const double f = g - static_cast<double>(i);
  const double a = values[i], b = values[std::min(i + 1, values.size() - 1)];
  return f == 0.0 ? a + 0.0 * b : a + f * (b - a);  // 0·NaN is NaN, as mix() in GLSL
}

// Two channels along x; channel 0 has a NaN voxel (its neighbouring cells read NaN).
const std::vector<double> kChannel0 = {1.0, 5.0, kNaN, 2.0, -3.0, 0.5};
const std::vector<double> kChannel1 = {0.5, 0.25, 4.0, 8.0, 1e-3, 6.0};

// Sets the uniforms that make raw_<c>/field_<c> read channel_texture()s: channel c on unit
// `units[c]`, the tables on unit `tables_unit`, identity point maps.
void set_channels(const Set& s, const std::vector<int>& units, int tables_unit) {
  for (std::size_t c = 0; c < units.size(); ++c) {
    s.i1("s_volume" + std::to_string(c), units[c]);
    s.f1(element("s_texel", c), 1.0);
    s.f4(element("s_mapped", c), {0.0, 0.0, -1.0, 0.0});
  }
  s.i1("s_tables", tables_unit);
  s.i1("s_exact", 1);
  s.f3("s_voxel_inv", glm::dvec3(1.0));
  s.f3("s_vmax", {static_cast<double>(kChannel0.size() - 1), 0.0, 0.0});
}

TEST(SampleGlsl, RayValueMatchesProjectAdd) {
  IVIE_GL_CONTEXT_OR_SKIP(context, gl::Backend::automatic);
  const gl::Api& gl = context.gl();
  const gl::Texture t0 = channel_texture(gl, kChannel0, 0), t1 = channel_texture(gl, kChannel1, 2);
  // Samples (position, step length) along one ray: on voxels, between them, in the NaN cells, a
  // zero-length one (RayValue asks d > 0: neither form counts it as taken) and past the end.
  const std::vector<glm::dvec2> samples = {{0.0, 0.5}, {0.5, 1.0}, {1.25, 1.0}, {2.5, 0.75},
                                           {3.0, 0.0}, {3.7, 1.0}, {4.0, 0.25}, {7.0, 1.0}};
  const int n = static_cast<int>(samples.size());
  for (const Mode mode : {Mode::mip, Mode::minip, Mode::average}) {
    sample::glsl::Variant variant;
    variant.channels = 2;
    variant.mode = mode;
    const std::string defs =
        "#define TEST_N " + std::to_string(n) + "\n" + sample::glsl::source(variant) + R"(
uniform vec2 u_sample[TEST_N];  // x, step length
vec4 eval(int i) {
  vec2 ray[CHANNELS];
  project_init(ray);
  for (int k = 0; k < TEST_N; ++k) project_add(ray, vec3(u_sample[k].x, 0.0, 0.0), u_sample[k].y);
  return vec4(ray[0], ray[1]);
}
)";
    const auto got = evaluate(gl, defs, 1, [&](GLuint program) {
      const Set s{gl, program};
      set_channels(s, {0, 2}, 1);
      for (std::size_t k = 0; k < samples.size(); ++k)
        gl.Uniform2f(s.at(element("u_sample", k)), static_cast<float>(samples[k].x),
                     static_cast<float>(samples[k].y));
    });
    sample::RayValue cpu[2] = {{mode}, {mode}};
    for (const glm::dvec2& x : samples) {
      cpu[0].add(linear_at(kChannel0, x.x), x.y);
      cpu[1].add(linear_at(kChannel1, x.x), x.y);
    }
    for (int c = 0; c < 2; ++c) {
      // Sums of a few float products of order 10: 1e-5.
      EXPECT_NEAR(got[0][2 * c], cpu[c].value, 1e-5) << to_string(mode) << " channel " << c;
      EXPECT_NEAR(got[0][2 * c + 1], cpu[c].length, 1e-6) << to_string(mode) << " channel " << c;
    }
  }
}

TEST(SampleGlsl, MixerMatchesSampleComposite) {
  IVIE_GL_CONTEXT_OR_SKIP(context, gl::Backend::automatic);
  const gl::Api& gl = context.gl();
  const gl::Texture t0 = channel_texture(gl, kChannel0, 0), t1 = channel_texture(gl, kChannel1, 2);
  // Each channel's classified table: two entries over [lo, hi], linear between, clamped outside
  // (sample::Table with n = 2), as rows 0 and 3 of the tables texture (three rows a channel).
  struct Map {
    double lo, hi;
    glm::dvec4 a, b;
    glm::dvec4 at(double v) const {
      if (std::isnan(v)) return glm::dvec4(0.0);
      return glm::mix(a, b, std::clamp((v - lo) / (hi - lo), 0.0, 1.0));
    }
  };
  const Map maps[2] = {{-2.0, 6.0, {0.9, 0.1, 0.1, 0.0}, {0.9, 0.8, 0.1, 0.9}},
                       {0.0, 8.0, {0.1, 0.2, 1.0, 0.2}, {0.0, 1.0, 0.5, 1.0}}};
  std::vector<float> texels(2 * 6 * 4, 0.0f);
  for (int c = 0; c < 2; ++c)
    for (int k = 0; k < 4; ++k) {
      texels[static_cast<std::size_t>((3 * c * 2 + 0) * 4 + k)] = static_cast<float>(maps[c].a[k]);
      texels[static_cast<std::size_t>((3 * c * 2 + 1) * 4 + k)] = static_cast<float>(maps[c].b[k]);
    }
  gl::Texture tables = gl::Texture::create(gl);
  gl.ActiveTexture(GL_TEXTURE1);
  gl.BindTexture(GL_TEXTURE_2D, tables.id());
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  gl.TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, 2, 6, 0, GL_RGBA, GL_FLOAT, texels.data());
  // One sample per fragment: (position, step length), zero-length and NaN cells included.
  const std::vector<glm::dvec2> samples = {{0.0, 0.5}, {0.5, 1.0}, {1.5, 1.0},
                                           {2.0, 2.0}, {3.0, 0.0}, {3.0, 1e-4},
                                           {3.5, 3.0}, {5.0, 1.0}, {9.0, 0.25}};
  const int n = static_cast<int>(samples.size());
  sample::glsl::Variant variant;
  variant.channels = 2;
  const std::string defs =
      "#define TEST_N " + std::to_string(n) + "\n" + sample::glsl::source(variant) + R"(
uniform vec2 u_sample[TEST_N];  // x, step length
vec4 eval(int i) { return sample_composite(vec3(u_sample[i].x, 0.0, 0.0), u_sample[i].y); }
)";
  const auto got = evaluate(gl, defs, n, [&](GLuint program) {
    const Set s{gl, program};
    set_channels(s, {0, 2}, 1);
    for (int c = 0; c < 2; ++c)
      s.f4(element("s_class", static_cast<std::size_t>(c)),
           {maps[c].lo, maps[c].hi, 1.0, 1.0 / (maps[c].hi - maps[c].lo)});
    for (std::size_t k = 0; k < samples.size(); ++k)
      gl.Uniform2f(s.at(element("u_sample", k)), static_cast<float>(samples[k].x),
                   static_cast<float>(samples[k].y));
  });
  for (std::size_t i = 0; i < samples.size(); ++i) {
    sample::Mixer mix;
    const std::vector<double>* channels[2] = {&kChannel0, &kChannel1};
    for (int c = 0; c < 2; ++c) {
      const glm::dvec4 k = maps[c].at(linear_at(*channels[c], samples[i].x));
      if (!(k.a > 0)) continue;
      mix.add(glm::dvec3(k), sample::corrected_opacity(k.a, samples[i].y));
    }
    const glm::dvec4 want = mix.result();
    // Colours and opacities in [0, 1] from float tables and float opacity correction: 2e-6.
    for (int k = 0; k < 4; ++k)
      EXPECT_NEAR(got[i][k], want[k], 2e-6) << "sample " << i << " component " << k;
  }
}

}  // namespace
}  // namespace ivie
