// slices2d: per frame, the stack facing the viewer drawn slice by slice into a float target as
// instanced rectangles (the tiles that can change the image, in pieces that poll cancellation),
// through look-up textures (one channel of integer data: composite post-classified or
// pre-integrated, mip, iso, boundary) or the shared GLSL sample model (channels, shading,
// clipping, minip, average, float data); a last pass blends the background under (or combines
// the projected channels), writes RGBA8 and reads it back top row first.
// Depends on: renderer/gl, renderer/sample, renderer/methods, renderer/slices2d (plan, stacks,
// shaders), renderer/core, renderer/volume.
#include "renderer/slices2d/slices2d.h"

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <map>
#include <string>
#include <vector>

#include "renderer/core/clock.h"
#include "renderer/core/errors.h"
#include "renderer/gl/objects.h"
#include "renderer/gl/pieces.h"
#include "renderer/gl/sample_binding.h"
#include "renderer/methods/methods.h"
#include "renderer/sample/glsl.h"
#include "renderer/sample/sample.h"
#include "renderer/slices2d/plan.h"
#include "renderer/slices2d/shaders.h"
#include "renderer/slices2d/stacks.h"

namespace ivie {

using namespace slices2d;

namespace {

using Clock = std::chrono::steady_clock;

// The most slices x covered pixels x channels a sample-model frame refines by the footprint rule
// (the accuracy suite's zoomed-in float volume: 160² x 28 slices x 4; the lit demo at the
// browser's size is 30 times more).
constexpr double kModelFootprintFragments = 3.2e7;

// Everything a look-up table depends on: a frame with an equal key reuses the uploaded one.
struct LutKey {
  Mode mode = Mode::composite;
  ColorMap colormap;
  PointMap point_map;
  IsoParams iso;
  std::array<double, 2> range{0, 0};
  int size = 0;
  bool operator==(const LutKey&) const = default;
};

// A range with room in it: a constant field still maps to a valid LUT coordinate.
std::array<double, 2> widened(std::array<double, 2> r) {
  if (!(r[1] > r[0])) r[1] = r[0] + 1.0;
  return r;
}

// The look-up tables of one transfer function, on the CPU.
struct LutData {
  std::vector<float> rgba;         // `size` entries over the field's range (mip: mapped range)
  std::vector<float> point_map;    // mip with a point map: colour-LUT coordinate per entry
  std::vector<int> opaque_prefix;  // entries with opacity > 0 before each index
};

LutData build_lut(const Field& f, const RenderParams& p, int n) {
  LutData d;
  d.rgba.resize(static_cast<std::size_t>(n) * 4);
  const auto in = widened(f.range);
  const auto out = widened(sample::mapped_range(f, p.point_map));
  auto value_at = [n](const std::array<double, 2>& r, int i) {
    return r[0] + (r[1] - r[0]) * i / (n - 1);
  };
  auto put = [&](int i, const glm::dvec4& c, double alpha) {
    for (int k = 0; k < 3; ++k)
      d.rgba[static_cast<std::size_t>(i) * 4 + k] = static_cast<float>(c[k]);
    d.rgba[static_cast<std::size_t>(i) * 4 + 3] = static_cast<float>(alpha);
  };
  d.opaque_prefix.assign(static_cast<std::size_t>(n) + 1, 0);
  auto count_opaque = [&](int i, double a) {
    d.opaque_prefix[static_cast<std::size_t>(i) + 1] =
        d.opaque_prefix[static_cast<std::size_t>(i)] + (a > 0.0);
  };
  if (p.mode == Mode::mip) {
    for (int i = 0; i < n; ++i) {
      const glm::dvec4 c = p.colormap.at(value_at(out, i));
      put(i, c, std::clamp(c.a, 0.0, 1.0));
      count_opaque(i, c.a);
    }
    if (!p.point_map.identity()) {
      d.point_map.resize(static_cast<std::size_t>(n));
      for (int i = 0; i < n; ++i) {
        const double t = (p.point_map(value_at(in, i)) - out[0]) / (out[1] - out[0]);
        d.point_map[static_cast<std::size_t>(i)] = static_cast<float>((t * (n - 1) + 0.5) / n);
      }
    }
    return d;
  }
  const double iso_width = sample::iso_width(p.iso, f, p.point_map);
  for (int i = 0; i < n; ++i) {
    const double m = p.point_map(value_at(in, i));
    const glm::dvec4 c = p.colormap.at(m);
    double a = std::clamp(c.a, 0.0, 1.0);
    if (p.mode == Mode::iso) a *= sample::iso_band(p.iso, iso_width, m);
    const double stored =
        p.mode == Mode::boundary ? a : std::max(sample::transmittance_log(a), sample::kOpaqueLog);
    put(i, c, stored);
    count_opaque(i, a);
  }
  return d;
}

gl::Texture make_lut_texture(const gl::Api& gl, GLenum internal, GLenum format,
                             const std::vector<float>& data, int n) {
  gl::Texture t = gl::Texture::create(gl);
  gl.BindTexture(GL_TEXTURE_1D, t.id());
  gl.TexParameteri(GL_TEXTURE_1D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  gl.TexParameteri(GL_TEXTURE_1D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  gl.TexParameteri(GL_TEXTURE_1D, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  gl.TexParameteri(GL_TEXTURE_1D, GL_TEXTURE_BASE_LEVEL, 0);
  gl.TexParameteri(GL_TEXTURE_1D, GL_TEXTURE_MAX_LEVEL, 0);
  gl.TexImage1D(GL_TEXTURE_1D, 0, static_cast<GLint>(internal), n, 0, format, GL_FLOAT,
                data.data());
  return t;
}

// True when some slice lies between two layers (then each fragment mixes two fetches).
bool needs_interpolation(const SlicePlan& plan, const Field& f) {
  const double inv = 1.0 / f.spacing[plan.axis];
  const double last = static_cast<double>(f.dims[plan.axis] - 1);
  for (int i = 0; i < plan.count; ++i) {
    const double layer = std::clamp(plan.position(i) * inv, 0.0, last);
    if (std::abs(layer - std::round(layer)) > 1e-6) return true;
  }
  return false;
}

// One rectangle of one slice, as the vertex shader reads it (a per-instance attribute).
struct Instance {
  float u0, v0, u1, v1;  // world coordinates in the slice's plane
  std::int32_t slice;
};

// World coordinates of the tile edges along in-plane axis b: edge j at texel j * kTile, the last
// at the box's face (render_box: a dimension of 1 is one unit thick).
std::vector<float> tile_edges(const SlicePlan& plan, const Field& f, int b, int tiles) {
  std::vector<float> e(static_cast<std::size_t>(tiles) + 1);
  for (int j = 0; j <= tiles; ++j)
    e[static_cast<std::size_t>(j)] = static_cast<float>(j == 0       ? plan.box.lo[b]
                                                        : j == tiles ? plan.box.hi[b]
                                                                     : j * kTile * f.spacing[b]);
  return e;
}

// The microscopy features (channels, shading, clipping, minip, average, non-finite data) through
// the shared GLSL sample model (renderer/sample/glsl.h): each slice fragment is one sample at
// v_world, a slab of v_weight u_k unit distances along the pixel's ray (perspective: / |cos|);
// composite premultiplied and blended front to back, projections as project_pack() pairs.
constexpr const char* kModelSlice = R"(
#ifndef SEGMENT_DECLARED
uniform float u_k;
uniform vec3 u_eye, u_axis;
in vec3 v_world;
#endif
flat in float v_weight;
out vec4 out_color;
void main() {
  if (!clip_keeps(v_world)) discard;
  float k = v_weight * u_k;
  if (s_perspective) {
    vec3 r = v_world - u_eye;
    k *= length(r) / max(abs(dot(r, u_axis)), 1e-6 * length(r));
  }
#if defined(PROJECTION)
  out_color = project_pack(v_world, k);
#elif defined(PREINTEGRATED)
  // The segment from the slice toward the eye along this pixel's ray (segment_plan()).
  vec3 front;
  float len;
  bool leaves;
  int plan = segment_plan(s_perspective, front, len, leaves);
  vec4 c = vec4(0.0);
  if (plan > 0) {
    segment_start(plan == 1 ? front : v_world);
    c = segment_composite(v_world, plan == 2 ? 0.5 * len : len);
  }
  vec3 color = c.a * c.rgb;
  float alpha = c.a;
  if (leaves) {
    segment_start(v_world);
    vec4 e = segment_composite(v_world, 0.5 * len);
    color += (1.0 - alpha) * e.a * e.rgb;
    alpha += (1.0 - alpha) * e.a;
  }
  if (alpha <= 0.0) discard;
  out_color = vec4(color, alpha);
#else
  vec4 c = sample_composite(v_world, k);
  if (c.a <= 0.0) discard;
  out_color = vec4(c.a * c.rgb, c.a);
#endif
}
)";

// The model's last pass (slice_pixel()): rows flipped like final_fragment_source().
constexpr const char* kModelFinal = R"(
uniform sampler2D u_acc;
uniform vec3 u_background;
uniform int u_height;
out vec4 out_color;
void main() {
  vec4 acc = texelFetch(u_acc, ivec2(int(gl_FragCoord.x), u_height - 1 - int(gl_FragCoord.y)), 0);
  out_color = vec4(slice_pixel(acc, u_background), 1.0);
}
)";

// The distance between neighbouring slices along the axis, world units (a lone slice: one voxel).
double slice_gap(const SlicePlan& plan, const Field& f) {
  return plan.count > 1 ? std::abs(plan.spacing) : f.spacing[plan.axis];
}

// The segment length (unit distances) a frame's segment tables are built for: the slice spacing
// along the central ray, rounded (sample::segment_table_length).
double segment_length(const RenderParams& p, const SlicePlan& plan, const Field& f) {
  const double along =
      std::max(std::abs(CameraRays(p.camera, p.width, p.height).forward()[plan.axis]), 1e-6);
  return sample::segment_table_length(slice_gap(plan, f) / along / f.unit());
}

constexpr const methods::Method& kMethod = methods::get(methods::Id::slices2d);
// The fields the registry lets a frame draw: its channels, or a boundary frame's channels and
// their gradient.
constexpr int kCacheFields = methods::get(methods::Id::slices2d).max_channels;
static_assert(kCacheFields == Slices2dOptions{}.cache_fields &&
                  methods::get(methods::Id::slices2d).max_boundary_channels == kCacheFields - 1,
              "slices2d: the registry's channel limits are what the default stack cache holds");

// Whether a frame needs the shared sample model (the look-up-table path renders the rest): float
// data too, whose NaN, ±Inf and wide ranges the model handles (its tables span the colour map,
// not the data).
bool needs_model(const RenderInput& in, const RenderParams& p) {
  return p.channels.size() > 1 || p.shading.enabled || p.clip.active() || p.mode == Mode::minip ||
         p.mode == Mode::average || in.field->type == SampleType::float32;
}

}  // namespace

struct Slices2dRenderer::State {
  State(gl::Context& c, Slices2dOptions o)
      : context(c), gl(c.gl()), options(o), stacks(c.gl(), o.cache_fields) {}

