// slices3d: per frame, planes perpendicular to the camera's forward direction, evenly spaced in
// depth, each clipped to the render box on the CPU and drawn front to back into an RGBA32F
// target; a last pass blends the background under and writes RGBA8.
// Depends on: renderer/gl, renderer/core, renderer/volume, renderer/shearwarp (classification).
#include "renderer/slices3d/slices3d.h"

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cmath>
#include <glm/gtc/matrix_transform.hpp>
#include <string>
#include <utility>
#include <vector>

#include "renderer/core/clock.h"
#include "renderer/core/errors.h"
#include "renderer/gl/objects.h"
#include "renderer/gl/volume_texture.h"
#include "renderer/shearwarp/classify.h"

namespace ivie {

namespace {

using Clock = std::chrono::steady_clock;

// A plane's cross-section of the box, in world coordinates, projected with the camera's matrices
// (clip y flipped so target row 0 is the image's top row).
constexpr const char* kPlane = R"(#version 330 core
layout(location = 0) in vec3 a_pos;
uniform mat4 u_mvp;
out vec3 v_x;
void main() {
  v_x = a_pos;
  gl_Position = u_mvp * vec4(a_pos, 1.0);
}
)";

// Planes lie a depth dz apart along forward; the pixel's ray crosses a slab of thickness dz over
// a length dz / cos(ray, forward) (orthographic: dz).
constexpr const char* kSlice = R"(#version 330 core
uniform sampler3D u_volume;
uniform sampler1D u_lut;     // composite: colour and opacity per unit distance
uniform sampler1D u_mapped;  // mip: point-mapped value per entry
uniform bool u_mip, u_perspective;
uniform vec3 u_eye, u_forward;
uniform float u_dz;
uniform vec3 u_tc_scale, u_tc_offset;  // texel centres on the voxels
uniform float u_value_scale;           // texel -> data units
uniform float u_q_lo, u_q_scale;       // table entry of value v: round((v - lo) * scale)
uniform int u_lut_n;
uniform float u_inv_unit;
in vec3 v_x;
out vec4 out_color;

void main() {
  float v = texture(u_volume, v_x * u_tc_scale + u_tc_offset).r * u_value_scale;
  int e = clamp(int(floor((v - u_q_lo) * u_q_scale + 0.5)), 0, u_lut_n - 1);
  if (u_mip) {
    out_color = vec4(texelFetch(u_mapped, e, 0).r, 0.0, 0.0, 0.0);
    return;
  }
  vec4 c = texelFetch(u_lut, e, 0);
  if (c.a <= 0.0) discard;
  vec3 r = v_x - u_eye;
  float len = u_perspective ? u_dz * length(r) / dot(r, u_forward) : u_dz;
  // The contract's correction for the length of this slab along the pixel's ray.
  float a = c.a >= 1.0 ? 1.0 : 1.0 - exp2(len * u_inv_unit * log2(1.0 - c.a));
  out_color = vec4(a * c.rgb, a);  // blended under what is in front: (1 - A_dst)
}
)";

// The accumulated colour (composite) or maximum (mip) to RGBA8 with the background under it.
constexpr const char* kFinish = R"(#version 330 core
uniform sampler2D u_accum;
uniform sampler1D u_mip_lut;  // mip: the colour map over the mapped range
uniform bool u_mip;
uniform float u_mip_lo, u_mip_scale;
uniform int u_lut_n;
uniform vec3 u_background;
out vec4 out_color;
void main() {
  vec4 acc = texelFetch(u_accum, ivec2(gl_FragCoord.xy), 0);
  if (u_mip) {
    if (acc.r < -1e29) {  // no plane reached this pixel
      out_color = vec4(u_background, 1.0);
      return;
    }
    int k = clamp(int(floor((acc.r - u_mip_lo) * u_mip_scale + 0.5)), 0, u_lut_n - 1);
    vec4 c = texelFetch(u_mip_lut, k, 0);
    out_color = vec4(c.a * c.rgb + (1.0 - c.a) * u_background, 1.0);
    return;
  }
  out_color = vec4(acc.rgb + (1.0 - acc.a) * u_background, 1.0);
}
)";

// A render target of `internal` format and its framebuffer.
struct Target {
  gl::Texture tex;
  gl::Framebuffer fb;
};

