// Headless GL: every backend that works here makes a 3.3 core context that really draws, contexts
// move between threads, RAII objects own exactly their names, shader errors carry the log.
// Depends on: renderer/gl, GoogleTest.
#include <gtest/gtest.h>

#include <array>
#include <cstdint>
#include <thread>
#include <vector>

#include "renderer/gl/objects.h"
#include "tests/gl/gl_test.h"

namespace ivie::gl {
namespace {

constexpr const char* kVertex = R"(#version 330 core
void main() {
  // One triangle covering the viewport, from the vertex id alone (no buffers).
  vec2 p = vec2(float((gl_VertexID & 1) * 4 - 1), float((gl_VertexID & 2) * 2 - 1));
  gl_Position = vec4(p, 0.0, 1.0);
})";

constexpr const char* kFragment = R"(#version 330 core
uniform vec4 u_color;
out vec4 out_color;
void main() { out_color = u_color; })";

// Draws `color` over a w x h RGBA8 target with a shader and returns the pixels read back: the
// whole path (program, vertex array, framebuffer, renderbuffer, readback) the renderers use.
std::vector<std::uint8_t> draw_color(const Api& gl, int w, int h, std::array<float, 4> color) {
  Renderbuffer rb = Renderbuffer::create(gl);
  gl.BindRenderbuffer(GL_RENDERBUFFER, rb.id());
  gl.RenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, w, h);
  Framebuffer fb = Framebuffer::create(gl);
  gl.BindFramebuffer(GL_FRAMEBUFFER, fb.id());
  gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, rb.id());
  EXPECT_EQ(gl.CheckFramebufferStatus(GL_FRAMEBUFFER), GLenum(GL_FRAMEBUFFER_COMPLETE));
  Program program = make_program(gl, kVertex, kFragment, "test");
  VertexArray vao = VertexArray::create(gl);
  gl.Viewport(0, 0, w, h);
  gl.ClearColor(0, 0, 0, 0);
  gl.Clear(GL_COLOR_BUFFER_BIT);
  gl.UseProgram(program.id());
  gl.Uniform4f(gl.GetUniformLocation(program.id(), "u_color"), color[0], color[1], color[2],
               color[3]);
  gl.BindVertexArray(vao.id());
  gl.DrawArrays(GL_TRIANGLES, 0, 3);
  std::vector<std::uint8_t> px(static_cast<std::size_t>(w) * h * 4);
  gl.ReadPixels(0, 0, w, h, GL_RGBA, GL_UNSIGNED_BYTE, px.data());
  check_error(gl, "draw_color");
  gl.BindFramebuffer(GL_FRAMEBUFFER, 0);
  return px;
}

// Every pixel must be exactly the colour: 0, 0.2, 0.6, 1 are 0, 51, 153, 255 in 8 bits with no
// rounding ambiguity (x * 255 is an integer), so any difference is a real fault.
void expect_drawn(const Api& gl) {
  const auto px = draw_color(gl, 8, 4, {0.2f, 0.6f, 1.0f, 0.0f});
  for (std::size_t i = 0; i < px.size(); i += 4) {
    ASSERT_EQ(px[i + 0], 51) << "pixel " << i / 4;
    ASSERT_EQ(px[i + 1], 153) << "pixel " << i / 4;
    ASSERT_EQ(px[i + 2], 255) << "pixel " << i / 4;
    ASSERT_EQ(px[i + 3], 0) << "pixel " << i / 4;
  }
}

TEST(GlBackend, NamesRoundTrip) {
  for (Backend b :
       {Backend::automatic, Backend::egl_device, Backend::egl_surfaceless, Backend::osmesa})
    EXPECT_EQ(parse_backend(to_string(b)), b);
  try {
    parse_backend("glx");
    FAIL() << "glx is not a backend";
  } catch (const UserError& e) {
    EXPECT_EQ(e.field(), "gl");
    EXPECT_NE(std::string(e.what()).find("glx"), std::string::npos);
  }
}

class GlEachBackend : public ::testing::TestWithParam<Backend> {};

TEST_P(GlEachBackend, MakesA33CoreContextThatDraws) {
  IVIE_GL_CONTEXT_OR_SKIP(ctx, GetParam());
  EXPECT_EQ(ctx.backend(), GetParam());
  EXPECT_FALSE(ctx.renderer().empty());
  GLint major = 0, minor = 0, profile = 0;
  ctx.gl().GetIntegerv(GL_MAJOR_VERSION, &major);
  ctx.gl().GetIntegerv(GL_MINOR_VERSION, &minor);
  ctx.gl().GetIntegerv(GL_CONTEXT_PROFILE_MASK, &profile);
  EXPECT_GE(major * 10 + minor, 33) << ctx.version();
  EXPECT_TRUE(profile & GL_CONTEXT_CORE_PROFILE_BIT) << "not a core profile: " << ctx.version();
  expect_drawn(ctx.gl());
  std::cout << "[ info ] " << to_string(ctx.backend()) << ": " << ctx.renderer() << " | "
            << ctx.version() << "\n";
}

