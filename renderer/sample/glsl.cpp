// GLSL generation of the sample model and its per-frame uniforms. Depends on:
// renderer/sample (tables, shading, clipping), renderer/core (errors), renderer/volume.
#include "renderer/sample/glsl.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <span>
#include <string>

#include "renderer/core/errors.h"

namespace ivie::sample::glsl {

namespace {

// Replaces every "$c" in `text` by the channel number.
std::string per_channel(std::string text, int c) {
  const std::string n = std::to_string(c);
  for (std::size_t at = text.find("$c"); at != std::string::npos; at = text.find("$c", at))
    text.replace(at, 2, n);
  return text;
}

// The fetch of sampler `name` at world point x, in data units times `scale`.
std::string fetch_function(Fetch f, const std::string& fn, const std::string& name,
                           const std::string& scale) {
  if (f == Fetch::texture3d)
    return "uniform sampler3D " + name + ";\nfloat " + fn +
           "(vec3 x) {\n  return (s_exact ? exact(" + name + ", x) : texture(" + name +
           ", x * s_tc_scale + s_tc_offset).r) * " + scale + ";\n}\n";
  // Two bilinear layers mixed: trilinear, like the reference (the second fetch only between
  // layers, so a NaN in the next layer does not leak onto an exact layer).
  const std::string layer =
      "(s_exact ? exact2(" + name + ", w, L) : texture(" + name + ", vec3(tc, L)).r)";
  auto at = [&](const std::string& l) {
    std::string t = layer;
    for (std::size_t p = t.find('L'); p != std::string::npos; p = t.find('L', p + l.size()))
      t.replace(p, 1, l);
    return t;
  };
  return "uniform sampler2DArray " + name + ";\nfloat " + fn + R"((vec3 x) {
  vec2 w = vec2(dot(x, s_axis_u), dot(x, s_axis_v)), tc = w * s_tc_scale2 + s_tc_offset2;
  float layer = clamp(dot(x, s_axis_w) * s_layer_scale, 0.0, s_last_layer);
  float l0 = min(floor(layer), max(s_last_layer - 1.0, 0.0)), f = layer - l0;
  float a = )" +
         at("l0") + R"(;
  if (f > 0.0) a = mix(a, )" +
         at("l0 + 1.0") + R"(, f);
  return a * )" +
         scale + R"(;
}
)";
}

// Trilinear interpolation in the shader, in float, like the reference's: texture units weigh
// texels with 8 fractional bits (llvmpipe, and GPUs), which is 1/512 of a cell's value spread:
// invisible on ordinary data, but a map over a sub-range far narrower than the data's (values
// 1e-30 .. 1e30, a map over [1e-30, 1e-10]) then reads values off by more than its width.
constexpr const char* kExact = R"(
uniform vec3 s_tc_scale, s_tc_offset;  // texel centres on the voxels
uniform bool s_exact;                  // filter in the shader (see sample::glsl::uniforms)
uniform vec3 s_voxel_inv, s_vmax;
float exact(sampler3D s, vec3 x) {
  vec3 g = clamp(x * s_voxel_inv, vec3(0.0), s_vmax);
  ivec3 i0 = ivec3(min(floor(g), max(s_vmax - 1.0, vec3(0.0))));
  vec3 f = g - vec3(i0);
  ivec3 i1 = min(i0 + 1, ivec3(s_vmax));
  float c00 = mix(texelFetch(s, i0, 0).r, texelFetch(s, ivec3(i1.x, i0.y, i0.z), 0).r, f.x);
  float c10 = mix(texelFetch(s, ivec3(i0.x, i1.y, i0.z), 0).r, texelFetch(s, ivec3(i1.x, i1.y, i0.z), 0).r, f.x);
  float c01 = mix(texelFetch(s, ivec3(i0.x, i0.y, i1.z), 0).r, texelFetch(s, ivec3(i1.x, i0.y, i1.z), 0).r, f.x);
  float c11 = mix(texelFetch(s, ivec3(i0.x, i1.y, i1.z), 0).r, texelFetch(s, i1, 0).r, f.x);
  return mix(mix(c00, c10, f.y), mix(c01, c11, f.y), f.z);
}
)";

// The same for 2-D stacks: bilinear in the shader within a layer (texelFetch), at world
// coordinates w of the in-layer axes.
constexpr const char* kExact2 = R"(
uniform vec3 s_axis_u, s_axis_v, s_axis_w;  // in-layer axes, slicing axis
uniform vec2 s_tc_scale2, s_tc_offset2;
uniform float s_layer_scale, s_last_layer;
uniform bool s_exact;
uniform vec2 s_voxel_inv2, s_vmax2;
float exact2(sampler2DArray s, vec2 w, float layer) {
  vec2 g = clamp(w * s_voxel_inv2, vec2(0.0), s_vmax2);
  ivec2 i0 = ivec2(min(floor(g), max(s_vmax2 - 1.0, vec2(0.0))));
  vec2 f = g - vec2(i0);
  ivec2 i1 = min(i0 + 1, ivec2(s_vmax2));
  int l = int(layer);
  float c0 = mix(texelFetch(s, ivec3(i0, l), 0).r, texelFetch(s, ivec3(i1.x, i0.y, l), 0).r, f.x);
  float c1 = mix(texelFetch(s, ivec3(i0.x, i1.y, l), 0).r, texelFetch(s, ivec3(i1, l), 0).r, f.x);
  return mix(c0, c1, f.y);
}
)";