  gl::Context& context;
  const gl::Api& gl;
  Slices2dOptions options;
  StackCache stacks;
  Slices2dStats stats;
  gl::VertexArray vao;  // per-instance rectangles; the corners come from gl_VertexID
  gl::Buffer instance_buffer;
  std::vector<Instance> instances;  // this frame's, kept to reuse the allocation

  // Look-up tables and what they were made from.
  LutKey lut_key;
  LutData lut;
  gl::Texture lut_texture, point_map_texture;

  // Render targets, kept while frames keep their size.
  int width = 0, height = 0;
  gl::Texture accumulation;
  gl::Framebuffer accumulation_fb;
  gl::Renderbuffer output;
  gl::Framebuffer output_fb;

  std::map<int, gl::Program> slice_programs;
  gl::Program final_programs[2];  // composite, mip
  // The sample model's slice and final programs by sample::glsl::Variant::key(), and what the
  // frame binds to them.
  std::map<int, std::pair<gl::Program, gl::Program>> model_programs;
  gl::SampleBinding binding;
  sample::glsl::Variant model_variant;
  std::vector<sample::glsl::Uniform> model_uniforms;
  sample::glsl::TableImage model_tables;
  std::vector<GLuint> model_stacks;
  GLuint model_boundary = 0;
  std::vector<const Stack*> model_ranges;                  // the channels' stacks, for their tiles
  std::vector<sample::glsl::Visibility> model_visibility;  // over this frame's tables
  sample::SegmentCache segments;  // pre-integration: by classification table and length
  gl::Texture segment_texture;    // the look-up-table path's segment table...
  std::shared_ptr<const sample::SegmentTable> segment_held;  // ...and what it holds