Target make_target(const gl::Api& gl, GLenum internal, GLenum type, int w, int h) {
  Target t{gl::nearest_texture(gl, GL_TEXTURE_2D), gl::Framebuffer::create(gl)};
  gl.TexImage2D(GL_TEXTURE_2D, 0, static_cast<GLint>(internal), w, h, 0, GL_RGBA, type, nullptr);
  gl.BindFramebuffer(GL_FRAMEBUFFER, t.fb.id());
  gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, t.tex.id(), 0);
  if (gl.CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    throw std::runtime_error("Slices3dRenderer: a render target is not complete");
  gl.BindFramebuffer(GL_FRAMEBUFFER, 0);
  return t;
}

// The box's corner c (bit a of c: hi on axis a).
glm::dvec3 corner(const Box& box, int c) {
  return {(c & 1) ? box.hi.x : box.lo.x, (c & 2) ? box.hi.y : box.lo.y,
          (c & 4) ? box.hi.z : box.lo.z};
}

// Triangles (x, y, z per vertex, world units) covering the box's cross-sections with the planes
// dot(x - eye, forward) = z0 + k dz, k = 0 .. n-1, front plane first: each section is a convex
// 3- to 6-gon, fanned after sorting its edge crossings by angle, so only the box's pixels are
// shaded.
std::vector<float> plane_triangles(const Box& box, const glm::dvec3& eye, const glm::dvec3& fwd,
                                   double z0, double dz, int n) {
  const glm::dvec3 side = std::abs(fwd.x) < 0.9 ? glm::dvec3(1, 0, 0) : glm::dvec3(0, 1, 0);
  const glm::dvec3 u = glm::normalize(glm::cross(fwd, side)), v = glm::cross(fwd, u);
  double depth[8];
  for (int c = 0; c < 8; ++c) depth[c] = glm::dot(corner(box, c) - eye, fwd);
  std::vector<float> out;
  out.reserve(static_cast<std::size_t>(n) * 36);
  std::vector<std::pair<double, glm::dvec3>> ring;
  for (int k = 0; k < n; ++k) {
    const double z = z0 + k * dz;
    ring.clear();
    glm::dvec3 mean(0.0);
    for (int c = 0; c < 8; ++c)
      for (int bit = 1; bit < 8; bit <<= 1) {
        const int d = c | bit;  // the edge from c to c with this bit set
        if ((c & bit) || (depth[c] - z) * (depth[d] - z) > 0 || depth[c] == depth[d]) continue;
        const double t = std::clamp((z - depth[c]) / (depth[d] - depth[c]), 0.0, 1.0);
        const glm::dvec3 x = corner(box, c) + t * (corner(box, d) - corner(box, c));
        ring.push_back({0.0, x});
        mean += x;
      }
    if (ring.size() < 3) continue;
    mean /= static_cast<double>(ring.size());
    for (auto& [angle, x] : ring) angle = std::atan2(glm::dot(x - mean, v), glm::dot(x - mean, u));
    std::sort(ring.begin(), ring.end(),
              [](const auto& a, const auto& b) { return a.first < b.first; });
    for (std::size_t i = 1; i + 1 < ring.size(); ++i)
      for (const glm::dvec3& x : {ring[0].second, ring[i].second, ring[i + 1].second})
        for (int a = 0; a < 3; ++a) out.push_back(static_cast<float>(x[a]));
  }
  return out;
}

}  // namespace

struct Slices3dRenderer::State {
  gl::Context& context;
  const gl::Api& gl;
  Slices3dOptions options;
  Slices3dStats stats;
  gl::Program slice, finish;
  gl::VertexArray fullscreen_vao, plane_vao;
  gl::Buffer plane_vbo;
  int width = 0, height = 0;
  Target accum, out;
  std::uint64_t volume_id = 0;
  gl::Texture volume;
  gl::ClassTables tables;

  State(gl::Context& c, Slices3dOptions o) : context(c), gl(c.gl()), options(o) {}

  void ensure_targets(int w, int h);
  void upload_field(const Field& f);
};

void Slices3dRenderer::State::ensure_targets(int w, int h) {
  if (w == width && h == height) return;
  gl::check_image_size(gl, w, h);
  accum = make_target(gl, GL_RGBA32F, GL_FLOAT, w, h);
  out = make_target(gl, GL_RGBA8, GL_UNSIGNED_BYTE, w, h);
  width = w, height = h;
}

void Slices3dRenderer::State::upload_field(const Field& f) {
  if (volume && volume_id == f.id) return;
  volume = gl::upload_volume(gl, f, "volume");
  volume_id = f.id;
  ++stats.texture_uploads;
}