// sample::transmittance_log, opacity_of_log and corrected_opacity: log1p and expm1 as series
// where float would cancel (1e-4 per unit over thousands of slices stays accurate).
constexpr const char* kOpacity = R"(
float transmittance_log(float a) {
  a = clamp(a, 0.0, 1.0);
  return a < 0.01 ? -a * (1.0 + a * (0.5 + a * (1.0 / 3.0))) : log(1.0 - a);
}
float opacity_of_log(float e) {
  return e > -0.01 ? -e * (1.0 + e * (0.5 + e * (1.0 / 6.0))) : 1.0 - exp(e);
}
float corrected(float a, float len) {
  return a >= 1.0 ? 1.0 : opacity_of_log(len * transmittance_log(a));
}
)";

// sample::BoundaryFactor.
constexpr const char* kBoundary = R"(
float boundary_factor(float g, float threshold, float inv_scale) {
  return inv_scale > 0.0 ? clamp((g - threshold) * inv_scale, 0.0, 1.0)
                         : (g > threshold ? 1.0 : 0.0);
}
)";

constexpr const char* kCommon = R"(
uniform sampler2D s_tables;  // three rows per channel: classified, mapped, colours
uniform vec4 s_class[CHANNELS], s_mapped[CHANNELS], s_colors[CHANNELS];  // lo, hi, n - 1, scale
uniform float s_texel[CHANNELS];  // texel -> data units
uniform float s_floor[CHANNELS];  // gradient magnitude below which a sample is unshaded
uniform vec3 s_spacing;
uniform vec4 s_shading;  // ambient, diffuse, specular, shininess
uniform bool s_perspective;
uniform vec3 s_eye, s_to_eye;  // the headlight: at the eye, or along s_to_eye (orthographic)
uniform bool s_clip_box;
uniform vec3 s_clip_lo, s_clip_hi;
uniform int s_plane_count;
uniform vec4 s_planes[MAX_PLANES];

// sample::Table::at: linear between entries, clamped outside [lo, hi] (clamping first keeps
// +-Inf finite); t.z < 0: no table.
vec4 table_at(int row, vec4 t, float v) {
  float x = clamp((clamp(v, t.x, t.y) - t.x) * t.w, 0.0, t.z);
  int i = min(int(x), max(int(t.z) - 1, 0));
  vec4 a = texelFetch(s_tables, ivec2(i, row), 0);
  vec4 b = texelFetch(s_tables, ivec2(min(i + 1, int(t.z)), row), 0);
  return mix(a, b, x - float(i));
}

vec3 to_eye(vec3 x) {
  vec3 d = s_eye - x;
  return s_perspective && dot(d, d) > 0.0 ? normalize(d) : s_to_eye;
}

// sample::shade: c (ambient + diffuse |n.l|) + specular |n.l|^shininess, clamped.
// |g| is taken of g over its largest component: length(g) in float overflows past 1.8e19.
vec3 shade_with(vec3 c, vec3 g, vec3 l, float floor_, vec4 k) {
  float m = max(max(abs(g.x), abs(g.y)), abs(g.z));
  vec3 u = g / m;
  float lu = length(u), len = lu * m;
  if (!(len >= floor_) || isinf(len) || isnan(len)) return c;
  float nl = min(abs(dot(u, l)) / lu, 1.0);
  return clamp(c * (k.x + k.y * nl) + k.z * pow(nl, k.w), 0.0, 1.0);
}
vec3 shade(vec3 c, vec3 g, vec3 l, float floor_) { return shade_with(c, g, l, floor_, s_shading); }

bool clip_keeps(vec3 x) {
  if (s_clip_box && (any(lessThan(x, s_clip_lo)) || any(greaterThan(x, s_clip_hi)))) return false;
  for (int i = 0; i < s_plane_count; ++i)
    if (dot(s_planes[i].xyz, x) + s_planes[i].w < 0.0) return false;
  return true;
}