  void ensure_targets(int w, int h);
  int lut_size(const Field& f) const;
  void ensure_lut(const Field& f, const RenderParams& p);
  const gl::Program& slice_program(const SliceVariant& v);
  const gl::Program& final_program(bool mip);
  bool opaque(double lo, double hi, const Field& f) const;
  // Which tiles a frame may leave out.
  enum class Skip {
    nothing,       // mip through a point map: the maximum of mapped values can come from anywhere
    transparent,   // composite, iso, boundary: tiles whose values all have zero opacity
    below_opaque,  // mip: tiles whose values all lie below the first value with opacity (were
                   // one the maximum, the pixel would show the background either way)
    channels,      // the sample model's composite: tiles transparent in every channel
                   // (model_ranges, model_visibility)
    segments,      // pre-integrated composite: transparent tiles, widened by what a segment
                   // between neighbouring slices reaches
  };
  // The frame's rectangles, front to back, without the tiles `skip` leaves out and, with a clip
  // box `keep`, without the tiles and slices outside it (all their fragments would be discarded).
  int build_instances(const Stack& stack, const SlicePlan& plan, const Field& f, Skip skip,
                      const std::optional<Box>& keep = std::nullopt);
  // The slice pass's geometry uniforms (matrices, axes, texture coordinates, slab length).
  void set_geometry(GLuint prog, const RenderParams& p, const SlicePlan& plan, const Field& f);
  // Pre-integration's uniforms (the front slice along each ray, the box) on `prog`.
  void set_segment_geometry(GLuint prog, const RenderParams& p, const SlicePlan& plan,
                            const Field& f);
  // The look-up-table path's segment table (the sample model's) on texture unit 4.
  void bind_segments(GLuint prog, const RenderInput& in, const RenderParams& p,
                     const SlicePlan& plan);
  // Uploads `instances` and draws them in pieces that poll p.cancelled (gl::draw_in_pieces);
  // `stopped` says whether the frame was cancelled before its last piece.
  void draw_instances(const RenderParams& p, const SlicePlan& plan, std::size_t channels);
  bool stopped = false;
  int draw_slices(const RenderInput& in, const RenderParams& p, const SlicePlan& plan);
  void draw_final(const RenderParams& p, const SlicePlan& plan);
  // Both last passes' end: the target's height and the background on `prog` (in use), then the
  // plan's footprint only, flipped (the clear already put the background everywhere else).
  void draw_footprint(GLuint prog, const RenderParams& p, const SlicePlan& plan);
  // The sample model's slice pass and last pass.
  int draw_model(const RenderInput& in, const RenderParams& p, const SlicePlan& plan);
  void draw_model_final(const RenderParams& p, const SlicePlan& plan);
};

void Slices2dRenderer::State::ensure_targets(int w, int h) {
  if (w == width && h == height) return;
  GLint max_rb = 0, max_tex = 0, max_vp[2] = {0, 0};
  gl.GetIntegerv(GL_MAX_RENDERBUFFER_SIZE, &max_rb);
  gl.GetIntegerv(GL_MAX_TEXTURE_SIZE, &max_tex);
  gl.GetIntegerv(GL_MAX_VIEWPORT_DIMS, max_vp);
  const int limit = std::min({max_rb, max_tex, max_vp[0], max_vp[1]});
  if (w > limit || h > limit)
    throw UserError("too_large", w > limit ? "image.width" : "image.height",
                    "image: " + std::to_string(w) + "x" + std::to_string(h) +
                        " exceeds this GL's limit of " + std::to_string(limit) + " pixels a side");
  accumulation = gl::Texture::create(gl);
  gl.BindTexture(GL_TEXTURE_2D, accumulation.id());
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  gl.TexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAX_LEVEL, 0);
  gl.TexImage2D(GL_TEXTURE_2D, 0, options.half_float ? GL_RGBA16F : GL_RGBA32F, w, h, 0, GL_RGBA,
                GL_FLOAT, nullptr);
  accumulation_fb = gl::Framebuffer::create(gl);
  gl.BindFramebuffer(GL_FRAMEBUFFER, accumulation_fb.id());
  gl.FramebufferTexture2D(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_TEXTURE_2D, accumulation.id(),
                          0);
  const GLenum acc_status = gl.CheckFramebufferStatus(GL_FRAMEBUFFER);
  output = gl::Renderbuffer::create(gl);
  gl.BindRenderbuffer(GL_RENDERBUFFER, output.id());
  gl.RenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, w, h);
  output_fb = gl::Framebuffer::create(gl);
  gl.BindFramebuffer(GL_FRAMEBUFFER, output_fb.id());
  gl.FramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, output.id());
  const GLenum out_status = gl.CheckFramebufferStatus(GL_FRAMEBUFFER);
  gl::check_error(gl, "Slices2dRenderer: render targets");
  assert(acc_status == GL_FRAMEBUFFER_COMPLETE && out_status == GL_FRAMEBUFFER_COMPLETE &&
         "Slices2dRenderer::render(): float or RGBA8 render target incomplete");
  (void)acc_status, (void)out_status;
  width = w, height = h;
}

