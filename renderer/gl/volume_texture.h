// What the 3-D texture methods (raycast, slices3d) share: a Field as a GL 3-D texture,
// nearest-sampled textures and the image-size check. Depends on: renderer/gl
// (objects), renderer/volume (Field).
#pragma once
#include <cstdint>
#include <vector>

#include "renderer/gl/objects.h"
#include "renderer/volume/volume.h"

namespace ivie::gl {

// How a shader turns a texel of upload_volume()'s texture back into data units: 8-bit data is
// uploaded as R16 (v * 257, so the normalised texel is still v / 255) because llvmpipe filters R8
// in 8-bit fixed point, rounding every interpolated value to a whole data unit (raycast measured
// 39 dB instead of 59 on a dense colour map); R16 is normalised, R32F holds the value itself.
double texel_scale(SampleType t);

// A new texture of `target` without mipmaps, sampled nearest (targets, tables, masks).
Texture nearest_texture(const Api& gl, GLenum target);
// A new 2-D or 2-D array texture without mipmaps, filtered linearly and clamped to its edges
// (slice stacks, segment tables).
Texture linear_texture(const Api& gl, GLenum target);

// A new 3-D texture without mipmaps, filtered linearly and clamped at its faces (a dimension of 1
// is a slab), bound, with the unpack alignment at 1 for its upload (volumes, gradients).
Texture linear_texture_3d(const Api& gl);

// A float field's samples with ±Inf clamped to its finite range (sample::finite_range), so linear
// filtering never makes Inf·0 = NaN or Inf − Inf; NaN stays (transparent in the sample model).
// Empty when the field has no ±Inf (upload its bytes as they are).
std::vector<float> finite_samples(const Field& f);

// `f` as a linearly filtered 3-D texture, clamped at its faces like the reference (a dimension of
// 1 is a slab), ±Inf clamped (finite_samples()); UserError "too_large" naming `field_name` beyond
// GL_MAX_3D_TEXTURE_SIZE.
Texture upload_volume(const Api& gl, const Field& f, const char* field_name);

// UserError "too_large" naming image.width or image.height when w x h exceeds the GL's texture
// or viewport limit.
void check_image_size(const Api& gl, int w, int h);

}  // namespace ivie::gl
