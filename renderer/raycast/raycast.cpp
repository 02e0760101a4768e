// raycast: one full-screen pass whose fragment shader casts the pixel's ray through a 3-D texture
// (the reference's midpoint rule, opacity corrected per step), skipping transparent bricks and
// stopping at opacity 0.999; RGBA8 target read back top row first.
// Depends on: renderer/gl, renderer/core, renderer/volume, renderer/shearwarp (classification
// table).
#include "renderer/raycast/raycast.h"

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cmath>
#include <string>
#include <vector>

#include "renderer/core/clock.h"
#include "renderer/core/errors.h"
#include "renderer/gl/objects.h"
#include "renderer/gl/volume_texture.h"
#include "renderer/shearwarp/classify.h"

namespace ivie {

namespace {

using Clock = std::chrono::steady_clock;

constexpr const char* kFragment = R"(#version 330 core
uniform sampler3D u_volume, u_gradient, u_bricks;
uniform sampler1D u_lut;      // colour and opacity per unit distance (composite, iso, boundary)
uniform sampler1D u_mapped;   // mip: point-mapped value per entry
uniform sampler1D u_mip_lut;  // mip: the colour map over the mapped range
uniform int u_mode;           // 0 composite or iso, 1 mip, 2 boundary
uniform bool u_perspective, u_skip;
uniform vec3 u_o00, u_ox, u_oy;  // ray origin of pixel (x, y); perspective: the eye
uniform vec3 u_d00, u_dx, u_dy;  // unnormalised ray direction of pixel (x, y)
uniform vec3 u_box_lo, u_box_hi;
uniform vec3 u_tc_scale, u_tc_offset;  // texel centres on the voxels
uniform float u_value_scale, u_gradient_scale;  // texel -> data units
uniform float u_q_lo, u_q_scale;  // table entry of value v: round((v - lo) * scale)
uniform float u_mip_lo, u_mip_scale;
uniform int u_lut_n;
uniform float u_dt, u_inv_unit, u_terminate;
uniform float u_threshold, u_inv_scale;  // boundary factor clamp((g - threshold) * inv_scale, 0, 1)
uniform vec3 u_voxel_inv, u_vmax, u_brick_world;
uniform float u_brick;
uniform vec3 u_nbricks;  // bricks per axis (float: the GL table has no Uniform3i)
uniform vec3 u_background;
out vec4 out_color;

int entry(float v) { return clamp(int(floor((v - u_q_lo) * u_q_scale + 0.5)), 0, u_lut_n - 1); }
float value_at(vec3 x) { return texture(u_volume, x * u_tc_scale + u_tc_offset).r * u_value_scale; }

void main() {
  vec2 px = gl_FragCoord.xy - 0.5;  // target row 0 is the image's top row
  vec3 o = u_perspective ? u_o00 : u_o00 + px.x * u_ox + px.y * u_oy;
  vec3 d = normalize(u_perspective ? u_d00 + px.x * u_dx + px.y * u_dy : u_d00);
  float t0 = -1e30, t1 = 1e30;
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0.0) {
      if (o[a] < u_box_lo[a] || o[a] > u_box_hi[a]) t1 = -1e30;
      continue;
    }
    float ta = (u_box_lo[a] - o[a]) / d[a], tb = (u_box_hi[a] - o[a]) / d[a];
    t0 = max(t0, min(ta, tb));
    t1 = min(t1, max(ta, tb));
  }
  t0 = max(t0, 0.0);  // what lies behind the camera is clipped
  if (!(t1 > t0)) {
    out_color = vec4(u_background, 1.0);
    return;
  }
  int n = int(ceil((t1 - t0) / u_dt));
  if (u_mode == 1) {
    float vmax = -1e30;
    for (int i = 0; i < n; ++i) {
      float a = t0 + float(i) * u_dt, b = min(a + u_dt, t1);
      vmax = max(vmax, texelFetch(u_mapped, entry(value_at(o + 0.5 * (a + b) * d)), 0).r);
    }
    int k = clamp(int(floor((vmax - u_mip_lo) * u_mip_scale + 0.5)), 0, u_lut_n - 1);
    vec4 c = texelFetch(u_mip_lut, k, 0);
    out_color = vec4(c.a * c.rgb + (1.0 - c.a) * u_background, 1.0);
    return;
  }
  vec3 color = vec3(0.0);
  float alpha = 0.0;
  for (int i = 0; i < n;) {
    float a = t0 + float(i) * u_dt, b = min(a + u_dt, t1);
    vec3 x = o + 0.5 * (a + b) * d;
    if (u_skip) {
      ivec3 last = ivec3(u_nbricks) - 1;
      ivec3 bi = min(ivec3(floor(clamp(x * u_voxel_inv, vec3(0.0), u_vmax) / u_brick)), last);
      if (texelFetch(u_bricks, bi, 0).r < 0.5) {
        // Every sample whose cell lies in this brick is transparent: go to the first sample
        // past its far side (the outer bricks reach to infinity: positions clamp to them).
        vec3 lo = mix(vec3(bi) * u_brick_world, vec3(-1e30), equal(bi, ivec3(0)));
        vec3 hi = mix(vec3(bi + 1) * u_brick_world, vec3(1e30), equal(bi, last));
        float te = 1e30;
        for (int k = 0; k < 3; ++k)
          if (d[k] != 0.0) te = min(te, ((d[k] > 0.0 ? hi[k] : lo[k]) - o[k]) / d[k]);
        i = max(i + 1, int(ceil((te - t0) / u_dt - 0.5)));
        continue;
      }
    }
    vec4 c = texelFetch(u_lut, entry(value_at(x)), 0);
    if (u_mode == 2) {
      float g = texture(u_gradient, x * u_tc_scale + u_tc_offset).r * u_gradient_scale;
      c.a *= clamp((g - u_threshold) * u_inv_scale, 0.0, 1.0);
    }
    if (c.a > 0.0) {
      // The contract's correction for this step's true length (the last one is cut at the exit).
      float s = c.a >= 1.0 ? 1.0 : 1.0 - exp2((b - a) * u_inv_unit * log2(1.0 - c.a));
      color += (1.0 - alpha) * s * c.rgb;
      alpha += (1.0 - alpha) * s;
      if (alpha >= u_terminate) break;
    }
    ++i;
  }
  out_color = vec4(color + (1.0 - alpha) * u_background, 1.0);
}
)";

