// GLSL of the slice and final passes. Depends on: renderer/sample (the opacity, boundary and
// segment functions).
#include "renderer/slices2d/shaders.h"

#include "renderer/sample/glsl.h"

namespace ivie::slices2d {

namespace {

std::string header(const SliceVariant& v) {
  std::string h = "#version 330 core\n";
  if (v.perspective) h += "#define PERSPECTIVE\n";
  if (v.interpolate) h += "#define INTERPOLATE\n";
  if (v.kind == SliceKind::boundary) h += "#define BOUNDARY\n";
  if (v.kind == SliceKind::mip || v.kind == SliceKind::mip_mapped) h += "#define MIP\n";
  if (v.kind == SliceKind::mip_mapped) h += "#define POINT_MAP\n";
  if (v.kind == SliceKind::segments) h += "#define SEGMENTS\n";
  return h;
}

constexpr const char* kSliceVertex = R"(
// One instance per rectangle of a slice: the non-transparent runs of tiles, front to back.
layout(location = 0) in vec4 a_rect;  // u0, v0, u1, v1: world coordinates in the slice's plane
layout(location = 1) in int a_slice;  // slice index
uniform mat4 u_mvp;
uniform vec3 u_axis_u, u_axis_v;       // unit vectors of the in-plane axes
uniform vec3 u_axis;                   // unit vector of the slicing axis
uniform vec2 u_tc_scale, u_tc_offset;  // texture coordinate of in-plane world point w
uniform float u_first_pos, u_spacing;  // axis coordinate of slice i = first_pos + i * spacing
uniform float u_layer_scale;           // layer index per world unit along the axis (1 / s_a)
uniform float u_last_layer;            // n_a - 1
uniform int u_count;                   // slices in all
out vec3 v_world;
out vec2 v_tc;
flat out float v_layer;
flat out float v_frac;
flat out float v_weight;
void main() {
  float s = u_first_pos + float(a_slice) * u_spacing;
  // Selected, not interpolated: neighbouring rectangles then share bit-identical edges, and the
  // rasteriser's fill rule draws every pixel of a slice exactly once.
  vec2 w = mix(a_rect.xy, a_rect.zw, bvec2((gl_VertexID & 1) != 0, (gl_VertexID & 2) != 0));
  vec3 p = w.x * u_axis_u + w.y * u_axis_v + s * u_axis;
  float layer = clamp(s * u_layer_scale, 0.0, u_last_layer);
#ifdef INTERPOLATE
  v_layer = min(floor(layer), max(u_last_layer - 1.0, 0.0));
  v_frac = layer - v_layer;
#else
  v_layer = floor(layer + 0.5);
  v_frac = 0.0;
#endif
  // Trapezoid rule: the end slices carry half a spacing.
  v_weight = (u_count > 1 && (a_slice == 0 || a_slice == u_count - 1)) ? 0.5 : 1.0;
  v_world = p;
  v_tc = w * u_tc_scale + u_tc_offset;
  gl_Position = u_mvp * vec4(p, 1.0);
}
)";

constexpr const char* kSliceFragment = R"(
uniform sampler2DArray u_stack;
uniform sampler1D u_lut;
uniform float u_lut_a, u_lut_b;  // LUT coordinate of a texel t: t * a + b
#ifdef POINT_MAP
uniform sampler1D u_point_map;   // LUT coordinate of the point-mapped value
#endif
#ifndef MIP
uniform float u_k;               // slice spacing in unit distances (orthographic: / |cos|)
#endif
#ifdef PERSPECTIVE
uniform vec3 u_eye;
uniform vec3 u_axis;
#endif
#ifdef BOUNDARY
uniform sampler2DArray u_gradient;
uniform float u_gradient_scale;  // texel to gradient magnitude
uniform float u_threshold, u_inv_scale;
#endif
#ifdef SEGMENTS
// Pre-integration: the value where this pixel's ray crosses the neighbouring slices, the
// segment between classified by the sample model's segment functions (s_segments, s_seg[0]).
uniform float u_texel;             // texel -> data units
uniform vec3 u_axis_u, u_axis_v;
uniform vec2 u_tc_scale, u_tc_offset;
uniform float u_layer_scale, u_last_layer;
#ifndef PERSPECTIVE
uniform vec3 u_eye;
uniform vec3 u_axis;
#endif
#endif
in vec3 v_world;
in vec2 v_tc;
flat in float v_layer;
flat in float v_frac;
flat in float v_weight;
out vec4 out_color;

float fetch(sampler2DArray s) {
  float t = texture(s, vec3(v_tc, v_layer)).r;
#ifdef INTERPOLATE
  t = mix(t, texture(s, vec3(v_tc, v_layer + 1.0)).r, v_frac);
#endif
  return t;
}

#ifdef SEGMENTS
// The data value at world point p (bilinear in a layer, linear between two).
float value_at(vec3 p) {
  vec2 tc = vec2(dot(p, u_axis_u), dot(p, u_axis_v)) * u_tc_scale + u_tc_offset;
  float layer = clamp(dot(p, u_axis) * u_layer_scale, 0.0, u_last_layer);
  // On a layer (slices one per layer: the usual case), one fetch.
  if (abs(layer - round(layer)) < 1e-3) return texture(u_stack, vec3(tc, round(layer))).r * u_texel;
  float l0 = min(floor(layer), max(u_last_layer - 1.0, 0.0));
  float t = mix(texture(u_stack, vec3(tc, l0)).r, texture(u_stack, vec3(tc, l0 + 1.0)).r, layer - l0);
  return t * u_texel;
}
vec4 segment(float f, float b, float len) { return segment_of(0, f, b, len); }
#endif

void main() {
#ifdef SEGMENTS
  float x = fetch(u_stack) * u_texel;  // data units
#ifdef PERSPECTIVE
  const bool perspective = true;
#else
  const bool perspective = false;
#endif
  vec3 front;
  float len;
  bool leaves;
  int plan = segment_plan(perspective, front, len, leaves);
  vec4 c = plan == 1 ? segment(value_at(front), x, len)
           : plan > 1 ? segment(x, x, plan == 2 ? 0.5 * len : len)
                      : vec4(0.0);
  vec3 color = c.a * c.rgb;
  float alpha = c.a;
  if (leaves) {
    vec4 e = segment(x, x, 0.5 * len);
    color += (1.0 - alpha) * e.a * e.rgb;
    alpha += (1.0 - alpha) * e.a;
  }
  out_color = vec4(color, alpha);
#else
  float x = fetch(u_stack) * u_lut_a + u_lut_b;
#endif
#if defined(SEGMENTS)
#elif defined(MIP)
#ifdef POINT_MAP
  x = texture(u_point_map, x).r;
#endif
  out_color = vec4(x, 0.0, 0.0, 0.0);
#else
  vec4 c = texture(u_lut, x);
  float k = v_weight * u_k;
#ifdef PERSPECTIVE
  // The distance between slices along this pixel's ray: spacing / |cos(ray, axis)|.
  vec3 r = v_world - u_eye;
  k *= length(r) / max(abs(dot(r, u_axis)), 1e-6 * length(r));
#endif
  // a' = 1 - (1 - a)^k, the sample model's (sample::glsl::opacity_source()).
#ifdef BOUNDARY
  float g = fetch(u_gradient) * u_gradient_scale;
  float alpha = corrected(c.a * boundary_factor(g, u_threshold, u_inv_scale), k);
#else
  // The table holds ln(1 - a) (sample::transmittance_log), interpolated between entries.
  float alpha = opacity_of_log(k * c.a);
#endif
  out_color = vec4(c.rgb * alpha, alpha);
#endif
}
)";