// sample::clip_ray: the kept part of the ray is one interval.
bool clip_interval(vec3 o, vec3 d, inout float t0, inout float t1) {
  if (s_clip_box)
    for (int a = 0; a < 3; ++a) {
      if (d[a] == 0.0) {
        if (o[a] < s_clip_lo[a] || o[a] > s_clip_hi[a]) return false;
        continue;
      }
      float ta = (s_clip_lo[a] - o[a]) / d[a], tb = (s_clip_hi[a] - o[a]) / d[a];
      t0 = max(t0, min(ta, tb));
      t1 = min(t1, max(ta, tb));
    }
  for (int i = 0; i < s_plane_count; ++i) {
    float at0 = dot(s_planes[i].xyz, o) + s_planes[i].w, slope = dot(s_planes[i].xyz, d);
    if (slope == 0.0) {
      if (at0 < 0.0) return false;
    } else if (slope > 0.0) {
      t0 = max(t0, -at0 / slope);
    } else {
      t1 = min(t1, -at0 / slope);
    }
  }
  return t1 > t0;
}
)";

constexpr const char* kChannel = R"(
float mapped_$c(float v) { return s_mapped[$c].z < 0.0 ? v : table_at(3 * $c + 1, s_mapped[$c], v).r; }
vec4 classify_$c(float v) { return isnan(v) ? vec4(0.0) : table_at(3 * $c, s_class[$c], v); }
vec4 color_$c(float m) { return table_at(3 * $c + 2, s_colors[$c], m); }
float field_$c(vec3 x) { return mapped_$c(raw_$c(x)); }
vec3 gradient_$c(vec3 x) {
#ifdef GRADIENT_TEXTURES
  return texture(s_gradient$c, x * s_tc_scale + s_tc_offset).rgb * s_grad_scale[$c];
#endif
  vec3 dx = vec3(s_spacing.x, 0.0, 0.0), dy = vec3(0.0, s_spacing.y, 0.0),
       dz = vec3(0.0, 0.0, s_spacing.z);
  return vec3(field_$c(x + dx) - field_$c(x - dx), field_$c(x + dy) - field_$c(x - dy),
              field_$c(x + dz) - field_$c(x - dz)) / (2.0 * s_spacing);
}
)";

// One channel's term of sample_composite().
constexpr const char* kMixTerm = R"(
  {
    vec4 k = classify_$c(raw_$c(x));
    BOUNDARY_FACTOR
    if (k.a > 0.0) {
      float a = corrected(k.a, len);
      vec3 c = k.rgb;
#ifdef SHADING
      c = shade(c, gradient_$c(x), to_eye(x), s_floor[$c]);
#endif
      weighted += a * c;
      weight += a;
      transmit *= 1.0 - a;
    }
  }
)";

// Pre-integrated segments (sample::SegmentTable::segment, sample::mix_segment).
constexpr const char* kSegments = R"(
uniform sampler2DArray s_segments;  // layer c: channel c's segment table, texel (front, back)
uniform vec4 s_seg[CHANNELS];       // lo, hi, (n - 1) / (hi - lo) (0: one value), n
float s_front[CHANNELS];            // the segment's front: raw values...
vec3 s_front_g[CHANNELS];           // ...and gradients (shaded)

// SegmentTable::entry: bilinear between entries (the texture unit's), clamped into [lo, hi].
vec4 segment_entry(int c, float f, float b) {
  vec4 t = s_seg[c];
  vec2 p = clamp((clamp(vec2(f, b), t.x, t.y) - t.x) * t.z, 0.0, t.w - 1.0);
  return texture(s_segments, vec3((p + 0.5) / t.w, float(c)));
}
// sample::segment_opacity: 1 - exp(-e len).
float segment_opacity(float e, float len) { return opacity_of_log(-e * len); }
vec4 segment_piece(int c, float f, float b, float len) {
  vec4 e = segment_entry(c, f, b);
  return vec4(e.rgb, segment_opacity(e.a, len));
}
// SegmentTable::segment: (colour, opacity) of the segment f -> b, `len` units long; a segment
// that leaves [lo, hi] is cut where it crosses them and its pieces composited front to back.
vec4 segment_of(int c, float f, float b, float len) {
  if (isnan(f) || isnan(b)) return vec4(0.0);
  vec4 t = s_seg[c];
  if (!(t.y > t.x) || f == b || (min(f, b) >= t.x && max(f, b) <= t.y))
    return segment_piece(c, f, b, len);
  float ta = (t.x - f) / (b - f), tb = (t.y - f) / (b - f);
  float cuts[4] = float[4](0.0, clamp(min(ta, tb), 0.0, 1.0), clamp(max(ta, tb), 0.0, 1.0), 1.0);
  vec3 color = vec3(0.0), fallback = vec3(0.0);
  float transmit = 1.0;
  bool first = true;
  for (int k = 0; k < 3; ++k) {
    float u0 = cuts[k], u1 = cuts[k + 1];
    if (!(u1 > u0)) continue;
    vec4 q = segment_piece(c, f + (b - f) * u0, f + (b - f) * u1, (u1 - u0) * len);
    color += transmit * q.a * q.rgb;
    transmit *= 1.0 - q.a;
    if (first || q.a > 0.0) fallback = q.rgb;
    first = false;
  }
  float alpha = 1.0 - transmit;
  return vec4(alpha > 0.0 ? color / alpha : fallback, alpha);
}
)";

