// GLSL of the slice and final passes. Depends on: nothing.
#include "renderer/slices2d/shaders.h"

namespace ivie::slices2d {

namespace {

std::string header(const SliceVariant& v) {
  std::string h = "#version 330 core\n";
  if (v.perspective) h += "#define PERSPECTIVE\n";
  if (v.interpolate) h += "#define INTERPOLATE\n";
  if (v.kind == SliceKind::boundary) h += "#define BOUNDARY\n";
  if (v.kind == SliceKind::mip || v.kind == SliceKind::mip_mapped) h += "#define MIP\n";
  if (v.kind == SliceKind::mip_mapped) h += "#define POINT_MAP\n";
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

void main() {
  float x = fetch(u_stack) * u_lut_a + u_lut_b;
#ifdef MIP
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
#ifdef BOUNDARY
  float g = fetch(u_gradient) * u_gradient_scale;
  float e = k * log(1.0 - c.a * clamp((g - u_threshold) * u_inv_scale, 0.0, 1.0));
#else
  float e = k * c.a;
#endif
  // a' = 1 - (1 - a)^k = -expm1(e) with e = k ln(1 - a); the series keeps tiny opacities
  // (1e-4 per unit over thousands of slices) accurate where 1 - exp(e) would cancel.
  float alpha = e > -0.01 ? -e * (1.0 + e * (0.5 + e * (1.0 / 6.0))) : 1.0 - exp(e);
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
  vec4 c = texture(u_lut, acc.r);
  float a = clamp(c.a, 0.0, 1.0);
  // Cleared to -1: no slice covered this pixel.
  vec3 rgb = acc.r < 0.0 ? u_background : c.rgb * a + (1.0 - a) * u_background;
#else
  vec3 rgb = acc.rgb + (1.0 - acc.a) * u_background;
#endif
  out_color = vec4(rgb, 1.0);
}
)";

}  // namespace

std::string slice_vertex_source(const SliceVariant& v) { return header(v) + kSliceVertex; }
std::string slice_fragment_source(const SliceVariant& v) { return header(v) + kSliceFragment; }
std::string final_vertex_source() { return kFinalVertex; }
std::string final_fragment_source(bool mip) {
  return std::string("#version 330 core\n") + (mip ? "#define MIP\n" : "") + kFinalFragment;
}

}  // namespace ivie::slices2d