int Slices2dRenderer::State::lut_size(const Field& f) const {
  // 8-bit data: 16 entries per data step. 16-bit and float data: as fine as a 1-D texture
  // allows up to 16384 (4 data steps per entry over a full 16-bit range).
  GLint max_tex = 0;
  gl.GetIntegerv(GL_MAX_TEXTURE_SIZE, &max_tex);
  return std::min(f.type == SampleType::uint8 ? 4096 : 16384, static_cast<int>(max_tex));
}

void Slices2dRenderer::State::ensure_lut(const Field& f, const RenderParams& p) {
  LutKey key{p.mode, p.colormap, p.point_map, p.iso, f.range, lut_size(f)};
  // Iso parameters and the point map only matter where the mode uses them.
  if (p.mode != Mode::iso) key.iso = {};
  if (lut_texture && key == lut_key) return;
  lut = build_lut(f, p, key.size);
  lut_texture = make_lut_texture(gl, GL_RGBA32F, GL_RGBA, lut.rgba, key.size);
  point_map_texture = lut.point_map.empty()
                          ? gl::Texture()
                          : make_lut_texture(gl, GL_R32F, GL_RED, lut.point_map, key.size);
  gl::check_error(gl, "Slices2dRenderer: look-up tables");
  lut_key = std::move(key);
  ++stats.lut_uploads;
}

const gl::Program& Slices2dRenderer::State::slice_program(const SliceVariant& v) {
  auto it = slice_programs.find(v.key());
  if (it == slice_programs.end())
    it = slice_programs
             .emplace(v.key(), gl::make_program(gl, slice_vertex_source(v),
                                                slice_fragment_source(v), "slices2d slice pass"))
             .first;
  return it->second;
}

const gl::Program& Slices2dRenderer::State::final_program(bool mip) {
  gl::Program& prog = final_programs[mip];
  if (!prog)
    prog = gl::make_program(gl, final_vertex_source(), final_fragment_source(mip),
                            "slices2d final pass");
  return prog;
}

bool Slices2dRenderer::State::opaque(double lo, double hi, const Field& f) const {
  const int n = lut_key.size;
  const auto in = widened(f.range);
  // The LUT entries values in [lo, hi] can touch, with the neighbours linear filtering reads.
  auto entry = [&](double v) { return (v - in[0]) / (in[1] - in[0]) * (n - 1); };
  const int a = std::clamp(static_cast<int>(std::floor(entry(lo))), 0, n - 1);
  const int b = std::clamp(static_cast<int>(std::ceil(entry(hi))), 0, n - 1);
  return lut.opaque_prefix[static_cast<std::size_t>(b) + 1] >
         lut.opaque_prefix[static_cast<std::size_t>(a)];
}

int Slices2dRenderer::State::build_instances(const Stack& stack, const SlicePlan& plan,
                                             const Field& f, Skip skip,
                                             const std::optional<Box>& keep) {
  // Named ints, not a structured binding: the lambdas below use them (clang 14 cannot capture
  // structured bindings).
  const std::array<int, 2> axes = plane_axes(plan.axis);
  const int u = axes[0], v = axes[1];
  // Whether [lo, hi] along axis b meets the clip box (with the shader's in_box() slack).
  auto kept = [&](int b, double lo, double hi) {
    if (!keep) return true;
    const double eps = 1e-4 * (plan.box.hi[b] - plan.box.lo[b]) + 1e-6;
    return hi >= keep->lo[b] - eps && lo <= keep->hi[b] + eps;
  };
  const std::vector<float> eu = tile_edges(plan, f, u, stack.tiles_u);
  const std::vector<float> ev = tile_edges(plan, f, v, stack.tiles_v);
  const double inv = 1.0 / f.spacing[plan.axis];
  const double last = static_cast<double>(f.dims[plan.axis] - 1);
  instances.clear();
  int drawn = 0;
  std::vector<char> visible(static_cast<std::size_t>(stack.tiles_u));
  // Pre-integrated slices classify the segments to their neighbours: a tile is drawn when any
  // tile next to it, on any layer between the neighbouring slices, can be visible (a ray moves
  // less than a tile between slices).
  const bool segments =
      skip == Skip::segments || (skip == Skip::channels && model_variant.preintegrated);
  // The lowest and highest value of `st`'s tiles within d of (tv, tu) on layers k0..k1.
  auto reach = [&](const Stack& st, std::int64_t k0, std::int64_t k1, int tv, int tu, int d) {
    std::array<double, 2> r{HUGE_VAL, -HUGE_VAL};
    for (std::int64_t k = k0; k <= k1; ++k)
      for (int jv = std::max(0, tv - d); jv <= std::min(st.tiles_v - 1, tv + d); ++jv)
        for (int ju = std::max(0, tu - d); ju <= std::min(st.tiles_u - 1, tu + d); ++ju) {
          const auto& t = st.range(k, jv, ju);
          r[0] = std::min(r[0], static_cast<double>(t[0]));
          r[1] = std::max(r[1], static_cast<double>(t[1]));
        }
    return r;
  };
  auto layer_of = [&](int i) {
    return std::clamp(plan.position(std::clamp(i, 0, plan.count - 1)) * inv, 0.0, last);
  };
  auto add_slice = [&](int i) {
    if (!kept(plan.axis, plan.position(i), plan.position(i))) return;
    const std::size_t before = instances.size();
    const double layer = layer_of(i);
    const double reach_lo = segments ? std::min(layer_of(i - 1), layer_of(i + 1)) : layer;
    const double reach_hi = segments ? std::max(layer_of(i - 1), layer_of(i + 1)) : layer;
    const auto k0 = static_cast<std::int64_t>(std::floor(std::min(layer, reach_lo)));
    const auto k1 = static_cast<std::int64_t>(std::ceil(std::max(layer, reach_hi)));
    bool all = true;
    for (int tv = 0; tv < stack.tiles_v; ++tv) {
      // Runs of visible tiles in this row become one rectangle each.
      for (int tu = 0; tu < stack.tiles_u; ++tu) {
        // The union of the values every sample (or segment) drawn here can blend.
        const int d = segments ? 1 : 0;
        bool any = skip == Skip::nothing;
        if (skip == Skip::channels)
          for (std::size_t c = 0; c < model_ranges.size() && !any; ++c) {
            const auto r = reach(*model_ranges[c], k0, k1, tv, tu, d);
            any = model_visibility[c].may_be_visible(r[0], r[1]);
          }
        if (skip == Skip::transparent || skip == Skip::segments || skip == Skip::below_opaque) {
          const auto r = reach(stack, k0, k1, tv, tu, d);
          any = opaque(skip == Skip::below_opaque ? f.range[0] : r[0], r[1], f);
        }
        visible[static_cast<std::size_t>(tu)] =
            any && kept(u, eu[static_cast<std::size_t>(tu)], eu[static_cast<std::size_t>(tu) + 1]) &&
            kept(v, ev[static_cast<std::size_t>(tv)], ev[static_cast<std::size_t>(tv) + 1]);
        all = all && visible[static_cast<std::size_t>(tu)];
      }
      for (int tu = 0; tu < stack.tiles_u;) {
        if (!visible[static_cast<std::size_t>(tu)]) {
          ++tu;
          continue;
        }
        const int start = tu;
        while (tu < stack.tiles_u && visible[static_cast<std::size_t>(tu)]) ++tu;
        instances.push_back({eu[static_cast<std::size_t>(start)], ev[static_cast<std::size_t>(tv)],
                             eu[static_cast<std::size_t>(tu)], ev[static_cast<std::size_t>(tv) + 1],
                             i});
      }
    }
    if (all) {  // the whole slice: one rectangle instead of a row each
      instances.resize(before);
      instances.push_back({eu.front(), ev.front(), eu.back(), ev.back(), i});
    }
    drawn += instances.size() > before;
  };
  for (int i = plan.split; i < plan.count; ++i) add_slice(i);
  for (int i = plan.split - 1; i >= 0; --i) add_slice(i);
  return drawn;
}