// One channel's term of segment_composite(): its segment mixed like sample::Mixer; shaded, lit
// at both ends, weighted by the ends' opacities (sample::mix_segment).
constexpr const char* kSegmentTerm = R"(
  {
    float b = raw_$c(x);
#ifdef SHADING
    vec3 gb = gradient_$c(x);
#endif
    vec4 k = segment_of($c, s_front[$c], b, len);
    if (k.a > 0.0) {
      vec3 c = k.rgb;
#ifdef SHADING
      float af = classify_$c(s_front[$c]).a, ab = classify_$c(b).a;
      float wf = af + ab > 0.0 ? af / (af + ab) : 0.5;
      vec3 l = to_eye(x);
      c = wf * shade(c, s_front_g[$c], l, s_floor[$c]) + (1.0 - wf) * shade(c, gb, l, s_floor[$c]);
#endif
      weighted += k.a * c;
      weight += k.a;
      transmit *= 1.0 - k.a;
    }
    s_front[$c] = b;
#ifdef SHADING
    s_front_g[$c] = gb;
#endif
  }
)";

constexpr const char* kSegmentStart = R"(
  s_front[$c] = raw_$c(x);
#ifdef SHADING
  s_front_g[$c] = gradient_$c(x);
#endif
)";

// One channel's terms of the projection functions.
constexpr const char* kProjectAdd = R"(
  {
    float v = field_$c(x);
    if (!isnan(v)) {
#if defined(MODE_AVERAGE)
      ray[$c].x += v * len;
#elif defined(MODE_MINIP)
      ray[$c].x = ray[$c].y > 0.0 ? min(ray[$c].x, v) : v;
#else
      ray[$c].x = ray[$c].y > 0.0 ? max(ray[$c].x, v) : v;
#endif
      ray[$c].y += len;
    }
  }
)";

// sample::combine_projection: a channel's term (colour k at its ray value, a clamped to
// [0, 1], not step-corrected) and the pixel, clamped to 1.
constexpr const char* kProjectCombine = R"(
void project_term(vec4 k, inout vec3 sum, inout float transmit) {
  float a = clamp(k.a, 0.0, 1.0);
  sum += a * k.rgb;
  transmit *= 1.0 - a;
}
vec3 project_pixel(vec3 sum, float transmit, vec3 background) {
  return min(sum + transmit * background, vec3(1.0));
}
)";

constexpr const char* kProjectColor = R"(
  if (ray[$c].y > 0.0) {
#ifdef MODE_AVERAGE
    vec4 k = color_$c(ray[$c].x / ray[$c].y);
#else
    vec4 k = color_$c(ray[$c].x);
#endif
    project_term(k, sum, transmit);
  }
)";

// The projection modes of the slice methods: channels 0 and 1 of a sample as two (value, flag)
// pairs, blended by max (mip), min (minip: flag negated) or addition (average: value·length,
// length) from projection_clear(); unpacked into project_color()'s ray states.
constexpr const char* kProjectPack = R"(
vec2 project_pair(float v, float len) {
#if defined(MODE_AVERAGE)
  return isnan(v) ? vec2(0.0) : vec2(v * len, len);
#elif defined(MODE_MINIP)
  return isnan(v) ? vec2(3e38, 0.0) : vec2(v, -1.0);
#else
  return isnan(v) ? vec2(-3e38, 0.0) : vec2(v, 1.0);
#endif
}
vec4 project_pack(vec3 x, float len) {
#if CHANNELS > 1
  return vec4(project_pair(field_0(x), len), project_pair(field_1(x), len));
#else
  return vec4(project_pair(field_0(x), len), project_pair(uintBitsToFloat(0x7fc00000u), len));
#endif
}
vec2 project_flag(vec2 p) {
#if defined(MODE_MINIP)
  return vec2(p.x, -p.y);
#else
  return p;
#endif
}
void project_unpack(vec4 acc, out vec2 ray[CHANNELS]) {
  ray[0] = project_flag(acc.xy);
#if CHANNELS > 1
  ray[1] = project_flag(acc.zw);
#endif
}
// A slice method's pixel from its target's `acc`, the background under it: the projections'
// pairs through project_color(), else the premultiplied colour and opacity blended front to back.
vec3 slice_pixel(vec4 acc, vec3 background) {
#ifdef PROJECTION
  vec2 ray[CHANNELS];
  project_unpack(acc, ray);
  return project_color(ray, background);
#else
  return acc.rgb + (1.0 - acc.a) * background;
#endif
}
)";

}  // namespace