constexpr const char* kFinalVertex = R"(#version 330 core
void main() {
  vec2 p = vec2(float((gl_VertexID & 1) * 4 - 1), float((gl_VertexID & 2) * 2 - 1));
  gl_Position = vec4(p, 0.0, 1.0);
}
)";

constexpr const char* kFinalFragment = R"(
uniform sampler2D u_acc;
uniform vec3 u_background;
uniform int u_height;
#ifdef MIP
uniform sampler1D u_lut;
#endif
out vec4 out_color;
void main() {
  // Output row j holds accumulation row height-1-j: glReadPixels then returns the top row first.
  vec4 acc = texelFetch(u_acc, ivec2(int(gl_FragCoord.x), u_height - 1 - int(gl_FragCoord.y)), 0);
#ifdef MIP
  // The ray's maximum (GL_MAX blending: RayValue's mip), its colour combined as the sample
  // model's projections are (sample::glsl::projection_source()). Cleared to -1: no slice
  // covered this pixel.
  vec3 sum = vec3(0.0);
  float transmit = 1.0;
  if (acc.r >= 0.0) project_term(texture(u_lut, acc.r), sum, transmit);
  vec3 rgb = project_pixel(sum, transmit, u_background);
#else
  vec3 rgb = acc.rgb + (1.0 - acc.a) * u_background;
#endif
  out_color = vec4(rgb, 1.0);
}
)";