INSTANTIATE_TEST_SUITE_P(Backends, GlEachBackend,
                         ::testing::Values(Backend::egl_surfaceless, Backend::osmesa),
                         [](const auto& info) { return std::string(to_string(info.param)); });

// The device platform must never hand back Mesa's software device: that is the next step's job.
TEST(GlBackend, DeviceIsARealGpuOrNoGl) {
  try {
    Context ctx = Context::create(Backend::egl_device);
    EXPECT_EQ(ctx.renderer().find("llvmpipe"), std::string::npos) << ctx.renderer();
    expect_drawn(ctx.gl());
  } catch (const UserError& e) {
    EXPECT_EQ(e.code(), "no_gl");
    EXPECT_NE(std::string(e.what()).find("egl_device"), std::string::npos) << e.what();
    GTEST_SKIP() << "no GPU here: " << e.what();
  }
}

TEST(GlBackend, AutomaticReportsWhatItGot) {
  IVIE_GL_CONTEXT_OR_SKIP(ctx, Backend::automatic);
  EXPECT_NE(ctx.backend(), Backend::automatic);
  expect_drawn(ctx.gl());
}

TEST(GlContext, MovesKeepTheTableValid) {
  IVIE_GL_CONTEXT_OR_SKIP(ctx, Backend::egl_surfaceless);
  const Api* table = &ctx.gl();
  Context moved = std::move(ctx);
  EXPECT_EQ(&moved.gl(), table);
  expect_drawn(moved.gl());
}

TEST(GlContext, MadeAndUsedOnAWorkerThread) {
  std::string why;
  bool drawn = false;
  std::thread worker([&] {
    auto ctx = test::try_context(Backend::egl_surfaceless, why);
    if (!ctx) return;
    expect_drawn(ctx->gl());
    drawn = !::testing::Test::HasFailure();
  });
  worker.join();
  if (!why.empty()) GTEST_SKIP() << why;
  EXPECT_TRUE(drawn);
}

TEST(GlContext, HandedToAnotherThreadAndBack) {
  IVIE_GL_CONTEXT_OR_SKIP(ctx, Backend::egl_surfaceless);
  ctx.release_current();
  std::thread worker([&] {
    ctx.make_current();
    expect_drawn(ctx.gl());
    ctx.release_current();
  });
  worker.join();
  ctx.make_current();
  expect_drawn(ctx.gl());
}

TEST(GlContext, TwoThreadsRenderAtOnce) {
  std::string why;
  auto a = test::try_context(Backend::egl_surfaceless, why);
  if (!a) GTEST_SKIP() << why;
  a->release_current();
  auto run = [](Context& ctx, float g) {
    ctx.make_current();
    for (int i = 0; i < 20; ++i) {
      const auto px = draw_color(ctx.gl(), 16, 16, {0.0f, g, 0.0f, 1.0f});
      EXPECT_EQ(px[1], static_cast<std::uint8_t>(g * 255.0f));
    }
    ctx.release_current();
  };
  std::thread t1([&] { run(*a, 0.2f); });
  std::thread t2([&] {
    std::string why2;
    auto b = test::try_context(Backend::egl_surfaceless, why2);
    ASSERT_TRUE(b) << why2;
    b->release_current();
    run(*b, 0.6f);
    b->make_current();  // destroyed current on its own thread
  });
  t1.join();
  t2.join();
  a->make_current();
}

TEST(GlContext, EglAndOsmesaInOneProcess) {
  IVIE_GL_CONTEXT_OR_SKIP(egl, Backend::egl_surfaceless);
  expect_drawn(egl.gl());
  IVIE_GL_CONTEXT_OR_SKIP(osmesa, Backend::osmesa);
  expect_drawn(osmesa.gl());
  egl.make_current();
  expect_drawn(egl.gl());
  osmesa.make_current();
  expect_drawn(osmesa.gl());
}

// ---- RAII objects ------------------------------------------------------------------------

TEST(GlObjects, EmptyObjectsNeedNoGl) {
  // No context exists in this test: nothing here may call GL (a call would crash through a null
  // table pointer).
  Texture t;
  EXPECT_FALSE(t);
  EXPECT_EQ(t.id(), 0u);
  Texture moved = std::move(t);
  EXPECT_FALSE(moved);
  moved.reset();
  EXPECT_EQ(moved.release(), 0u);
  Program p;
  Framebuffer f;
  Renderbuffer r;
  Buffer b;
  VertexArray v;
  Shader s;
  EXPECT_FALSE(p || f || r || b || v || s);
}