// Lowest and highest table entry (widened by one against rounding in the shader) of the voxels
// each brick's samples can touch: voxels [b B, (b + 1) B] per axis, clamped to the grid.
template <class T>
void brick_ranges(const Field& f, const shearwarp::Quantizer& q, int B, const glm::ivec3& nb,
                  std::vector<int>& lo, std::vector<int>& hi) {
  const std::span<const T> s = f.samples<T>();
  const auto count = static_cast<std::size_t>(nb.x) * static_cast<std::size_t>(nb.y) *
                     static_cast<std::size_t>(nb.z);
  lo.assign(count, q.n);
  hi.assign(count, -1);
  const std::int64_t nx = f.dims[0], ny = f.dims[1], nz = f.dims[2];
  for (int bz = 0; bz < nb.z; ++bz)
    for (int by = 0; by < nb.y; ++by)
      for (int bx = 0; bx < nb.x; ++bx) {
        T mn = s[0], mx = s[0];
        bool first = true;
        for (std::int64_t z = std::int64_t{bz} * B;
             z <= std::min<std::int64_t>((bz + 1) * std::int64_t{B}, nz - 1); ++z)
          for (std::int64_t y = std::int64_t{by} * B;
               y <= std::min<std::int64_t>((by + 1) * std::int64_t{B}, ny - 1); ++y) {
            const T* row = s.data() + (z * ny + y) * nx;
            const std::int64_t x0 = std::int64_t{bx} * B,
                               x1 = std::min<std::int64_t>((bx + 1) * std::int64_t{B}, nx - 1);
            const auto [a, b] = std::minmax_element(row + x0, row + x1 + 1);
            if (first || *a < mn) mn = *a;
            if (first || *b > mx) mx = *b;
            first = false;
          }
        const auto i = (static_cast<std::size_t>(bz) * static_cast<std::size_t>(nb.y) +
                        static_cast<std::size_t>(by)) *
                           static_cast<std::size_t>(nb.x) +
                       static_cast<std::size_t>(bx);
        lo[i] = std::max(0, q(static_cast<double>(mn)) - 1);
        hi[i] = std::min(q.n - 1, q(static_cast<double>(mx)) + 1);
      }
}

}  // namespace