void Slices2dRenderer::State::set_geometry(GLuint prog, const RenderParams& p,
                                           const SlicePlan& plan, const Field& f) {
  const int a = plan.axis;
  const auto [u, v] = plane_axes(a);
  const bool perspective = p.camera.projection == Projection::perspective;
  auto loc = [&](const char* name) { return gl.GetUniformLocation(prog, name); };
  auto vec3 = [&](const char* name, const glm::dvec3& x) {
    gl.Uniform3f(loc(name), static_cast<float>(x.x), static_cast<float>(x.y),
                 static_cast<float>(x.z));
  };
  auto real = [&](const char* name, double x) { gl.Uniform1f(loc(name), static_cast<float>(x)); };
  const CameraRays rays(p.camera, p.width, p.height);
  const glm::mat4 mvp(rays.projection_matrix(plan.near, plan.far) * rays.view_matrix());
  gl.UniformMatrix4fv(loc("u_mvp"), 1, GL_FALSE, &mvp[0][0]);
  glm::dvec3 axis_u(0.0), axis_v(0.0), axis(0.0);
  axis_u[u] = 1.0, axis_v[v] = 1.0, axis[a] = 1.0;
  vec3("u_axis_u", axis_u), vec3("u_axis_v", axis_v), vec3("u_axis", axis);
  // Texel centres sit on the voxels: coordinate (x / s + 0.5) / n.
  auto dim = [&](int b) { return static_cast<double>(f.dims[b]); };
  auto tc_scale = [&](int b) { return 1.0 / (f.spacing[b] * dim(b)); };
  auto tc_offset = [&](int b) { return 0.5 / dim(b); };
  gl.Uniform2f(loc("u_tc_scale"), static_cast<float>(tc_scale(u)), static_cast<float>(tc_scale(v)));
  gl.Uniform2f(loc("u_tc_offset"), static_cast<float>(tc_offset(u)),
               static_cast<float>(tc_offset(v)));
  real("u_first_pos", plan.first), real("u_spacing", plan.count > 1 ? plan.spacing : 0.0);
  real("u_layer_scale", 1.0 / f.spacing[a]);
  real("u_last_layer", static_cast<double>(f.dims[a] - 1));
  gl.Uniform1i(loc("u_count"), plan.count);
  const double k = plan.spacing / f.unit();
  real("u_k", perspective ? k : k / std::abs(rays.forward()[a]));
  vec3("u_eye", p.camera.eye);
}

void Slices2dRenderer::State::set_segment_geometry(GLuint prog, const RenderParams& p,
                                                   const SlicePlan& plan, const Field& f) {
  auto loc = [&](const char* name) { return gl.GetUniformLocation(prog, name); };
  auto vec3 = [&](const char* name, const glm::dvec3& x) {
    gl.Uniform3f(loc(name), static_cast<float>(x.x), static_cast<float>(x.y),
                 static_cast<float>(x.z));
  };
  vec3("u_forward", CameraRays(p.camera, p.width, p.height).forward());
  gl.Uniform1f(loc("u_slice_gap"), static_cast<float>(slice_gap(plan, f)));
  const double s0 = plan.position(0), s1 = plan.position(plan.count - 1);
  gl.Uniform2f(loc("u_slice_range"), static_cast<float>(std::min(s0, s1)),
               static_cast<float>(std::max(s0, s1)));
  const Box box = render_box(f);
  vec3("u_box_lo", box.lo), vec3("u_box_hi", box.hi);
}

