// raycast: one full-screen pass whose fragment shader casts the pixel's ray through one 3-D
// texture per channel (the reference's midpoint rule, the shared GLSL sample model), skipping
// transparent bricks and stopping at opacity 0.999; RGBA8 target read back top row first.
// Depends on: renderer/gl (objects, sample binding), renderer/sample (tables, GLSL), core, volume.
#include "renderer/raycast/raycast.h"

#include <algorithm>
#include <array>
#include <cassert>
#include <chrono>
#include <cmath>
#include <map>
#include <span>
#include <string>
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

// What raycast adds to the shared sample model (renderer/sample/glsl.h): where the samples
// are. The ray is clipped to the render box, the eye and the clip (one interval), sampled at the
// midpoints of steps u_dt apart (the last cut at the exit), like the reference.
constexpr const char* kRayMarch = R"(
uniform sampler3D u_bricks;
uniform bool u_skip;
uniform vec3 u_o00, u_ox, u_oy;  // ray origin of pixel (x, y); perspective: the eye
uniform vec3 u_d00, u_dx, u_dy;  // unnormalised ray direction of pixel (x, y)
uniform vec3 u_box_lo, u_box_hi;
uniform float u_dt, u_inv_unit, u_terminate;
uniform vec3 u_voxel_inv, u_vmax, u_brick_world;
uniform float u_brick;
uniform vec3 u_nbricks;  // bricks per axis (float: the GL table has no Uniform3i)
uniform vec3 u_background;
#ifdef MODE_ISOSURFACE
#define MAX_SURFACES 8
uniform int u_surface_count;
uniform vec2 u_surface[MAX_SURFACES];        // value, opacity
uniform vec3 u_surface_color[MAX_SURFACES];
#endif
out vec4 out_color;

// Where the ray leaves the transparent brick holding x (the outer bricks reach to infinity:
// positions clamp to them); -1 when x's brick may be visible.
float brick_exit(vec3 o, vec3 d, vec3 x) {
  ivec3 last = ivec3(u_nbricks) - 1;
  ivec3 bi = min(ivec3(floor(clamp(x * u_voxel_inv, vec3(0.0), u_vmax) / u_brick)), last);
  if (texelFetch(u_bricks, bi, 0).r >= 0.5) return -1.0;
  vec3 lo = mix(vec3(bi) * u_brick_world, vec3(-1e30), equal(bi, ivec3(0)));
  vec3 hi = mix(vec3(bi + 1) * u_brick_world, vec3(1e30), equal(bi, last));
  float te = 1e30;
  for (int k = 0; k < 3; ++k)
    if (d[k] != 0.0) te = min(te, ((d[k] > 0.0 ? hi[k] : lo[k]) - o[k]) / d[k]);
  return te;
}

// The first sample (step midpoints) at or past the far side of the transparent brick holding x;
// -1 when x's brick may be visible.
int skip_brick(vec3 o, vec3 d, vec3 x, float t0, int i) {
  float te = brick_exit(o, d, x);
  return te < 0.0 ? -1 : max(i + 1, int(ceil((te - t0) / u_dt - 0.5)));
}

// Pre-integration (samples at the step ends): the last sample inside the transparent brick
// holding x (every segment between samples there is transparent); -1 when it may be visible.
int last_in_brick(vec3 o, vec3 d, vec3 x, float t0) {
  float te = brick_exit(o, d, x);
  return te < 0.0 ? -1 : int(floor((te - t0) / u_dt));
}

