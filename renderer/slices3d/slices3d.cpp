// slices3d: per frame, planes perpendicular to the camera's forward direction, evenly spaced in
// depth (the footprint rule, at least 16 through the box's thinnest side), cut on the CPU to the
// render box narrowed to the clip box and drawn front to back, in pieces that poll cancellation,
// into an RGBA32F target through the shared GLSL sample model (shading from gradient textures
// where the point maps are the identity); a last pass blends the background under (or combines
// the projected channels) and writes RGBA8.
// Depends on: renderer/gl (objects, pieces, sample binding, volume textures), renderer/sample
// (tables, GLSL), renderer/methods, renderer/core, renderer/volume.
#include "renderer/slices3d/slices3d.h"

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cmath>
#include <glm/gtc/matrix_transform.hpp>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "renderer/core/clock.h"
#include "renderer/gl/objects.h"
#include "renderer/gl/pieces.h"
#include "renderer/gl/sample_binding.h"
#include "renderer/gl/volume_texture.h"
#include "renderer/methods/methods.h"
#include "renderer/sample/glsl.h"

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

// What slices3d adds to the shared sample model (renderer/sample/glsl.h): the samples lie on
// planes a depth dz apart along forward; the pixel's ray crosses a slab of thickness dz over a
// length dz / cos(ray, forward) (orthographic: dz). Composite writes the mixed sample
// premultiplied (blended front to back); the projection modes write project_pack()'s pairs.
constexpr const char* kSlice = R"(
uniform vec3 u_eye, u_forward;
uniform float u_dz, u_inv_unit;
in vec3 v_x;
out vec4 out_color;

void main() {
  if (!clip_keeps(v_x)) discard;
  vec3 r = v_x - u_eye;
  float len = (s_perspective ? u_dz * length(r) / dot(r, u_forward) : u_dz) * u_inv_unit;
#ifdef PROJECTION
  out_color = project_pack(v_x, len);
#else
  vec4 c = sample_composite(v_x, len);
  if (c.a <= 0.0) discard;
  out_color = vec4(c.a * c.rgb, c.a);  // blended under what is in front: (1 - A_dst)
#endif
}
)";

// The accumulation to RGBA8 with the background under it (slice_pixel(): composite as
// blended, projections through project_color(), the channels' colours added).
constexpr const char* kFinish = R"(
uniform sampler2D u_accum;
uniform vec3 u_background;
out vec4 out_color;
void main() {
  vec4 acc = texelFetch(u_accum, ivec2(gl_FragCoord.xy), 0);
  out_color = vec4(slice_pixel(acc, u_background), 1.0);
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
  // By sample::glsl::Variant::key(): the slice pass and the finish pass of that variant.
  std::map<int, std::pair<gl::Program, gl::Program>> programs;
  gl::VertexArray fullscreen_vao, plane_vao;
  gl::Buffer plane_vbo;
  int width = 0, height = 0;
  Target accum, out;
  gl::FieldTextures fields{4};
  gl::SampleBinding binding;

  State(gl::Context& c, Slices3dOptions o) : context(c), gl(c.gl()), options(o) {}

  void ensure_targets(int w, int h);
  const std::pair<gl::Program, gl::Program>& program(const sample::glsl::Variant& v);
};

void Slices3dRenderer::State::ensure_targets(int w, int h) {
  if (w == width && h == height) return;
  gl::check_image_size(gl, w, h);
  accum = make_target(gl, GL_RGBA32F, GL_FLOAT, w, h);
  out = make_target(gl, GL_RGBA8, GL_UNSIGNED_BYTE, w, h);
  width = w, height = h;
}

const std::pair<gl::Program, gl::Program>& Slices3dRenderer::State::program(
    const sample::glsl::Variant& v) {
  auto it = programs.find(v.key());
  if (it == programs.end()) {
    const std::string model = std::string("#version 330 core\n") + sample::glsl::source(v);
    it = programs
             .emplace(v.key(),
                      std::pair{gl::make_program(gl, kPlane, model + kSlice, "slices3d slice"),
                                gl::make_program(gl, gl::kFullscreenVertex, model + kFinish,
                                                 "slices3d finish")})
             .first;
  }
  return it->second;
}