struct RaycastRenderer::State {
  gl::Context& context;
  const gl::Api& gl;
  RaycastOptions options;
  RaycastStats stats;
  gl::Program program;
  gl::VertexArray vao;
  int width = 0, height = 0;
  gl::Texture target;
  gl::Framebuffer fb;
  std::uint64_t volume_id = 0, gradient_id = 0, bricks_for = 0;
  gl::Texture volume, gradient, bricks;
  gl::ClassTables tables;
  glm::ivec3 nbricks{1};
  std::vector<int> brick_lo, brick_hi;  // table entries per brick, for the field bricks_for
  int brick_size = 0, brick_table_n = 0;
  std::vector<std::uint8_t> bricks_visible;  // the classification the brick texture holds

  State(gl::Context& c, RaycastOptions o) : context(c), gl(c.gl()), options(o) {}

  void ensure_target(int w, int h);
  void upload_field(gl::Texture& tex, std::uint64_t& id, const Field& f, const char* field_name);
  void ensure_bricks(const Field& f, const shearwarp::Quantizer& q,
                     const std::vector<std::uint8_t>& visible);
};

void RaycastRenderer::State::ensure_target(int w, int h) {
  if (w == width && h == height) return;
  gl::check_image_size(gl, w, h);
  target = gl::nearest_texture(gl, GL_TEXTURE_2D);
  gl.TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA8, w, h, 0, GL_RGBA, GL_UNSIGNED_BYTE, nullptr);
  fb = gl::Framebuffer::create(gl);
  gl.BindFramebuffer(GL_FRAMEBUFFER, fb.id());
  gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, target.id(), 0);
  if (gl.CheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
    throw std::runtime_error("RaycastRenderer: the RGBA8 target is not complete");
  gl.BindFramebuffer(GL_FRAMEBUFFER, 0);
  width = w, height = h;
}

void RaycastRenderer::State::upload_field(gl::Texture& tex, std::uint64_t& id, const Field& f,
                                          const char* field_name) {
  if (tex && id == f.id) return;
  tex = gl::upload_volume(gl, f, field_name);
  id = f.id;
  ++stats.texture_uploads;
}

void RaycastRenderer::State::ensure_bricks(const Field& f, const shearwarp::Quantizer& q,
                                           const std::vector<std::uint8_t>& visible) {
  const int B = options.brick;
  if (bricks_for != f.id || brick_size != B || brick_table_n != q.n) {
    for (int a = 0; a < 3; ++a)
      nbricks[a] = static_cast<int>(std::max<std::int64_t>(1, (f.dims[a] - 1 + B - 1) / B));
    switch (f.type) {
      case SampleType::uint8:
        brick_ranges<std::uint8_t>(f, q, B, nbricks, brick_lo, brick_hi);
        break;
      case SampleType::uint16:
        brick_ranges<std::uint16_t>(f, q, B, nbricks, brick_lo, brick_hi);
        break;
      case SampleType::float32:
        brick_ranges<float>(f, q, B, nbricks, brick_lo, brick_hi);
        break;
    }
    bricks_for = f.id, brick_size = B, brick_table_n = q.n;
    bricks_visible.clear();
  }
  if (bricks && bricks_visible == visible) return;
  // prefix[i] = visible entries below i: a brick may be visible iff its range holds one.
  std::vector<int> prefix(visible.size() + 1, 0);
  for (std::size_t i = 0; i < visible.size(); ++i) prefix[i + 1] = prefix[i] + (visible[i] ? 1 : 0);
  std::vector<std::uint8_t> texels(brick_lo.size());
  int count = 0;
  for (std::size_t i = 0; i < texels.size(); ++i) {
    texels[i] = prefix[static_cast<std::size_t>(brick_hi[i]) + 1] -
                            prefix[static_cast<std::size_t>(brick_lo[i])] >
                        0
                    ? 255
                    : 0;
    count += texels[i] ? 1 : 0;
  }
  if (!bricks) bricks = gl::nearest_texture(gl, GL_TEXTURE_3D);
  gl.BindTexture(GL_TEXTURE_3D, bricks.id());
  gl.PixelStorei(GL_UNPACK_ALIGNMENT, 1);
  gl.TexImage3D(GL_TEXTURE_3D, 0, GL_R8, nbricks.x, nbricks.y, nbricks.z, 0, GL_RED,
                GL_UNSIGNED_BYTE, texels.data());
  bricks_visible = visible;
  stats.bricks = static_cast<int>(texels.size());
  stats.bricks_visible = count;
}