void Slices2dRenderer::State::bind_segments(GLuint prog, const RenderInput& in,
                                            const RenderParams& p, const SlicePlan& plan) {
  // The sample model's segment table of this channel (over its colour map's interval).
  const Field& f = *in.field;
  const sample::ChannelTables tables = sample::make_tables(channel_views(in, p).front(), p);
  auto table =
      segments.get(tables.classified, segment_length(p, plan, f), sample::segment_tolerance(p));
  gl.ActiveTexture(GL_TEXTURE4);  // unit 0 holds the stack
  if (table != segment_held) {
    gl::upload_segments(gl, segment_texture, table->values, table->n);
    segment_held = std::move(table);
    ++stats.lut_uploads;
  }
  set_segment_geometry(prog, p, plan, f);
  const std::array<float, 4> seg = sample::glsl::segment_uniform(tables.classified);
  gl.Uniform4f(gl.GetUniformLocation(prog, "s_seg[0]"), seg[0], seg[1], seg[2], seg[3]);
  gl.Uniform1f(gl.GetUniformLocation(prog, "u_texel"), static_cast<float>(texel_scale(f.type)));
  gl.Uniform1i(gl.GetUniformLocation(prog, "s_segments"), 4);
  gl.BindTexture(GL_TEXTURE_2D_ARRAY, segment_texture.id());
  gl.ActiveTexture(GL_TEXTURE0);
}

int Slices2dRenderer::State::draw_slices(const RenderInput& in, const RenderParams& p,
                                         const SlicePlan& plan) {
  const Field& f = *in.field;
  const int a = plan.axis;
  const Stack& stack = stacks.get(f, a);
  const Stack* gradient = p.mode == Mode::boundary ? &stacks.get(*in.gradient, a) : nullptr;
  const bool mip = p.mode == Mode::mip;
  const bool perspective = p.camera.projection == Projection::perspective;
  SliceVariant variant;
  // Pre-integrated on request, and by default on sharp scenes (sample::sharp_scene): on llvmpipe
  // it costs 3.5-6 times the samples alone and loses 1-2 dB on smooth 16-bit data, while it gains
  // 9-13 dB on binary skeletons (docs/sample.md).
  const bool segments = methods::preintegrates(kMethod, in, p) && !gradient;
  variant.kind = mip        ? (lut.point_map.empty() ? SliceKind::mip : SliceKind::mip_mapped)
                 : gradient ? SliceKind::boundary
                 : segments ? SliceKind::segments
                            : SliceKind::composite;
  variant.perspective = perspective;
  variant.interpolate = needs_interpolation(plan, f);
  const GLuint prog = slice_program(variant).id();
  gl.UseProgram(prog);
  auto loc = [&](const char* name) { return gl.GetUniformLocation(prog, name); };
  auto real = [&](const char* name, double x) { gl.Uniform1f(loc(name), static_cast<float>(x)); };
  set_geometry(prog, p, plan, f);
  const double scale = texel_scale(f.type);
  const auto range = widened(f.range);
  const int n = lut_key.size;
  real("u_lut_a", scale / (range[1] - range[0]) * (n - 1) / n);
  real("u_lut_b", (0.5 - range[0] / (range[1] - range[0]) * (n - 1)) / n);
  gl.Uniform1i(loc("u_stack"), 0), gl.Uniform1i(loc("u_lut"), 1);
  gl.Uniform1i(loc("u_gradient"), 2), gl.Uniform1i(loc("u_point_map"), 3);
  gl.ActiveTexture(GL_TEXTURE0);
  gl.BindTexture(GL_TEXTURE_2D_ARRAY, stack.texture.id());
  gl.ActiveTexture(GL_TEXTURE1);
  gl.BindTexture(GL_TEXTURE_1D, lut_texture.id());
  if (gradient) {
    const sample::BoundaryFactor b = sample::boundary_factor(p.boundary, *in.gradient);
    real("u_gradient_scale", texel_scale(in.gradient->type));
    real("u_threshold", b.threshold);
    real("u_inv_scale", b.inv_scale);
    gl.ActiveTexture(GL_TEXTURE2);
    gl.BindTexture(GL_TEXTURE_2D_ARRAY, gradient->texture.id());
  }
  if (point_map_texture) {
    gl.ActiveTexture(GL_TEXTURE3);
    gl.BindTexture(GL_TEXTURE_1D, point_map_texture.id());
  }
  gl.ActiveTexture(GL_TEXTURE0);

  // Front to back, colours not premultiplied: C += (1 - A) a' c, A += (1 - A) a' (the slice
  // writes a' c, a'); mip by the maximum.
  gl::begin_slice_blending(gl, p.mode);
  // Front-to-back order; tiles that cannot change the image are not drawn.
  if (segments) bind_segments(prog, in, p, plan);
  const int drawn = build_instances(stack, plan, f,
                                    segments                ? Skip::segments
                                    : !mip                  ? Skip::transparent
                                    : lut.point_map.empty() ? Skip::below_opaque
                                                            : Skip::nothing);
  draw_instances(p, plan, 1);
  gl::end_slice_blending(gl);
  return drawn;
}

void Slices2dRenderer::State::draw_instances(const RenderParams& p, const SlicePlan& plan,
                                             std::size_t channels) {
  gl.BindVertexArray(vao.id());
  gl.BindBuffer(GL_ARRAY_BUFFER, instance_buffer.id());
  gl.BufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(instances.size() * sizeof(Instance)),
                instances.data(), GL_STREAM_DRAW);
  // GL 3.3 has no base instance: a piece's first rectangle is where its attributes start.
  const double fragments = static_cast<double>(plan.count) * (plan.x1 - plan.x0) *
                           (plan.y1 - plan.y0) *
                           static_cast<double>(std::max<std::size_t>(channels, 1));
  constexpr auto stride = static_cast<GLsizei>(sizeof(Instance));
  stopped = !gl::draw_in_pieces(
      gl, instances.size(), fragments, 1, p.cancelled, [&](std::size_t first, std::size_t count) {
        const std::size_t at = first * sizeof(Instance);
        gl.VertexAttribPointer(0, 4, GL_FLOAT, GL_FALSE, stride, reinterpret_cast<const void*>(at));
        gl.VertexAttribIPointer(1, 1, GL_INT, stride,
                                reinterpret_cast<const void*>(at + offsetof(Instance, slice)));
        gl.DrawArraysInstanced(GL_TRIANGLE_STRIP, 0, 4, static_cast<GLsizei>(count));
      });
  gl.BindBuffer(GL_ARRAY_BUFFER, 0);
}