std::string opacity_source() { return kOpacity; }

std::string boundary_source() { return kBoundary; }

std::string projection_source() { return kProjectCombine; }

std::string segment_source() { return kSegments; }

std::array<float, 4> segment_uniform(const Table& c) {
  // The segment tables span the classified tables' intervals (sample::pre_integrate).
  const int n = kSegmentTableSize;
  const bool spans = c.n > 1 && c.hi > c.lo;
  return {static_cast<float>(c.lo), static_cast<float>(spans ? c.hi : c.lo),
          static_cast<float>(spans ? (n - 1) / (c.hi - c.lo) : 0.0), static_cast<float>(n)};
}

float projection_clear(Mode m) { return m == Mode::mip ? -3e38f : m == Mode::minip ? 3e38f : 0.0f; }

bool exact_filtering(const std::vector<ChannelView>& channels,
                     const std::vector<ChannelTables>& tables) {
  for (std::size_t c = 0; c < channels.size(); ++c) {
    const Field& f = *channels[c].field;
    if (f.type != SampleType::float32) continue;
    const auto r = finite_range(f);
    const Table& t = tables[c].classified;
    // NaN or ±Inf present (the finite range is not Field::range): filtering units differ in how
    // they spread NaN (llvmpipe's 2-D arrays do not keep it as the reference's blend does).
    if (r != f.range) return true;
    // 8-bit weights err by up to 1/512 of a cell's spread (at most the range); the table
    // resolves (hi - lo) / (n - 1). Exact where the former can exceed the latter.
    if (t.n > 1 && (r[1] - r[0]) / 512.0 > (t.hi - t.lo) / (t.n - 1)) return true;
  }
  return false;
}

int Variant::key() const {
  return ((((channels * 8 + static_cast<int>(mode)) * 2 + (shading ? 1 : 0)) * 2 +
           (fetch == Fetch::stack2d ? 1 : 0)) *
              2 +
          (gradient_textures ? 1 : 0)) *
             2 +
         (preintegrated ? 1 : 0);
}

std::string source(const Variant& v) {
  const int n = v.channels;
  std::string s = "#define CHANNELS " + std::to_string(n) + "\n#define MAX_PLANES " +
                  std::to_string(kMaxPlanes) + "\n";
  if (v.shading) s += "#define SHADING\n";
  if (v.gradient_textures)
    s += "#define GRADIENT_TEXTURES\nuniform float s_grad_scale[CHANNELS];\n";
  std::string mode = to_string(v.mode);
  for (char& ch : mode) ch = static_cast<char>(ch - 'a' + 'A');
  s += "#define MODE_" + mode + "\n";
  if (is_projection(v.mode)) s += "#define PROJECTION\n";
  s += "#define ISO_BISECTIONS " + std::to_string(kIsoBisections) + "\n";
  if (v.fetch == Fetch::texture3d)
    s += kExact;
  else
    s += kExact2;
  s += kOpacity;
  s += kCommon;
  const bool boundary = v.mode == Mode::boundary;
  for (int c = 0; c < n; ++c) {
    const std::string name =
        (v.fetch == Fetch::texture3d ? "s_volume" : "s_stack") + std::to_string(c);
    s += fetch_function(v.fetch, "raw_" + std::to_string(c), name,
                        "s_texel[" + std::to_string(c) + "]");
    if (v.gradient_textures) s += per_channel("uniform sampler3D s_gradient$c;\n", c);
    s += per_channel(kChannel, c);
  }
  if (boundary) {
    s += kBoundary;
    s += "uniform float s_boundary_texel, s_threshold, s_inv_scale;\n";
    s += fetch_function(v.fetch, "raw_boundary", "s_boundary", "s_boundary_texel");
  }
  s += "\nvec4 sample_composite(vec3 x, float len) {\n"
       "  vec3 weighted = vec3(0.0);\n  float weight = 0.0, transmit = 1.0;\n";
  std::string term = kMixTerm;
  const std::string factor =
      boundary ? "k.a *= boundary_factor(raw_boundary(x), s_threshold, s_inv_scale);" : "";
  term.replace(term.find("BOUNDARY_FACTOR"), 15, factor);
  for (int c = 0; c < n; ++c) s += per_channel(term, c);
  s += "  return weight > 0.0 ? vec4(weighted / weight, 1.0 - transmit) : vec4(0.0);\n}\n";
  if (v.preintegrated) {
    s += "#define PREINTEGRATED\n";
    s += kSegments;
    s += "\nvoid segment_start(vec3 x) {\n";
    for (int c = 0; c < n; ++c) s += per_channel(kSegmentStart, c);
    s += "}\nvec4 segment_composite(vec3 x, float len) {\n"
         "  vec3 weighted = vec3(0.0);\n  float weight = 0.0, transmit = 1.0;\n";
    for (int c = 0; c < n; ++c) s += per_channel(kSegmentTerm, c);
    s += "  return weight > 0.0 ? vec4(weighted / weight, 1.0 - transmit) : vec4(0.0);\n}\n";
  }

  s += "\nvoid project_init(out vec2 ray[CHANNELS]) {\n"
       "  for (int c = 0; c < CHANNELS; ++c) ray[c] = vec2(0.0);\n}\n";
  s += "void project_add(inout vec2 ray[CHANNELS], vec3 x, float len) {\n";
  for (int c = 0; c < n; ++c) s += per_channel(kProjectAdd, c);
  s += "}\n";
  s += kProjectCombine;
  s += "vec3 project_color(vec2 ray[CHANNELS], vec3 background) {\n"
       "  vec3 sum = vec3(0.0);\n  float transmit = 1.0;\n";
  for (int c = 0; c < n; ++c) s += per_channel(kProjectColor, c);
  s += "  return project_pixel(sum, transmit, background);\n}\n";
  s += kProjectPack;

  s += R"(
uniform vec4 s_surface_shading;  // isosurface mode: render.shading or the contract's defaults
float iso_field(vec3 x) { return field_0(x); }
vec3 iso_shade(vec3 color, vec3 x) {
  return shade_with(color, gradient_0(x), to_eye(x), s_floor[0], s_surface_shading);
}
// sample::iso_crossing on iso_field() along o + t d, t in [ta, tb] (fa, fb: its ends).
float iso_crossing(vec3 o, vec3 d, float ta, float fa, float tb, float fb, float value) {
  bool below = fa < value;
  for (int i = 0; i < ISO_BISECTIONS; ++i) {
    float tm = 0.5 * (ta + tb), fm = iso_field(o + tm * d);
    if ((fm < value) == below) {
      ta = tm;
      fa = fm;
    } else {
      tb = tm;
      fb = fm;
    }
  }
  float r = (fa - value) / (fa - fb);
  return r >= 0.0 && r <= 1.0 ? ta + (tb - ta) * r : 0.5 * (ta + tb);
}
// sample::iso_opacity.
float iso_opacity(float a) { return clamp(a, 0.0, 1.0); }
)";
  return s;
}