RaycastRenderer::RaycastRenderer(gl::Context& context, RaycastOptions options)
    : s_(std::make_unique<State>(context, options)) {
  s_->program = gl::make_program(s_->gl, gl::kFullscreenVertex, kFragment, "raycast");
  s_->vao = gl::VertexArray::create(s_->gl);
}

RaycastRenderer::~RaycastRenderer() = default;

std::string RaycastRenderer::device() const { return s_->context.renderer(); }
const RaycastStats& RaycastRenderer::stats() const { return s_->stats; }
void RaycastRenderer::set_options(const RaycastOptions& options) { s_->options = options; }

RenderResult RaycastRenderer::render(const RenderInput& input, const RenderParams& p) {
  const auto start = Clock::now();
  assert(input.field && input.field->voxel_count() > 0 && "RaycastRenderer::render(): no field");
  assert(p.width > 0 && p.height > 0 && "RaycastRenderer::render(): empty image");
  assert(
      (p.mode != Mode::boundary || (input.gradient && input.gradient->dims == input.field->dims)) &&
      "RaycastRenderer::render(): boundary mode needs a gradient of the field's dims");
  State& s = *s_;
  const RaycastOptions& o = s.options;
  assert(o.brick >= 1 && o.table_size >= 2 && o.step > 0 && "RaycastRenderer::render(): options");
  const gl::Api& gl = s.gl;
  s.context.make_current();
  const Field& f = *input.field;
  s.ensure_target(p.width, p.height);
  s.upload_field(s.volume, s.volume_id, f, "volume");
  const bool boundary = p.mode == Mode::boundary, mip = p.mode == Mode::mip;
  if (boundary) s.upload_field(s.gradient, s.gradient_id, *input.gradient, "gradient");

  const shearwarp::Quantizer q = shearwarp::make_quantizer(f, o.table_size);
  shearwarp::Table table = shearwarp::make_table(f, p, q);
  const bool skip = o.skip_empty && !mip;
  if (skip) s.ensure_bricks(f, q, table.visible);
  s.tables.upload(gl, std::move(table.rgba), table.mapped, p.colormap, q.n, mip);
  const double mip_lo = s.tables.mip_lo, mip_hi = s.tables.mip_hi;

  const GLuint prog = s.program.id();
  gl.UseProgram(prog);
  auto loc = [&](const char* name) { return gl.GetUniformLocation(prog, name); };
  auto real = [&](const char* name, double v) { gl.Uniform1f(loc(name), static_cast<float>(v)); };
  auto vec3 = [&](const char* name, const glm::dvec3& v) {
    gl.Uniform3f(loc(name), static_cast<float>(v.x), static_cast<float>(v.y),
                 static_cast<float>(v.z));
  };
  // The rays of CameraRays, as linear functions of the pixel (unnormalised directions).
  const CameraRays rays(p.camera, p.width, p.height);
  const bool perspective = p.camera.projection == Projection::perspective;
  auto dir = [&](const Ray& r) { return r.dir / glm::dot(r.dir, rays.forward()); };
  const Ray r00 = rays.ray(0, 0), r10 = rays.ray(1, 0), r01 = rays.ray(0, 1);
  gl.Uniform1i(loc("u_perspective"), perspective ? 1 : 0);
  vec3("u_o00", r00.origin), vec3("u_ox", r10.origin - r00.origin),
      vec3("u_oy", r01.origin - r00.origin);
  vec3("u_d00", dir(r00)), vec3("u_dx", dir(r10) - dir(r00)), vec3("u_dy", dir(r01) - dir(r00));
  const Box box = render_box(f);
  vec3("u_box_lo", box.lo), vec3("u_box_hi", box.hi);
  glm::dvec3 tc_scale, tc_offset, voxel_inv, vmax, brick_world;
  for (int a = 0; a < 3; ++a) {
    const auto n = static_cast<double>(f.dims[a]);
    tc_scale[a] = 1.0 / (f.spacing[a] * n);
    tc_offset[a] = 0.5 / n;
    voxel_inv[a] = 1.0 / f.spacing[a];
    vmax[a] = n - 1;
    brick_world[a] = o.brick * f.spacing[a];
  }
  vec3("u_tc_scale", tc_scale), vec3("u_tc_offset", tc_offset);
  vec3("u_voxel_inv", voxel_inv), vec3("u_vmax", vmax), vec3("u_brick_world", brick_world);
  real("u_brick", o.brick);
  vec3("u_nbricks", glm::dvec3(s.nbricks));
  real("u_value_scale", gl::texel_scale(f.type));
  real("u_q_lo", q.lo), real("u_q_scale", q.scale);
  gl.Uniform1i(loc("u_lut_n"), q.n);
  real("u_mip_lo", mip_lo), real("u_mip_scale", (q.n - 1) / (mip_hi - mip_lo));
  const double step = (p.step > 0 ? p.step : o.step) * f.unit();
  real("u_dt", step), real("u_inv_unit", 1.0 / f.unit());
  real("u_terminate", o.early_termination ? o.opacity_threshold : 2.0);
  gl.Uniform1i(loc("u_mode"), mip ? 1 : boundary ? 2 : 0);
  gl.Uniform1i(loc("u_skip"), skip ? 1 : 0);
  vec3("u_background", p.background);
  if (boundary) {
    const Field& g = *input.gradient;
    const double bscale =
        p.boundary.scale > 0 ? p.boundary.scale : g.range[1] - p.boundary.threshold;
    real("u_gradient_scale", gl::texel_scale(g.type));
    real("u_threshold", p.boundary.threshold);
    // scale <= 0 (no gradient above the threshold): the factor is the step g > threshold.
    real("u_inv_scale", bscale > 0 ? 1.0 / bscale : 1e30);
  }
  const struct {
    const char* name;
    GLenum target;
    const gl::Texture& tex;
  } units[] = {
      {"u_volume", GL_TEXTURE_3D, s.volume},        {"u_gradient", GL_TEXTURE_3D, s.gradient},
      {"u_bricks", GL_TEXTURE_3D, s.bricks},        {"u_lut", GL_TEXTURE_1D, s.tables.lut},
      {"u_mapped", GL_TEXTURE_1D, s.tables.mapped}, {"u_mip_lut", GL_TEXTURE_1D, s.tables.mip_lut}};
  for (int i = 0; i < 6; ++i) {
    gl.Uniform1i(loc(units[i].name), i);
    gl.ActiveTexture(static_cast<GLenum>(GL_TEXTURE0 + i));
    gl.BindTexture(units[i].target, units[i].tex.id());
  }
  gl.ActiveTexture(GL_TEXTURE0);

  gl.BindFramebuffer(GL_FRAMEBUFFER, s.fb.id());
  gl.Viewport(0, 0, p.width, p.height);
  gl.BindVertexArray(s.vao.id());
  gl.DrawArrays(GL_TRIANGLES, 0, 3);
  gl.Finish();

  RenderResult result;
  result.readback_ms =
      gl::read_rgba8(gl, p.width, p.height, result.image, "RaycastRenderer::render()");
  result.slices =
      static_cast<int>(std::ceil(2.0 * box.radius() / step));  // samples on the longest ray
  result.render_ms = ms_since(start);
  return result;
}

}  // namespace ivie