Slices3dRenderer::Slices3dRenderer(gl::Context& context, Slices3dOptions options)
    : s_(std::make_unique<State>(context, options)) {
  const gl::Api& gl = s_->gl;
  s_->program({});  // compiles the default variant now: a broken shader fails at construction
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
  assert(s_->options.table_size >= 2 && "Slices3dRenderer::render(): options");
  // Planes at fixed depths find no iso-surface crossings; the projection modes keep (value,
  // flag) of two channels in one RGBA32F target.
  assert(methods::renderable(methods::Id::slices3d, input, p) &&
         "Slices3dRenderer::render(): a frame methods::renderable() refuses");
  const std::vector<ChannelView> channels = channel_views(input, p);
  const bool projection = sample::is_projection(p.mode);
  sample::glsl::check_channels(channels.size());
  State& s = *s_;
  const gl::Api& gl = s.gl;
  s.context.make_current();
  const Field& f = *channels.front().field;
  s.ensure_targets(p.width, p.height);
  const auto [volumes, tables, texel_scales] =
      gl::channel_textures(gl, s.fields, channels, p, s.options.table_size);
  const bool boundary = p.mode == Mode::boundary;
  const GLuint gradient = boundary ? s.fields.get(gl, *input.gradient, "gradient").id() : 0;
  // Shading reads precomputed gradients where they equal the on-the-fly differences (identity
  // point maps): on llvmpipe (256², 128x128x96, 1-4 channels) a shaded frame costs 1.4-2.1x
  // the unshaded one that way, 3.4-5.4x on the fly (docs/methods.md). Iso-surfaces shade once
  // per hit: on the fly.
  const bool shading = p.shading.enabled;
  const bool gradient_textures =
      shading && s.options.gradient_textures &&
      std::all_of(channels.begin(), channels.end(),
                  [](const ChannelView& ch) { return ch.point_map->identity(); });
  const sample::glsl::Variant variant{static_cast<int>(channels.size()), p.mode, shading,
                                      sample::glsl::Fetch::texture3d, gradient_textures};
  std::vector<GLuint> gradients;
  if (gradient_textures)
    for (const ChannelView& ch : channels)
      gradients.push_back(s.fields.gradient(gl, *ch.field).id());
  s.stats.texture_uploads = s.fields.uploads();
  const auto& [slice_prog, finish_prog] = s.program(variant);
  const std::vector<sample::glsl::Uniform> uniforms =
      sample::glsl::uniforms(variant, channels, tables, texel_scales, p, input.gradient.get(),
                             input.gradient ? gl::texel_scale(input.gradient->type) : 1.0);
  const sample::glsl::TableImage table_image = sample::glsl::table_image(tables);

  // The planes: evenly spaced over the depth range along forward of the render box (narrowed to
  // the clip box: what is clipped away is not drawn), clipped at depth 0 (the eye, or the image
  // plane through it, where orthographic rays start), each at the middle of its slab like the
  // reference's midpoint samples.
  const CameraRays rays(p.camera, p.width, p.height);
  const glm::dvec3 fwd = rays.forward();
  Box box = render_box(f);
  if (p.clip.box) box = {glm::max(box.lo, p.clip.box->lo), glm::min(box.hi, p.clip.box->hi)};
  const bool empty = glm::any(glm::greaterThan(box.lo, box.hi));
  const glm::dvec3 eye = p.camera.eye;
  double zmin = 1e300, zmax = -1e300;
  for (int c = 0; c < 8; ++c) {
    const double z = glm::dot(corner(box, c) - eye, fwd);
    zmin = std::min(zmin, z), zmax = std::max(zmax, z);
  }
  const double extent = zmax - zmin;
  // Full quality: one plane per unit distance, refined by the pixel-footprint rule where the
  // image magnifies the volume (and at least render's slice factor), and at least 16 planes
  // through the box's thinnest side: a layer one or two units thick crossed by one or two planes
  // per ray shows their intersections as bands (1 x 64 x 64 at 60 degrees: 38.7 dB).
  const Box whole = render_box(f);
  const glm::dvec3 sides = whole.hi - whole.lo;
  const double footprint =
      std::max(p.slice_factor, static_cast<double>(footprint_factor(p.camera, whole, p.height, f.unit())));
  const double spacing = p.slices > 0 ? extent / p.slices
                                      : std::min(f.unit() / footprint,
                                                 std::min({sides.x, sides.y, sides.z}) / 16.0);
  const double z_first = std::max(zmin, 0.0);
  const int planes =
      !empty && zmax > z_first
          ? std::max(1, static_cast<int>(std::ceil((zmax - z_first) / spacing - 1e-9)))
          : 0;
  const double dz = planes > 0 ? (zmax - z_first) / planes : spacing;
  const std::vector<float> triangles =
      plane_triangles(box, eye, fwd, z_first + 0.5 * dz, dz, planes);

  const GLuint prog = slice_prog.id();
  s.binding.bind(gl, prog, variant, uniforms, table_image, volumes, gradients, gradient, 0);
  auto loc = [&](GLuint pr, const char* name) { return gl.GetUniformLocation(pr, name); };
  auto vec3 = [&](GLuint pr, const char* name, const glm::dvec3& v) {
    gl.Uniform3f(loc(pr, name), static_cast<float>(v.x), static_cast<float>(v.y),
                 static_cast<float>(v.z));
  };
  // Near and far enclose every plane (the nearest lies half a spacing beyond depth 0).
  const glm::dmat4 flip = glm::scale(glm::dmat4(1.0), glm::dvec3(1, -1, 1));
  const glm::mat4 mvp(flip * rays.projection_matrix(0.25 * dz, zmax + dz) * rays.view_matrix());
  gl.UniformMatrix4fv(loc(prog, "u_mvp"), 1, GL_FALSE, &mvp[0][0]);
  vec3(prog, "u_eye", eye), vec3(prog, "u_forward", fwd);
  gl.Uniform1f(loc(prog, "u_dz"), static_cast<float>(dz));
  gl.Uniform1f(loc(prog, "u_inv_unit"), static_cast<float>(1.0 / f.unit()));

  gl.BindFramebuffer(GL_FRAMEBUFFER, s.accum.fb.id());
  gl.Viewport(0, 0, p.width, p.height);
  // The blending's neutral element: nothing seen (see kSlice).
  const float none = sample::glsl::projection_clear(p.mode);
  const float clear[4] = {projection ? none : 0.0f, 0.0f, projection ? none : 0.0f, 0.0f};
  gl.ClearBufferfv(GL_COLOR, 0, clear);
  gl::begin_slice_blending(gl, p.mode);
  bool done = true;
  if (!triangles.empty()) {
    gl.BindBuffer(GL_ARRAY_BUFFER, s.plane_vbo.id());
    gl.BufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(triangles.size() * sizeof(float)),
                  triangles.data(), GL_STREAM_DRAW);
    gl.BindVertexArray(s.plane_vao.id());
    // Pieces of whole triangles, in order (a plane's triangles do not overlap each other).
    const double fragments = static_cast<double>(planes) * p.width * p.height *
                             static_cast<double>(std::max<std::size_t>(channels.size(), 1));
    const std::size_t vertices = triangles.size() / 3;
    done = gl::draw_in_pieces(gl, vertices, fragments, 3, p.cancelled,
                              [&](std::size_t first, std::size_t count) {
                                gl.DrawArrays(GL_TRIANGLES, static_cast<GLint>(first),
                                              static_cast<GLsizei>(count));
                              });
  }
  gl::end_slice_blending(gl);
  if (done) {  // a frame cancelled between pieces is discarded: no last pass
    const GLuint fin = finish_prog.id();
    const int unit =
        s.binding.bind(gl, fin, variant, uniforms, table_image, volumes, gradients, gradient, 0);
    gl.Uniform1i(loc(fin, "u_accum"), unit);
    vec3(fin, "u_background", p.background);
    gl.ActiveTexture(static_cast<GLenum>(GL_TEXTURE0 + unit));
    gl.BindTexture(GL_TEXTURE_2D, s.accum.tex.id());
    gl.ActiveTexture(GL_TEXTURE0);
    gl.BindFramebuffer(GL_FRAMEBUFFER, s.out.fb.id());
    gl.BindVertexArray(s.fullscreen_vao.id());
    gl.DrawArrays(GL_TRIANGLES, 0, 3);
  }
  RenderResult result;
  result.slices = planes;
  result.readback_ms = gl::end_frame(gl, done, p.width, p.height, result.image,
                                     "Slices3dRenderer::render()");
  result.render_ms = ms_since(start);
  return result;
}

std::size_t Slices3dRenderer::resident_bytes() const { return s_->fields.bytes(); }

void Slices3dRenderer::trim(std::size_t max_bytes) { s_->fields.trim(max_bytes); }

}  // namespace ivie