std::vector<Sampler> samplers(const Variant& v) {
  std::vector<Sampler> out;
  const bool is3d = v.fetch == Fetch::texture3d;
  for (int c = 0; c < v.channels; ++c)
    out.push_back(
        {Sampler::Role::volume, c, (is3d ? "s_volume" : "s_stack") + std::to_string(c), is3d});
  if (v.gradient_textures)
    for (int c = 0; c < v.channels; ++c)
      out.push_back({Sampler::Role::gradient, c, "s_gradient" + std::to_string(c), true});
  if (v.mode == Mode::boundary)
    out.push_back({Sampler::Role::boundary_gradient, 0, "s_boundary", is3d});
  out.push_back({Sampler::Role::tables, 0, "s_tables", false});
  if (v.preintegrated) out.push_back({Sampler::Role::segments, 0, "s_segments", false});
  return out;
}

TableImage table_image(const std::vector<ChannelTables>& tables,
                       const std::vector<const SegmentTable*>& segments) {
  TableImage img;
  for (const ChannelTables& t : tables)
    img.width = std::max({img.width, t.classified.n, t.mapped.n, t.colors.n});
  img.width = std::max(img.width, 1);
  img.rows = 3 * static_cast<int>(tables.size());
  img.texels.assign(static_cast<std::size_t>(img.width) * static_cast<std::size_t>(img.rows) * 4,
                    0.0f);
  int row = 0;
  for (const ChannelTables& t : tables)
    for (const Table* tab : {&t.classified, &t.mapped, &t.colors}) {
      float* out = img.texels.data() +
                   static_cast<std::size_t>(row++) * static_cast<std::size_t>(img.width) * 4;
      for (int i = 0; i < tab->n; ++i)
        for (int k = 0; k < tab->components; ++k)
          out[i * 4 + k] = tab->values[static_cast<std::size_t>(i * tab->components + k)];
    }
  if (!segments.empty()) {
    img.segment_n = segments.front()->n;
    for (const SegmentTable* t : segments) {
      assert(t->n == img.segment_n && "glsl::table_image(): segment tables of one size");
      img.segments.insert(img.segments.end(), t->values.begin(), t->values.end());
    }
  }
  return img;
}

double gradient_scale(const Field& f) {
  const auto r = finite_range(f);
  const double g = (r[1] - r[0]) / f.unit();
  return g > 0 && std::isfinite(g) ? g : 1.0;
}