Slices3dRenderer::Slices3dRenderer(gl::Context& context, Slices3dOptions options)
    : s_(std::make_unique<State>(context, options)) {
  const gl::Api& gl = s_->gl;
  s_->slice = gl::make_program(gl, kPlane, kSlice, "slices3d slice");
  s_->finish = gl::make_program(gl, gl::kFullscreenVertex, kFinish, "slices3d finish");
  s_->fullscreen_vao = gl::VertexArray::create(gl);
  s_->plane_vao = gl::VertexArray::create(gl);
  s_->plane_vbo = gl::Buffer::create(gl);
  gl.BindVertexArray(s_->plane_vao.id());
  gl.BindBuffer(GL_ARRAY_BUFFER, s_->plane_vbo.id());
  gl.EnableVertexAttribArray(0);
  gl.VertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 3 * sizeof(float), nullptr);
  gl.BindVertexArray(0);
}

Slices3dRenderer::~Slices3dRenderer() = default;

std::string Slices3dRenderer::device() const { return s_->context.renderer(); }
const Slices3dStats& Slices3dRenderer::stats() const { return s_->stats; }

RenderResult Slices3dRenderer::render(const RenderInput& input, const RenderParams& p) {
  const auto start = Clock::now();
  assert(input.field && input.field->voxel_count() > 0 && "Slices3dRenderer::render(): no field");
  assert(p.width > 0 && p.height > 0 && "Slices3dRenderer::render(): empty image");
  assert(s_->options.table_size >= 2 && "Slices3dRenderer::render(): options");
  if (p.mode != Mode::composite && p.mode != Mode::mip)
    throw UserError(
        "unsupported", "render.mode",
        std::string("render.mode: slices3d renders composite and mip, not ") + to_string(p.mode));
  State& s = *s_;
  const gl::Api& gl = s.gl;
  s.context.make_current();
  const Field& f = *input.field;
  s.ensure_targets(p.width, p.height);
  s.upload_field(f);
  const bool mip = p.mode == Mode::mip;

  const shearwarp::Quantizer q = shearwarp::make_quantizer(f, s.options.table_size);
  shearwarp::Table table = shearwarp::make_table(f, p, q);
  s.tables.upload(gl, std::move(table.rgba), table.mapped, p.colormap, q.n, mip);
  const double mip_lo = s.tables.mip_lo, mip_hi = s.tables.mip_hi;

  // The planes: evenly spaced over the box's depth range along forward, clipped at depth 0 (the
  // eye, or the image plane through it, where orthographic rays start), each at the middle of its
  // slab like the reference's midpoint samples.
  const CameraRays rays(p.camera, p.width, p.height);
  const glm::dvec3 fwd = rays.forward();
  const Box box = render_box(f);
  const glm::dvec3 eye = p.camera.eye;
  double zmin = 1e300, zmax = -1e300;
  for (int c = 0; c < 8; ++c) {
    const double z = glm::dot(corner(box, c) - eye, fwd);
    zmin = std::min(zmin, z), zmax = std::max(zmax, z);
  }
  const double extent = zmax - zmin;
  const double spacing = p.slices > 0 ? extent / p.slices : f.unit();
  const double z_first = std::max(zmin, 0.0);
  const int planes =
      zmax > z_first ? std::max(1, static_cast<int>(std::ceil((zmax - z_first) / spacing - 1e-9)))
                     : 0;
  const double dz = planes > 0 ? (zmax - z_first) / planes : spacing;
  const std::vector<float> triangles =
      plane_triangles(box, eye, fwd, z_first + 0.5 * dz, dz, planes);

  const GLuint prog = s.slice.id();
  gl.UseProgram(prog);
  auto loc = [&](GLuint pr, const char* name) { return gl.GetUniformLocation(pr, name); };
  auto real = [&](const char* name, double v) {
    gl.Uniform1f(loc(prog, name), static_cast<float>(v));
  };
  auto vec3 = [&](const char* name, const glm::dvec3& v) {
    gl.Uniform3f(loc(prog, name), static_cast<float>(v.x), static_cast<float>(v.y),
                 static_cast<float>(v.z));
  };
  // Near and far enclose every plane (the nearest lies half a spacing beyond depth 0).
  const glm::dmat4 flip = glm::scale(glm::dmat4(1.0), glm::dvec3(1, -1, 1));
  const glm::mat4 mvp(flip * rays.projection_matrix(0.25 * dz, zmax + dz) * rays.view_matrix());
  gl.UniformMatrix4fv(loc(prog, "u_mvp"), 1, GL_FALSE, &mvp[0][0]);
  gl.Uniform1i(loc(prog, "u_perspective"), p.camera.projection == Projection::perspective);
  gl.Uniform1i(loc(prog, "u_mip"), mip ? 1 : 0);
  vec3("u_eye", eye), vec3("u_forward", fwd);
  real("u_dz", dz);
  glm::dvec3 tc_scale, tc_offset;
  for (int a = 0; a < 3; ++a) {
    const auto n = static_cast<double>(f.dims[a]);
    tc_scale[a] = 1.0 / (f.spacing[a] * n);
    tc_offset[a] = 0.5 / n;
  }
  vec3("u_tc_scale", tc_scale), vec3("u_tc_offset", tc_offset);
  real("u_value_scale", gl::texel_scale(f.type));
  real("u_q_lo", q.lo), real("u_q_scale", q.scale);
  gl.Uniform1i(loc(prog, "u_lut_n"), q.n);
  real("u_inv_unit", 1.0 / f.unit());
  const struct {
    const char* name;
    GLenum target;
    const gl::Texture& tex;
  } units[] = {{"u_volume", GL_TEXTURE_3D, s.volume},
               {"u_lut", GL_TEXTURE_1D, s.tables.lut},
               {"u_mapped", GL_TEXTURE_1D, s.tables.mapped}};
  for (int i = 0; i < 3; ++i) {
    gl.Uniform1i(loc(prog, units[i].name), i);
    gl.ActiveTexture(static_cast<GLenum>(GL_TEXTURE0 + i));
    gl.BindTexture(units[i].target, units[i].tex.id());
  }

  gl.BindFramebuffer(GL_FRAMEBUFFER, s.accum.fb.id());
  gl.Viewport(0, 0, p.width, p.height);
  const float clear[4] = {mip ? -1e30f : 0.0f, 0.0f, 0.0f, 0.0f};
  gl.ClearBufferfv(GL_COLOR, 0, clear);
  gl.Enable(GL_BLEND);
  if (mip) {
    gl.BlendEquation(GL_MAX);
  } else {
    // Front to back: what is already there (A_dst) hides (1 - A_dst) of the new plane.
    gl.BlendEquation(GL_FUNC_ADD);
    gl.BlendFunc(GL_ONE_MINUS_DST_ALPHA, GL_ONE);
  }
  if (!triangles.empty()) {
    gl.BindBuffer(GL_ARRAY_BUFFER, s.plane_vbo.id());
    gl.BufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(triangles.size() * sizeof(float)),
                  triangles.data(), GL_STREAM_DRAW);
    gl.BindVertexArray(s.plane_vao.id());
    gl.DrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(triangles.size() / 3));
  }
  gl.Disable(GL_BLEND);
  gl.BlendEquation(GL_FUNC_ADD);

  const GLuint fin = s.finish.id();
  gl.UseProgram(fin);
  gl.Uniform1i(loc(fin, "u_accum"), 0);
  gl.Uniform1i(loc(fin, "u_mip_lut"), 1);
  gl.Uniform1i(loc(fin, "u_mip"), mip ? 1 : 0);
  gl.Uniform1f(loc(fin, "u_mip_lo"), static_cast<float>(mip_lo));
  gl.Uniform1f(loc(fin, "u_mip_scale"), static_cast<float>((q.n - 1) / (mip_hi - mip_lo)));
  gl.Uniform1i(loc(fin, "u_lut_n"), q.n);
  gl.Uniform3f(loc(fin, "u_background"), static_cast<float>(p.background.x),
               static_cast<float>(p.background.y), static_cast<float>(p.background.z));
  gl.ActiveTexture(GL_TEXTURE0);
  gl.BindTexture(GL_TEXTURE_2D, s.accum.tex.id());
  gl.ActiveTexture(GL_TEXTURE1);
  gl.BindTexture(GL_TEXTURE_1D, s.tables.mip_lut.id());
  gl.ActiveTexture(GL_TEXTURE0);
  gl.BindFramebuffer(GL_FRAMEBUFFER, s.out.fb.id());
  gl.BindVertexArray(s.fullscreen_vao.id());
  gl.DrawArrays(GL_TRIANGLES, 0, 3);
  gl.Finish();

  RenderResult result;
  result.readback_ms =
      gl::read_rgba8(gl, p.width, p.height, result.image, "Slices3dRenderer::render()");
  result.slices = planes;
  result.render_ms = ms_since(start);
  return result;
}

}  // namespace ivie