// Pre-integration's geometry (both slices2d paths): where this fragment's ray crosses the slice
// toward the eye, and what it composites. Needs u_k, u_eye, u_axis, v_world and SEGMENT_KEEPS(p).
constexpr const char* kSegmentPlan = R"(
uniform vec3 u_forward;           // orthographic rays' direction
uniform float u_slice_gap;        // |spacing| along the axis, world units
uniform vec2 u_slice_range;       // the first and last slices' axis coordinates (sorted)
uniform vec3 u_box_lo, u_box_hi;  // the render box
uniform int u_count;              // slices in all
bool inside_slices(vec3 p) {
  float s = dot(p, u_axis), eps = 1e-3 * u_slice_gap;
  return s >= u_slice_range.x - eps && s <= u_slice_range.y + eps;
}
bool in_box(vec3 p) {
  vec3 eps = 1e-4 * (u_box_hi - u_box_lo) + 1e-6;
  return all(greaterThanEqual(p, u_box_lo - eps)) && all(lessThanEqual(p, u_box_hi + eps));
}
// 0: nothing (the slice nearest the eye); 1: the segment from `front`, where the ray crosses the
// slice toward the eye; 2: half a constant segment (the ray entered the box, or the clip, since:
// the trapezoid rule, as in shear-warp); 3: a whole constant segment (a lone slice: its layer).
// `len`: a whole segment's length in unit distances; `leaves`: the ray leaves the box (or the
// clip) through a side before the next slice, which is half a constant segment more.
int segment_plan(bool perspective, out vec3 front, out float len, out bool leaves) {
  vec3 dir = perspective ? normalize(v_world - u_eye) : u_forward;
  float along = max(abs(dot(dir, u_axis)), 1e-6);
  vec3 step = dir * (u_slice_gap / along);
  len = perspective ? u_k / along : u_k;
  front = v_world - step;
  vec3 back = v_world + step;
  leaves = false;
  if (u_count == 1) return 3;
  leaves = inside_slices(back) && (!in_box(back) || !SEGMENT_KEEPS(back));
  if (!inside_slices(front)) return 0;
  bool ahead = !perspective || dot(front - u_eye, dir) > 0.0;
  return ahead && in_box(front) && SEGMENT_KEEPS(front) ? 1 : 2;
}
)";

}  // namespace

std::string segment_plan_source() { return kSegmentPlan; }

std::string slice_vertex_source(const SliceVariant& v) { return header(v) + kSliceVertex; }
std::string slice_fragment_source(const SliceVariant& v) {
  std::string segments;
  if (v.kind == SliceKind::segments)
    segments = "#define CHANNELS 1\n" + sample::glsl::segment_source();
  const std::string body = kSliceFragment;
  // The segment functions after the declarations they use (u_stack is declared first).
  const std::size_t at = body.find("#ifdef SEGMENTS\n// The data value");
  if (v.kind == SliceKind::segments)
    segments += "#define SEGMENT_KEEPS(p) true\n" + std::string(kSegmentPlan);
  const std::string boundary =
      v.kind == SliceKind::boundary ? sample::glsl::boundary_source() : std::string();
  return header(v) + sample::glsl::opacity_source() + boundary + body.substr(0, at) + segments +
         body.substr(at);
}
std::string final_vertex_source() { return kFinalVertex; }
std::string final_fragment_source(bool mip) {
  return std::string("#version 330 core\n") +
         (mip ? "#define MIP\n" + sample::glsl::projection_source() : "") + kFinalFragment;
}

}  // namespace ivie::slices2d