TEST(GlObjects, MoveTransfersOwnershipAndDestructorDeletes) {
  IVIE_GL_CONTEXT_OR_SKIP(ctx, Backend::egl_surfaceless);
  const Api& gl = ctx.gl();
  GLuint id = 0;
  {
    Texture a = Texture::create(gl);
    id = a.id();
    ASSERT_NE(id, 0u);
    gl.BindTexture(GL_TEXTURE_2D, id);  // a name becomes a texture object once bound
    EXPECT_TRUE(gl.IsTexture(id));
    Texture b = std::move(a);
    EXPECT_FALSE(a);
    EXPECT_EQ(b.id(), id);
    Texture c;
    c = std::move(b);
    EXPECT_EQ(c.id(), id);
    EXPECT_TRUE(gl.IsTexture(id));
  }
  EXPECT_FALSE(gl.IsTexture(id));

  // Assigning over a live object deletes what it held.
  Buffer first = Buffer::create(gl), second = Buffer::create(gl);
  gl.BindBuffer(GL_ARRAY_BUFFER, first.id());
  gl.BindBuffer(GL_ARRAY_BUFFER, second.id());
  gl.BindBuffer(GL_ARRAY_BUFFER, 0);
  const GLuint first_id = first.id();
  first = std::move(second);
  EXPECT_FALSE(gl.IsBuffer(first_id));
  EXPECT_TRUE(gl.IsBuffer(first.id()));
}

TEST(GlObjects, ReleaseAndAdopt) {
  IVIE_GL_CONTEXT_OR_SKIP(ctx, Backend::egl_surfaceless);
  const Api& gl = ctx.gl();
  GLuint id = 0;
  {
    Framebuffer f = Framebuffer::create(gl);
    gl.BindFramebuffer(GL_FRAMEBUFFER, f.id());
    gl.BindFramebuffer(GL_FRAMEBUFFER, 0);
    id = f.release();
    EXPECT_FALSE(f);
  }
  EXPECT_TRUE(gl.IsFramebuffer(id)) << "release() must not delete";
  { Framebuffer adopted = Framebuffer::adopt(gl, id); }
  EXPECT_FALSE(gl.IsFramebuffer(id)) << "an adopted id is deleted with its owner";
}

TEST(GlObjects, ProgramOutlivesItsShaders) {
  IVIE_GL_CONTEXT_OR_SKIP(ctx, Backend::egl_surfaceless);
  const Api& gl = ctx.gl();
  Program p;
  {
    Shader vs = compile_shader(gl, GL_VERTEX_SHADER, kVertex, "vs");
    Shader fs = compile_shader(gl, GL_FRAGMENT_SHADER, kFragment, "fs");
    p = link_program(gl, vs, fs, "p");
  }
  EXPECT_TRUE(gl.IsProgram(p.id()));
  expect_drawn(gl);
}

TEST(GlObjects, CompileErrorCarriesTheLog) {
  IVIE_GL_CONTEXT_OR_SKIP(ctx, Backend::egl_surfaceless);
  try {
    compile_shader(ctx.gl(), GL_FRAGMENT_SHADER,
                   "#version 330 core\nout vec4 out_color;\nvoid main() { out_color = oops; }\n",
                   "broken");
    FAIL() << "an undeclared identifier compiled";
  } catch (const ShaderError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("broken"), std::string::npos) << what;
    EXPECT_NE(what.find("fragment"), std::string::npos) << what;
    EXPECT_NE(what.find("oops"), std::string::npos) << "the driver's log is missing: " << what;
  }
}

TEST(GlObjects, LinkErrorCarriesTheLog) {
  IVIE_GL_CONTEXT_OR_SKIP(ctx, Backend::egl_surfaceless);
  // Compiles (a prototype is a declaration) but cannot link (no stage defines it).
  const char* fs =
      "#version 330 core\nfloat v_missing();\nout vec4 out_color;\n"
      "void main() { out_color = vec4(v_missing()); }\n";
  try {
    make_program(ctx.gl(), kVertex, fs, "unlinked");
    FAIL() << "a call of an undefined function linked";
  } catch (const ShaderError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("does not link"), std::string::npos) << what;
    EXPECT_NE(what.find("v_missing"), std::string::npos) << "the driver's log is missing: " << what;
  }
}

TEST(GlObjects, CheckErrorThrowsAndClears) {
  IVIE_GL_CONTEXT_OR_SKIP(ctx, Backend::egl_surfaceless);
  const Api& gl = ctx.gl();
  EXPECT_NO_THROW(check_error(gl, "clean"));
  gl.Enable(0xFFFF);  // GL_INVALID_ENUM
  EXPECT_THROW(check_error(gl, "bad enum"), std::runtime_error);
  EXPECT_EQ(gl.GetError(), GLenum(GL_NO_ERROR));
}

}  // namespace
}  // namespace ivie::gl