namespace {
template <class T>
std::vector<float> central_differences(const Field& f, double inv_scale) {
  const std::span<const T> s = f.samples<T>();
  // Not a structured binding: clang 14 (the fuzz and ASan build) cannot capture one in a lambda.
  const auto range = finite_range(f);
  const double flo = range[0], fhi = range[1];
  // ±Inf clamped like the uploaded field (gl::finite_samples); NaN stays NaN (unshaded).
  auto v = [&](std::int64_t i) {
    const auto x = static_cast<double>(s[static_cast<std::size_t>(i)]);
    return std::isinf(x) ? (x > 0 ? fhi : flo) : x;
  };
  const std::int64_t n[3] = {f.dims[0], f.dims[1], f.dims[2]};
  const std::int64_t stride[3] = {1, n[0], n[0] * n[1]};
  std::vector<float> out(static_cast<std::size_t>(f.voxel_count()) * 3);
  for (std::int64_t k = 0; k < n[2]; ++k)
    for (std::int64_t j = 0; j < n[1]; ++j)
      for (std::int64_t i = 0; i < n[0]; ++i) {
        const std::int64_t at[3] = {i, j, k}, idx = i + j * stride[1] + k * stride[2];
        for (int a = 0; a < 3; ++a) {
          // Clamped at the faces, as every sampler here clamps positions to the grid.
          const std::int64_t lo = std::max<std::int64_t>(at[a] - 1, 0),
                             hi = std::min<std::int64_t>(at[a] + 1, n[a] - 1);
          const double d = v(idx + (hi - at[a]) * stride[a]) - v(idx + (lo - at[a]) * stride[a]);
          out[static_cast<std::size_t>(idx) * 3 + static_cast<std::size_t>(a)] =
              static_cast<float>(d / (2.0 * f.spacing[a]) * inv_scale);
        }
      }
  return out;
}
}  // namespace

std::vector<float> gradient_texels(const Field& f) {
  const double inv = 1.0 / gradient_scale(f);
  switch (f.type) {
    case SampleType::uint8:
      return central_differences<std::uint8_t>(f, inv);
    case SampleType::uint16:
      return central_differences<std::uint16_t>(f, inv);
    case SampleType::float32:
      break;
  }
  return central_differences<float>(f, inv);
}

Visibility::Visibility(const Table& t) : table_(&t), prefix_(static_cast<std::size_t>(t.n) + 1, 0) {
  for (int i = 0; i < t.n; ++i)
    prefix_[static_cast<std::size_t>(i) + 1] =
        prefix_[static_cast<std::size_t>(i)] +
        (t.values[static_cast<std::size_t>(i * t.components + 3)] > 0.0f ? 1 : 0);
}

bool Visibility::may_be_visible(double lo, double hi) const {
  const Table& t = *table_;
  if (!(lo <= hi) || t.n == 0) return false;
  // The entries the interpolation between them reads.
  const int a = static_cast<int>(std::floor(t.position(lo)));
  const int b = std::min(t.n - 1, static_cast<int>(std::ceil(t.position(hi))));
  return prefix_[static_cast<std::size_t>(b) + 1] - prefix_[static_cast<std::size_t>(a)] > 0;
}

void check_channels(std::size_t channels) {
  if (channels > static_cast<std::size_t>(kMaxChannels))
    throw UserError("unsupported", "channels",
                    "channels: the GL methods mix at most " + std::to_string(kMaxChannels) +
                        " channels, not " + std::to_string(channels) +
                        "; use render.method shearwarp or reference");
}

