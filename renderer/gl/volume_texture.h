// What the 3-D texture methods (raycast, slices3d) share: a Field as a GL 3-D texture, float
// look-up tables, nearest-sampled textures and the image-size check. Depends on: renderer/gl
// (objects), renderer/volume (Field).
#pragma once
#include <cstdint>
#include <vector>

#include "renderer/core/colormap.h"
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

// A float field's samples with ±Inf clamped to its finite range (sample::finite_range), so linear
// filtering never makes Inf·0 = NaN or Inf − Inf; NaN stays (transparent in the sample model).
// Empty when the field has no ±Inf (upload its bytes as they are).
std::vector<float> finite_samples(const Field& f);

// `f` as a linearly filtered 3-D texture, clamped at its faces like the reference (a dimension of
// 1 is a slab), ±Inf clamped (finite_samples()); UserError "too_large" naming `field_name` beyond
// GL_MAX_3D_TEXTURE_SIZE.
Texture upload_volume(const Api& gl, const Field& f, const char* field_name);

// (Re)uploads a 1-D float table (RGBA when `rgba`, else R) unless `held` already equals `data`.
void upload_table(const Api& gl, Texture& tex, std::vector<float>& held, std::vector<float> data,
                  bool rgba);

// The classification look-up textures of the 3-D texture methods and what they hold: composite
// reads `lut` (colour and opacity per unit distance per entry), mip reads `mapped` (the
// point-mapped value per entry) and `mip_lut` (the colour map over the mapped range
// [mip_lo, mip_hi], opacity clamped to [0, 1]).
struct ClassTables {
  Texture lut, mapped, mip_lut;
  std::vector<float> held_rgba, held_mapped, held_mip;
  double mip_lo = 0, mip_hi = 1;

  // Uploads the tables a frame needs (unchanged ones are not re-sent): the mip pair for `mip`,
  // else `rgba`; `n` entries of the classification table.
  void upload(const Api& gl, std::vector<float> rgba, const std::vector<float>& mapped_values,
              const ColorMap& map, int n, bool mip);
};

// UserError "too_large" naming image.width or image.height when w x h exceeds the GL's texture
// or viewport limit.
void check_image_size(const Api& gl, int w, int h);

}  // namespace ivie::gl