void main() {
  vec2 px = gl_FragCoord.xy - 0.5;  // target row 0 is the image's top row
  vec3 o = s_perspective ? u_o00 : u_o00 + px.x * u_ox + px.y * u_oy;
  vec3 d = normalize(s_perspective ? u_d00 + px.x * u_dx + px.y * u_dy : u_d00);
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
  if (!(t1 > t0) || !clip_interval(o, d, t0, t1)) {
    out_color = vec4(u_background, 1.0);
    return;
  }
  int n = int(ceil((t1 - t0) / u_dt));
#if defined(PROJECTION)
  vec2 ray[CHANNELS];
  project_init(ray);
  for (int i = 0; i < n; ++i) {
    float a = t0 + float(i) * u_dt, b = min(a + u_dt, t1);
    project_add(ray, o + 0.5 * (a + b) * d, (b - a) * u_inv_unit);
  }
  out_color = vec4(project_color(ray, u_background), 1.0);
#elif defined(MODE_ISOSURFACE)
  // Samples at the step ends t0, t0 + dt, ..., t1; each surface's first sign change of
  // iso_field() - value, at its iso_crossing(); the surfaces composited front to back in the
  // order hit (sample::iso_crossings).
  vec3 color = vec3(0.0);
  float alpha = 0.0;
  int found = 0;  // bit k: surface k hit
  float ta = t0, fa = iso_field(o + t0 * d);
  for (int i = 1; i <= n && alpha < u_terminate; ++i) {
    float tb = min(t0 + float(i) * u_dt, t1), fb = iso_field(o + tb * d);
    for (int pass = 0; pass < u_surface_count; ++pass) {
      int best = -1;
      float tbest = 1e30;
      for (int k = 0; k < u_surface_count; ++k) {
        float v = u_surface[k].x;
        if ((found & (1 << k)) != 0 || isnan(fa) || isnan(fb) || ((fa < v) == (fb < v)))
          continue;
        float t = iso_crossing(o, d, ta, fa, tb, fb, v);
        if (t < tbest) best = k, tbest = t;
      }
      if (best < 0) break;
      found |= 1 << best;
      float a = iso_opacity(u_surface[best].y);
      color += (1.0 - alpha) * a * iso_shade(u_surface_color[best], o + tbest * d);
      alpha += (1.0 - alpha) * a;
    }
    ta = tb, fa = fb;
  }
  out_color = vec4(color + (1.0 - alpha) * u_background, 1.0);
#elif defined(PREINTEGRATED)
  // Samples at the step ends t0, t0 + dt, ..., t1; each segment between two classified whole
  // (its true length), shaded, mixed. A run of samples inside one transparent brick is skipped
  // and its last sample is the next segment's front.
  vec3 color = vec3(0.0);
  float alpha = 0.0;
  float ta = t0;
  segment_start(o + t0 * d);
  for (int i = 1; i <= n;) {
    if (u_skip) {
      int last = last_in_brick(o, d, o + ta * d, t0);
      if (last >= i) {
        if (last >= n) break;
        ta = t0 + float(last) * u_dt;
        segment_start(o + ta * d);
        i = last + 1;
        continue;
      }
    }
    float tb = min(t0 + float(i) * u_dt, t1);
    vec4 c = segment_composite(o + tb * d, (tb - ta) * u_inv_unit);
    if (c.a > 0.0) {
      color += (1.0 - alpha) * c.a * c.rgb;
      alpha += (1.0 - alpha) * c.a;
      if (alpha >= u_terminate) break;
    }
    ta = tb;
    ++i;
  }
  out_color = vec4(color + (1.0 - alpha) * u_background, 1.0);
#else
  vec3 color = vec3(0.0);
  float alpha = 0.0;
  for (int i = 0; i < n;) {
    float a = t0 + float(i) * u_dt, b = min(a + u_dt, t1);
    vec3 x = o + 0.5 * (a + b) * d;
    if (u_skip) {
      int next = skip_brick(o, d, x, t0, i);
      if (next >= 0) {
        i = next;
        continue;
      }
    }
    // Every channel classified, corrected for this step's true length, shaded, mixed.
    vec4 c = sample_composite(x, (b - a) * u_inv_unit);
    if (c.a > 0.0) {
      color += (1.0 - alpha) * c.a * c.rgb;
      alpha += (1.0 - alpha) * c.a;
      if (alpha >= u_terminate) break;
    }
    ++i;
  }
  out_color = vec4(color + (1.0 - alpha) * u_background, 1.0);
#endif
}
)";