void Slices2dRenderer::State::draw_final(const RenderParams& p, const SlicePlan& plan) {
  const bool mip = p.mode == Mode::mip;
  const GLuint prog = final_program(mip).id();
  gl.UseProgram(prog);
  gl.Uniform1i(gl.GetUniformLocation(prog, "u_acc"), 0);
  gl.Uniform1i(gl.GetUniformLocation(prog, "u_lut"), 1);
  gl.ActiveTexture(GL_TEXTURE0);
  gl.BindTexture(GL_TEXTURE_2D, accumulation.id());
  gl.ActiveTexture(GL_TEXTURE1);
  gl.BindTexture(GL_TEXTURE_1D, lut_texture.id());
  gl.ActiveTexture(GL_TEXTURE0);
  draw_footprint(prog, p, plan);
}

void Slices2dRenderer::State::draw_footprint(GLuint prog, const RenderParams& p,
                                             const SlicePlan& plan) {
  gl.Uniform1i(gl.GetUniformLocation(prog, "u_height"), height);
  gl.Uniform3f(gl.GetUniformLocation(prog, "u_background"), static_cast<float>(p.background.r),
               static_cast<float>(p.background.g), static_cast<float>(p.background.b));
  gl.Enable(GL_SCISSOR_TEST);
  gl.Scissor(plan.x0, height - plan.y1, plan.x1 - plan.x0, plan.y1 - plan.y0);
  gl.BindVertexArray(vao.id());
  gl.DrawArrays(GL_TRIANGLES, 0, 3);
  gl.Disable(GL_SCISSOR_TEST);
}

int Slices2dRenderer::State::draw_model(const RenderInput& in, const RenderParams& p,
                                        const SlicePlan& plan) {
  const std::vector<ChannelView> channels = channel_views(in, p);
  const int a = plan.axis;
  model_stacks.clear(), model_ranges.clear(), model_visibility.clear();
  std::vector<sample::ChannelTables> tables;
  std::vector<double> scales;
  for (const ChannelView& ch : channels) {
    model_ranges.push_back(&stacks.get(*ch.field, a));
    model_stacks.push_back(model_ranges.back()->texture.id());
    tables.push_back(sample::make_tables(ch, p));
    scales.push_back(texel_scale(ch.field->type));
  }
  for (const sample::ChannelTables& t : tables) model_visibility.emplace_back(t.classified);
  // Pre-integrated on request and on sharp scenes, like the look-up-table path (its segments
  // cost 6-7 times its samples on llvmpipe).
  const bool preintegrated = methods::preintegrates(kMethod, in, p);
  model_variant = {static_cast<int>(channels.size()), p.mode, p.shading.enabled,
                   sample::glsl::Fetch::stack2d,      false,  preintegrated};
  auto it = model_programs.find(model_variant.key());
  if (it == model_programs.end()) {
    const std::string model =
        std::string("#version 330 core\n") + sample::glsl::source(model_variant);
    // The slice pass's own uniforms precede the shared segment geometry that reads them.
    const std::string plan_source =
        preintegrated ? "uniform float u_k;\nuniform vec3 u_eye, u_axis;\nin vec3 v_world;\n"
                        "#define SEGMENT_KEEPS(p) clip_keeps(p)\n" +
                            segment_plan_source() + "#define SEGMENT_DECLARED\n"
                      : std::string();
    SliceVariant geometry;  // the vertex stage: v_world and v_weight
    geometry.perspective = p.camera.projection == Projection::perspective;
    it = model_programs
             .emplace(model_variant.key(),
                      std::pair{gl::make_program(gl, slice_vertex_source(geometry),
                                                 model + plan_source + kModelSlice,
                                                 "slices2d model slice"),
                                gl::make_program(gl, final_vertex_source(), model + kModelFinal,
                                                 "slices2d model final")})
             .first;
  }
  const bool boundary = p.mode == Mode::boundary;
  model_boundary = boundary ? stacks.get(*in.gradient, a).texture.id() : 0;
  model_uniforms =
      sample::glsl::uniforms(model_variant, channels, tables, scales, p, in.gradient.get(),
                             boundary ? texel_scale(in.gradient->type) : 1.0, a);
  std::vector<std::shared_ptr<const sample::SegmentTable>> held;  // for this frame
  std::vector<const sample::SegmentTable*> segment_tables;
  if (preintegrated)
    for (const sample::ChannelTables& t : tables) {
      held.push_back(segments.get(t.classified, segment_length(p, plan, *in.field),
                                  sample::segment_tolerance(p)));
      segment_tables.push_back(held.back().get());
    }
  model_tables = sample::glsl::table_image(tables, segment_tables);
  const GLuint prog = it->second.first.id();
  binding.bind(gl, prog, model_variant, model_uniforms, model_tables, model_stacks, {},
               model_boundary, 0);
  set_geometry(prog, p, plan, *in.field);
  if (preintegrated) set_segment_geometry(prog, p, plan, *in.field);

  gl::begin_slice_blending(gl, p.mode);
  // Composite skips tiles transparent in every channel (integer data: float tiles' ranges do
  // not keep NaN apart); the projections draw every tile (a mean or minimum needs them all).
  const bool skip = (p.mode == Mode::composite || p.mode == Mode::iso) &&
                    std::none_of(channels.begin(), channels.end(), [](const ChannelView& ch) {
                      return ch.field->type == SampleType::float32;
                    });
  const int drawn = build_instances(*model_ranges.front(), plan, *in.field,
                                    skip ? Skip::channels : Skip::nothing, p.clip.box);
  draw_instances(p, plan, channels.size());
  gl::end_slice_blending(gl);
  return drawn;
}

