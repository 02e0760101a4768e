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
};

struct SliceVariant {
  SliceKind kind = SliceKind::composite;
  bool perspective = false;  // per-pixel 1/|cos| of the ray to the slicing axis
  bool interpolate = false;  // slices between layers: two fetches mixed (else one, on a layer)
  int key() const { return static_cast<int>(kind) * 4 + perspective * 2 + interpolate; }
};

// The slice pass: one instanced quad per slice.
std::string slice_vertex_source(const SliceVariant& v);
std::string slice_fragment_source(const SliceVariant& v);
// The final pass: accumulation to RGBA8 with the background under it, rows flipped so that
// glReadPixels returns the top row first.
std::string final_vertex_source();
std::string final_fragment_source(bool mip);

}  // namespace ivie::slices2d