constexpr const methods::Method& kMethod = methods::get(methods::Id::raycast);
// The most iso-surfaces one program composites (u_surface's length): the registry's limit.
constexpr int kMaxSurfaces = methods::get(methods::Id::raycast).max_surfaces;

// The lowest and highest finite sample of the voxels each brick's samples can touch: voxels
// [b B, (b + 1) B] per axis, clamped to the grid (NaN voxels are transparent, so left out; a
// brick of NaN only is {+inf, -inf}: never visible).
template <class T>
std::vector<std::array<float, 2>> brick_ranges(const Field& f, int B, const glm::ivec3& nb) {
  const std::span<const T> s = f.samples<T>();
  const auto count = static_cast<std::size_t>(nb.x) * static_cast<std::size_t>(nb.y) *
                     static_cast<std::size_t>(nb.z);
  std::vector<std::array<float, 2>> out(count);
  const std::int64_t nx = f.dims[0], ny = f.dims[1], nz = f.dims[2];
  for (int bz = 0; bz < nb.z; ++bz)
    for (int by = 0; by < nb.y; ++by)
      for (int bx = 0; bx < nb.x; ++bx) {
        float mn = HUGE_VALF, mx = -HUGE_VALF;
        for (std::int64_t z = std::int64_t{bz} * B;
             z <= std::min<std::int64_t>((bz + 1) * std::int64_t{B}, nz - 1); ++z)
          for (std::int64_t y = std::int64_t{by} * B;
               y <= std::min<std::int64_t>((by + 1) * std::int64_t{B}, ny - 1); ++y) {
            const T* row = s.data() + (z * ny + y) * nx;
            const std::int64_t x0 = std::int64_t{bx} * B,
                               x1 = std::min<std::int64_t>((bx + 1) * std::int64_t{B}, nx - 1);
            for (std::int64_t x = x0; x <= x1; ++x) {
              const auto v = static_cast<float>(row[x]);
              mn = std::min(mn, v), mx = std::max(mx, v);  // NaN compares false: left out
            }
          }
        out[(static_cast<std::size_t>(bz) * static_cast<std::size_t>(nb.y) +
             static_cast<std::size_t>(by)) *
                static_cast<std::size_t>(nb.x) +
            static_cast<std::size_t>(bx)] = {mn, mx};
      }
  return out;
}

}  // namespace

struct RaycastRenderer::State {
  gl::Context& context;
  const gl::Api& gl;
  RaycastOptions options;
  RaycastStats stats;
  std::map<int, gl::Program> programs;  // by sample::glsl::Variant::key()
  gl::VertexArray vao;
  int width = 0, height = 0;
  gl::Texture target;
  gl::Framebuffer fb;
  gl::FieldTextures fields{4};
  gl::SampleBinding binding;
  sample::SegmentCache segments;  // pre-integration: by classification table and length
  gl::Texture bricks;
  glm::ivec3 nbricks{1};
  // Per field (by id) its bricks' value ranges, for the brick size `brick_size`.
  std::map<std::uint64_t, std::vector<std::array<float, 2>>> brick_values;
  int brick_size = 0;
  std::vector<std::uint8_t> brick_texels;  // what the brick texture holds

  State(gl::Context& c, RaycastOptions o) : context(c), gl(c.gl()), options(o) {}

