// GLSL 3.30 sources of the slices2d passes, one text per pass with #define'd variants so each
// frame runs a fragment shader with no per-fragment branches. Depends on: nothing.
#pragma once
#include <string>

namespace ivie::slices2d {

// What the slice pass accumulates.
enum class SliceKind {
  composite,   // LUT alpha holds ln(1 - a): the opacity correction is one multiply and one exp
  boundary,    // LUT alpha holds a, times the gradient stack's boundary factor, then the log
  mip,         // the colour map's LUT coordinate of the value, GL_MAX blended
  mip_mapped,  // the same through the point map's LUT (its maximum is not the map of the maximum)
  segments,    // pre-integrated composite: the segment from the slice toward the eye, classified
               // whole from the LUT's segment table (renderer/sample/preintegrate.h)
};

struct SliceVariant {
  SliceKind kind = SliceKind::composite;
  bool perspective = false;  // per-pixel 1/|cos| of the ray to the slicing axis
  bool interpolate = false;  // slices between layers: two fetches mixed (else one, on a layer)
  int key() const { return static_cast<int>(kind) * 4 + perspective * 2 + interpolate; }  // < 20
};

// The slice pass: one instanced quad per slice.
std::string slice_vertex_source(const SliceVariant& v);
std::string slice_fragment_source(const SliceVariant& v);
// Pre-integration's slice geometry GLSL (segment_plan(), its uniforms), shared by the look-up-table
// path and the sample-model path; it needs u_k, u_eye, u_axis, v_world and a SEGMENT_KEEPS(p)
// macro declared before it.
std::string segment_plan_source();
// The final pass: accumulation to RGBA8 with the background under it, rows flipped so that
// glReadPixels returns the top row first.
std::string final_vertex_source();
std::string final_fragment_source(bool mip);

}  // namespace ivie::slices2d