void Slices2dRenderer::State::draw_model_final(const RenderParams& p, const SlicePlan& plan) {
  const GLuint prog = model_programs.at(model_variant.key()).second.id();
  const int unit = binding.bind(gl, prog, model_variant, model_uniforms, model_tables, model_stacks,
                                {}, model_boundary, 0);
  gl.Uniform1i(gl.GetUniformLocation(prog, "u_acc"), unit);
  gl.ActiveTexture(static_cast<GLenum>(GL_TEXTURE0 + unit));
  gl.BindTexture(GL_TEXTURE_2D, accumulation.id());
  gl.ActiveTexture(GL_TEXTURE0);
  draw_footprint(prog, p, plan);
}

Slices2dRenderer::Slices2dRenderer(gl::Context& context, Slices2dOptions options)
    : s_(std::make_unique<State>(context, options)) {
  const gl::Api& gl = s_->gl;
  s_->vao = gl::VertexArray::create(gl);
  s_->instance_buffer = gl::Buffer::create(gl);
  gl.BindVertexArray(s_->vao.id());
  gl.BindBuffer(GL_ARRAY_BUFFER, s_->instance_buffer.id());
  constexpr auto stride = static_cast<GLsizei>(sizeof(Instance));
  gl.EnableVertexAttribArray(0);
  gl.VertexAttribPointer(0, 4, GL_FLOAT, GL_FALSE, stride, nullptr);
  gl.VertexAttribDivisor(0, 1);
  gl.EnableVertexAttribArray(1);
  gl.VertexAttribIPointer(1, 1, GL_INT, stride,
                          reinterpret_cast<const void*>(offsetof(Instance, slice)));
  gl.VertexAttribDivisor(1, 1);
  gl.BindVertexArray(0);
  gl.BindBuffer(GL_ARRAY_BUFFER, 0);
}

Slices2dRenderer::~Slices2dRenderer() = default;

std::string Slices2dRenderer::device() const { return s_->context.renderer(); }

const Slices2dStats& Slices2dRenderer::stats() const { return s_->stats; }

RenderResult Slices2dRenderer::render(const RenderInput& input, const RenderParams& p) {
  const auto start = Clock::now();
  // Slices on fixed layers find no iso-surface crossings; the projection pairs of two channels
  // fit one RGBA target; every field a frame draws (each channel's, a boundary gradient) must
  // stay resident in the stack cache while it draws (the registry's limits, kCacheFields).
  assert(methods::renderable(methods::Id::slices2d, input, p) &&
         "Slices2dRenderer::render(): a frame methods::renderable() refuses");
  assert(s_->options.cache_fields >= kCacheFields &&
         "Slices2dRenderer::render(): a stack cache smaller than the registry's channel limit");
  State& s = *s_;
  const gl::Api& gl = s.gl;
  s.context.make_current();
  const Field& f = *input.field;
  const bool model = needs_model(input, p);
  s.ensure_targets(p.width, p.height);
  if (!model) s.ensure_lut(f, p);
  // The sample model's frames (channels, shading, clip, float data) cost 5-10 times the
  // look-up-table path's on llvmpipe: the footprint rule refines them only while the frame stays
  // within kModelFootprintFragments fragments per channel (a small volume zoomed in), else they
  // keep one slice per layer (the lit two-channel demo's browser stills would take > 30 s).
  const int min_factor = static_cast<int>(std::ceil(p.slice_factor - 1e-9));
  SlicePlan plan = plan_slices(f, p.camera, p.width, p.height, p.slices, kMaxFootprintFactor, min_factor);
  if (model && static_cast<double>(plan.count) * (plan.x1 - plan.x0) * (plan.y1 - plan.y0) *
                       static_cast<double>(std::max<std::size_t>(input.channels.size(), 1)) >
                   kModelFootprintFragments)
    plan = plan_slices(f, p.camera, p.width, p.height, p.slices, 1, min_factor);

  gl.BindFramebuffer(GL_FRAMEBUFFER, s.accumulation_fb.id());
  gl.Viewport(0, 0, p.width, p.height);
  gl.Enable(GL_SCISSOR_TEST);
  gl.Scissor(plan.x0, plan.y0, plan.x1 - plan.x0, plan.y1 - plan.y0);
  const float none = model ? sample::glsl::projection_clear(p.mode) : -1.0f;
  const bool projection = sample::is_projection(p.mode);
  const float clear[4] = {projection ? none : 0.0f, 0.0f, model && projection ? none : 0.0f, 0.0f};
  gl.ClearBufferfv(GL_COLOR, 0, clear);
  gl.Disable(GL_SCISSOR_TEST);
  s.stopped = false;
  const int drawn =
      plan.visible ? (model ? s.draw_model(input, p, plan) : s.draw_slices(input, p, plan)) : 0;

  if (!s.stopped) {  // a frame cancelled between pieces is discarded: no last pass
    gl.BindFramebuffer(GL_FRAMEBUFFER, s.output_fb.id());
    gl.ClearColor(static_cast<float>(p.background.r), static_cast<float>(p.background.g),
                  static_cast<float>(p.background.b), 1.0f);
    gl.Clear(GL_COLOR_BUFFER_BIT);
    if (plan.visible) model ? s.draw_model_final(p, plan) : s.draw_final(p, plan);
  }
  RenderResult result;
  result.slices = plan.count;
  result.readback_ms = gl::end_frame(gl, !s.stopped, p.width, p.height, result.image,
                                     "Slices2dRenderer::render()");

  s.stats.axis = plan.axis;
  s.stats.slices = plan.count;
  s.stats.drawn = drawn;
  s.stats.rectangles = plan.visible ? static_cast<int>(s.instances.size()) : 0;
  s.stats.texture_uploads = s.stacks.uploads();
  result.render_ms = ms_since(start);
  return result;
}

std::size_t Slices2dRenderer::resident_bytes() const { return s_->stacks.bytes(); }

void Slices2dRenderer::trim(std::size_t max_bytes) { s_->stacks.trim(max_bytes); }

}  // namespace ivie