std::vector<Uniform> uniforms(const Variant& v, const std::vector<ChannelView>& channels,
                              const std::vector<ChannelTables>& tables,
                              const std::vector<double>& texel_scales, const RenderParams& p,
                              const Field* boundary_gradient, double gradient_texel_scale,
                              int stack_axis) {
  std::vector<Uniform> u;
  auto put = [&](std::string name, std::vector<float> values, int components = 1) {
    u.push_back({std::move(name), components, false, std::move(values)});
  };
  auto put_int = [&](std::string name, int value) {
    u.push_back({std::move(name), 1, true, {static_cast<float>(value)}});
  };
  auto f = [](double x) { return static_cast<float>(x); };
  auto vec3 = [&](const glm::dvec3& x) { return std::vector<float>{f(x.x), f(x.y), f(x.z)}; };
  auto table = [&](const Table& t) {
    return std::vector<float>{f(t.lo), f(t.hi), f(t.n - 1.0),
                              f(t.n > 1 && t.hi > t.lo ? (t.n - 1) / (t.hi - t.lo) : 0.0)};
  };
  std::vector<float> cls, mapped, colors, texel, floor;
  for (std::size_t c = 0; c < tables.size(); ++c) {
    for (float x : table(tables[c].classified)) cls.push_back(x);
    for (float x : table(tables[c].mapped)) mapped.push_back(x);
    for (float x : table(tables[c].colors)) colors.push_back(x);
    texel.push_back(f(texel_scales[c]));
    floor.push_back(f(tables[c].gradient_floor));
  }
  put("s_class", cls, 4), put("s_mapped", mapped, 4), put("s_colors", colors, 4);
  put("s_texel", texel), put("s_floor", floor);
  if (v.preintegrated) {
    std::vector<float> seg;
    for (const ChannelTables& t : tables)
      for (const float x : segment_uniform(t.classified)) seg.push_back(x);
    put("s_seg", seg, 4);
  }
  if (v.gradient_textures) {
    std::vector<float> scales;
    for (const ChannelView& ch : channels) scales.push_back(f(gradient_scale(*ch.field)));
    put("s_grad_scale", scales);
  }

  const Field& field = *channels.front().field;
  glm::dvec3 spacing, tc_scale, tc_offset;
  for (int a = 0; a < 3; ++a) {
    const auto n = static_cast<double>(field.dims[a]);
    spacing[a] = field.spacing[a];
    tc_scale[a] = 1.0 / (field.spacing[a] * n);
    tc_offset[a] = 0.5 / n;
  }
  put("s_spacing", vec3(spacing), 3);
  if (v.fetch == Fetch::texture3d) {
    put("s_tc_scale", vec3(tc_scale), 3), put("s_tc_offset", vec3(tc_offset), 3);
    glm::dvec3 voxel_inv, vmax;
    for (int a = 0; a < 3; ++a)
      voxel_inv[a] = 1.0 / field.spacing[a], vmax[a] = static_cast<double>(field.dims[a] - 1);
    put("s_voxel_inv", vec3(voxel_inv), 3), put("s_vmax", vec3(vmax), 3);
    put_int("s_exact", exact_filtering(channels, tables) ? 1 : 0);
  } else {
    // The in-layer axes in texture order (slices2d::plane_axes).
    const int a = stack_axis, uax = a == 0 ? 1 : 0, vax = a == 2 ? 1 : 2;
    glm::dvec3 eu(0.0), ev(0.0), ew(0.0);
    eu[uax] = 1, ev[vax] = 1, ew[a] = 1;
    put("s_axis_u", vec3(eu), 3), put("s_axis_v", vec3(ev), 3), put("s_axis_w", vec3(ew), 3);
    put("s_tc_scale2", {f(tc_scale[uax]), f(tc_scale[vax])}, 2);
    put("s_tc_offset2", {f(tc_offset[uax]), f(tc_offset[vax])}, 2);
    put("s_voxel_inv2", {f(1.0 / field.spacing[uax]), f(1.0 / field.spacing[vax])}, 2);
    put("s_vmax2",
        {f(static_cast<double>(field.dims[uax] - 1)), f(static_cast<double>(field.dims[vax] - 1))},
        2);
    put_int("s_exact", exact_filtering(channels, tables) ? 1 : 0);
    put("s_layer_scale", {f(1.0 / field.spacing[a])});
    put("s_last_layer", {f(static_cast<double>(field.dims[a] - 1))});
  }
  const Shading& sh = p.shading;
  put("s_shading", {f(sh.ambient), f(sh.diffuse), f(sh.specular), f(sh.shininess)}, 4);
  const Shading surf = surface_shading(p.shading);
  put("s_surface_shading", {f(surf.ambient), f(surf.diffuse), f(surf.specular), f(surf.shininess)},
      4);
  put_int("s_perspective", p.camera.projection == Projection::perspective ? 1 : 0);
  put("s_eye", vec3(p.camera.eye), 3);
  put("s_to_eye", vec3(glm::normalize(p.camera.eye - p.camera.center)), 3);  // sample::to_eye

  if (p.clip.planes.size() > static_cast<std::size_t>(kMaxPlanes))
    throw UserError("unsupported", "clip.planes",
                    "clip.planes: the GL methods clip by at most " + std::to_string(kMaxPlanes) +
                        " planes, not " + std::to_string(p.clip.planes.size()));
  put_int("s_clip_box", p.clip.box ? 1 : 0);
  put("s_clip_lo", vec3(p.clip.box ? p.clip.box->lo : glm::dvec3(0.0)), 3);
  put("s_clip_hi", vec3(p.clip.box ? p.clip.box->hi : glm::dvec3(0.0)), 3);
  put_int("s_plane_count", static_cast<int>(p.clip.planes.size()));
  std::vector<float> planes;
  for (const glm::dvec4& q : p.clip.planes)
    for (int k = 0; k < 4; ++k) planes.push_back(f(q[k]));
  if (!planes.empty()) put("s_planes", planes, 4);

  if (v.mode == Mode::boundary && boundary_gradient) {
    const BoundaryFactor b = boundary_factor(p.boundary, *boundary_gradient);
    put("s_boundary_texel", {f(gradient_texel_scale)});
    put("s_threshold", {f(b.threshold)});
    put("s_inv_scale", {f(b.inv_scale)});
  }
  return u;
}

}  // namespace ivie::sample::glsl