  void ensure_target(int w, int h);
  const gl::Program& program(const sample::glsl::Variant& v);
  void ensure_bricks(const std::vector<ChannelView>& channels,
                     const std::vector<sample::ChannelTables>& tables);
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

const gl::Program& RaycastRenderer::State::program(const sample::glsl::Variant& v) {
  auto it = programs.find(v.key());
  if (it == programs.end())
    it = programs
             .emplace(v.key(), gl::make_program(gl, gl::kFullscreenVertex,
                                                std::string("#version 330 core\n") +
                                                    sample::glsl::source(v) + kRayMarch,
                                                "raycast"))
             .first;
  return it->second;
}

void RaycastRenderer::State::ensure_bricks(const std::vector<ChannelView>& channels,
                                           const std::vector<sample::ChannelTables>& tables) {
  const int B = options.brick;
  if (brick_size != B) brick_values.clear(), brick_size = B;
  const Field& f0 = *channels.front().field;
  for (int a = 0; a < 3; ++a)
    nbricks[a] = static_cast<int>(std::max<std::int64_t>(1, (f0.dims[a] - 1 + B - 1) / B));
  // Keep only this frame's fields.
  std::map<std::uint64_t, std::vector<std::array<float, 2>>> kept;
  for (const ChannelView& ch : channels) {
    const Field& f = *ch.field;
    // A field shown by two channels (two colour maps of one volume channel) is ranged once.
    if (kept.contains(f.id)) continue;
    auto it = brick_values.find(f.id);
    if (it != brick_values.end()) {
      kept[f.id] = std::move(it->second);
      continue;
    }
    switch (f.type) {
      case SampleType::uint8:
        kept[f.id] = brick_ranges<std::uint8_t>(f, B, nbricks);
        break;
      case SampleType::uint16:
        kept[f.id] = brick_ranges<std::uint16_t>(f, B, nbricks);
        break;
      case SampleType::float32:
        kept[f.id] = brick_ranges<float>(f, B, nbricks);
        break;
    }
  }
  brick_values = std::move(kept);
  // A brick may be visible iff some channel's range in it holds a visible entry.
  const auto count = static_cast<std::size_t>(nbricks.x) * static_cast<std::size_t>(nbricks.y) *
                     static_cast<std::size_t>(nbricks.z);
  std::vector<std::uint8_t> texels(count, 0);
  for (std::size_t c = 0; c < channels.size(); ++c) {
    const sample::glsl::Visibility visibility(tables[c].classified);
    const auto& ranges = brick_values[channels[c].field->id];
    for (std::size_t i = 0; i < count; ++i)
      if (!texels[i] && visibility.may_be_visible(ranges[i][0], ranges[i][1])) texels[i] = 255;
  }
  stats.bricks = static_cast<int>(count);
  stats.bricks_visible = static_cast<int>(std::count(texels.begin(), texels.end(), 255));
  if (bricks && texels == brick_texels) return;
  if (!bricks) bricks = gl::nearest_texture(gl, GL_TEXTURE_3D);
  gl.BindTexture(GL_TEXTURE_3D, bricks.id());
  gl.PixelStorei(GL_UNPACK_ALIGNMENT, 1);
  gl.TexImage3D(GL_TEXTURE_3D, 0, GL_R8, nbricks.x, nbricks.y, nbricks.z, 0, GL_RED,
                GL_UNSIGNED_BYTE, texels.data());
  brick_texels = std::move(texels);
}

RaycastRenderer::RaycastRenderer(gl::Context& context, RaycastOptions options)
    : s_(std::make_unique<State>(context, options)) {
  s_->program({});  // compiles the default variant now: a broken shader fails at construction
  s_->vao = gl::VertexArray::create(s_->gl);
}

RaycastRenderer::~RaycastRenderer() = default;

std::string RaycastRenderer::device() const { return s_->context.renderer(); }
const RaycastStats& RaycastRenderer::stats() const { return s_->stats; }
void RaycastRenderer::set_options(const RaycastOptions& options) { s_->options = options; }

RenderResult RaycastRenderer::render(const RenderInput& input, const RenderParams& p) {
  const auto start = Clock::now();
  assert(methods::renderable(methods::Id::raycast, input, p) &&
         "RaycastRenderer::render(): a frame methods::renderable() refuses");
  State& s = *s_;
  const RaycastOptions& o = s.options;
  assert(o.brick >= 1 && o.table_size >= 2 && o.step > 0 && "RaycastRenderer::render(): options");
  const gl::Api& gl = s.gl;
  const std::vector<ChannelView> channels = channel_views(input, p);
  sample::glsl::check_channels(channels.size());
  s.context.make_current();
  const Field& f = *channels.front().field;
  s.ensure_target(p.width, p.height);
  const auto [volumes, tables, texel_scales] =
      gl::channel_textures(gl, s.fields, channels, p, o.table_size);
  const bool boundary = p.mode == Mode::boundary;
  const GLuint gradient = boundary ? s.fields.get(gl, *input.gradient, "gradient").id() : 0;

  // Shading reads precomputed gradients where they equal the on-the-fly differences (identity
  // point maps): on llvmpipe (256², 128x128x96, 1-4 channels) a shaded frame costs 1.4-2.1x
  // the unshaded one that way, 3.4-5.4x on the fly (docs/methods.md). Iso-surfaces shade once
  // per hit: on the fly.
  const bool shading = p.shading.enabled && p.mode != Mode::isosurface;
  const bool gradient_textures =
      shading && o.gradient_textures &&
      std::all_of(channels.begin(), channels.end(),
                  [](const ChannelView& ch) { return ch.point_map->identity(); });
  // Pre-integrated on request and on sharp scenes (sample::sharp_scene): it wins on maps sharper
  // than the step (a sharp map on smooth cells 56.5-58.2 against 40.3 dB) but loses on smooth
  // ones (the embryo at 512²: 68.5 against 75.9 dB, the value between samples taken linear) at
  // twice the cost (1034 against 536 ms).
  const bool preintegrated = methods::preintegrates(kMethod, input, p);
  const sample::glsl::Variant variant{static_cast<int>(channels.size()),
                                      p.mode,
                                      shading,
                                      sample::glsl::Fetch::texture3d,
                                      gradient_textures,
                                      preintegrated};
  const double step = (p.step > 0 ? p.step : o.step) * f.unit();
  std::vector<std::shared_ptr<const sample::SegmentTable>> held;  // for this frame
  std::vector<const sample::SegmentTable*> segments;
  if (preintegrated)
    for (const sample::ChannelTables& t : tables) {
      held.push_back(s.segments.get(t.classified, sample::segment_table_length(step / f.unit())));
      segments.push_back(held.back().get());
    }
  std::vector<GLuint> gradients;
  if (gradient_textures)
    for (const ChannelView& ch : channels)
      gradients.push_back(s.fields.gradient(gl, *ch.field).id());
  s.stats.texture_uploads = s.fields.uploads();
  const bool skip = o.skip_empty &&
                    (p.mode == Mode::composite || p.mode == Mode::iso || p.mode == Mode::boundary);
  if (skip) s.ensure_bricks(channels, tables);
  const GLuint prog = s.program(variant).id();
  const int unit = s.binding.bind(
      gl, prog, variant,
      sample::glsl::uniforms(variant, channels, tables, texel_scales, p, input.gradient.get(),
                             input.gradient ? gl::texel_scale(input.gradient->type) : 1.0),
      sample::glsl::table_image(tables, segments), volumes, gradients, gradient, 0);

  auto loc = [&](const char* name) { return gl.GetUniformLocation(prog, name); };
  auto real = [&](const char* name, double v) { gl.Uniform1f(loc(name), static_cast<float>(v)); };
  auto vec3 = [&](const char* name, const glm::dvec3& v) {
    gl.Uniform3f(loc(name), static_cast<float>(v.x), static_cast<float>(v.y),
                 static_cast<float>(v.z));
  };
  // The rays of CameraRays, as linear functions of the pixel (unnormalised directions).
  const CameraRays rays(p.camera, p.width, p.height);
  auto dir = [&](const Ray& r) { return r.dir / glm::dot(r.dir, rays.forward()); };
  const Ray r00 = rays.ray(0, 0), r10 = rays.ray(1, 0), r01 = rays.ray(0, 1);
  vec3("u_o00", r00.origin), vec3("u_ox", r10.origin - r00.origin),
      vec3("u_oy", r01.origin - r00.origin);
  vec3("u_d00", dir(r00)), vec3("u_dx", dir(r10) - dir(r00)), vec3("u_dy", dir(r01) - dir(r00));
  const Box box = render_box(f);
  vec3("u_box_lo", box.lo), vec3("u_box_hi", box.hi);
  glm::dvec3 voxel_inv, vmax, brick_world;
  for (int a = 0; a < 3; ++a) {
    voxel_inv[a] = 1.0 / f.spacing[a];
    vmax[a] = static_cast<double>(f.dims[a]) - 1;
    brick_world[a] = o.brick * f.spacing[a];
  }
  vec3("u_voxel_inv", voxel_inv), vec3("u_vmax", vmax), vec3("u_brick_world", brick_world);
  real("u_brick", o.brick);
  vec3("u_nbricks", glm::dvec3(s.nbricks));
  real("u_dt", step), real("u_inv_unit", 1.0 / f.unit());
  real("u_terminate", o.early_termination ? o.opacity_threshold : 2.0);
  gl.Uniform1i(loc("u_skip"), skip ? 1 : 0);
  vec3("u_background", p.background);
  if (p.mode == Mode::isosurface) {
    gl.Uniform1i(loc("u_surface_count"), static_cast<GLint>(p.surfaces.size()));
    for (std::size_t k = 0; k < p.surfaces.size(); ++k) {
      const std::string i = "[" + std::to_string(k) + "]";
      gl.Uniform2f(loc(("u_surface" + i).c_str()), static_cast<float>(p.surfaces[k].value),
                   static_cast<float>(p.surfaces[k].opacity));
      vec3(("u_surface_color" + i).c_str(), p.surfaces[k].color);
    }
  }
  gl.Uniform1i(loc("u_bricks"), unit);
  gl.ActiveTexture(static_cast<GLenum>(GL_TEXTURE0 + unit));
  gl.BindTexture(GL_TEXTURE_3D, s.bricks.id());
  gl.ActiveTexture(GL_TEXTURE0);

  gl.BindFramebuffer(GL_FRAMEBUFFER, s.fb.id());
  gl.Viewport(0, 0, p.width, p.height);
  gl.BindVertexArray(s.vao.id());
  RenderResult result;
  result.slices =
      static_cast<int>(std::ceil(2.0 * box.radius() / step));  // samples on the longest ray
  // Pieces of image rows (scissored bands of the full-screen pass), each ray in one of them.
  const double samples = static_cast<double>(p.width) * p.height * result.slices *
                         static_cast<double>(std::max<std::size_t>(channels.size(), 1));
  const auto rows = static_cast<std::size_t>(p.height);
  gl.Enable(GL_SCISSOR_TEST);
  const bool done = gl::draw_in_pieces(gl, rows, samples, 1, p.cancelled,
                                       [&](std::size_t first, std::size_t count) {
                                         gl.Scissor(0, static_cast<GLint>(first), p.width,
                                                    static_cast<GLsizei>(count));
                                         gl.DrawArrays(GL_TRIANGLES, 0, 3);
                                       });
  gl.Disable(GL_SCISSOR_TEST);
  result.readback_ms =
      gl::end_frame(gl, done, p.width, p.height, result.image, "RaycastRenderer::render()");
  result.render_ms = ms_since(start);
  return result;
}

std::size_t RaycastRenderer::resident_bytes() const { return s_->fields.bytes(); }

void RaycastRenderer::trim(std::size_t max_bytes) { s_->fields.trim(max_bytes); }

}  // namespace ivie
