// 3-D volume textures, float tables and size checks for the 3-D texture methods.
// Depends on: renderer/gl (objects), renderer/volume, renderer/core (errors), renderer/sample
// (finite range).
#include "renderer/gl/volume_texture.h"

#include <algorithm>
#include <cmath>
#include <span>
#include <string>

#include "renderer/core/errors.h"
#include "renderer/sample/sample.h"

namespace ivie::gl {

double texel_scale(SampleType t) {
  return t == SampleType::uint8 ? 255.0 : t == SampleType::uint16 ? 65535.0 : 1.0;
}

Texture nearest_texture(const Api& gl, GLenum target) {
  Texture tex = Texture::create(gl);
  gl.BindTexture(target, tex.id());
  gl.TexParameteri(target, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
  gl.TexParameteri(target, GL_TEXTURE_MAG_FILTER, GL_NEAREST);
  gl.TexParameteri(target, GL_TEXTURE_MAX_LEVEL, 0);
  return tex;
}

Texture linear_texture(const Api& gl, GLenum target) {
  Texture tex = Texture::create(gl);
  gl.BindTexture(target, tex.id());
  gl.TexParameteri(target, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  gl.TexParameteri(target, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  gl.TexParameteri(target, GL_TEXTURE_WRAP_S, GL_CLAMP_TO_EDGE);
  gl.TexParameteri(target, GL_TEXTURE_WRAP_T, GL_CLAMP_TO_EDGE);
  gl.TexParameteri(target, GL_TEXTURE_BASE_LEVEL, 0);
  gl.TexParameteri(target, GL_TEXTURE_MAX_LEVEL, 0);
  return tex;
}

Texture linear_texture_3d(const Api& gl) {
  Texture tex = Texture::create(gl);
  gl.BindTexture(GL_TEXTURE_3D, tex.id());
  gl.TexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MIN_FILTER, GL_LINEAR);
  gl.TexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MAG_FILTER, GL_LINEAR);
  for (GLenum wrap : {GL_TEXTURE_WRAP_S, GL_TEXTURE_WRAP_T, GL_TEXTURE_WRAP_R})
    gl.TexParameteri(GL_TEXTURE_3D, wrap, GL_CLAMP_TO_EDGE);
  gl.TexParameteri(GL_TEXTURE_3D, GL_TEXTURE_MAX_LEVEL, 0);
  gl.PixelStorei(GL_UNPACK_ALIGNMENT, 1);
  return tex;
}

std::vector<float> finite_samples(const Field& f) {
  if (f.type != SampleType::float32) return {};
  // Scanned every upload (once per field): with a NaN present Field::range need not show an Inf.
  const std::span<const float> s = f.samples<float>();
  if (std::none_of(s.begin(), s.end(), [](float v) { return std::isinf(v); })) return {};
  const auto [lo, hi] = sample::finite_range(f);
  std::vector<float> out(s.begin(), s.end());
  for (float& v : out)
    if (std::isinf(v)) v = static_cast<float>(v > 0 ? hi : lo);
  return out;
}

Texture upload_volume(const Api& gl, const Field& f, const char* field_name) {
  GLint max3d = 0;
  gl.GetIntegerv(GL_MAX_3D_TEXTURE_SIZE, &max3d);
  for (int a = 0; a < 3; ++a)
    if (f.dims[a] > max3d)
      throw UserError("too_large", field_name,
                      std::string(field_name) + ": a dimension of " + std::to_string(f.dims[a]) +
                          " exceeds this GL's 3-D texture limit of " + std::to_string(max3d));
  Texture tex = linear_texture_3d(gl);
  const auto nx = static_cast<GLsizei>(f.dims[0]), ny = static_cast<GLsizei>(f.dims[1]),
             nz = static_cast<GLsizei>(f.dims[2]);
  switch (f.type) {
    case SampleType::uint8: {
      std::vector<std::uint16_t> wide(f.bytes.size());
      std::transform(f.samples<std::uint8_t>().begin(), f.samples<std::uint8_t>().end(),
                     wide.begin(),
                     [](std::uint8_t v) { return static_cast<std::uint16_t>(v * 257); });
      gl.TexImage3D(GL_TEXTURE_3D, 0, GL_R16, nx, ny, nz, 0, GL_RED, GL_UNSIGNED_SHORT,
                    wide.data());
      break;
    }
    case SampleType::uint16:
      gl.TexImage3D(GL_TEXTURE_3D, 0, GL_R16, nx, ny, nz, 0, GL_RED, GL_UNSIGNED_SHORT,
                    f.bytes.data());
      break;
    case SampleType::float32: {
      const std::vector<float> finite = finite_samples(f);
      gl.TexImage3D(GL_TEXTURE_3D, 0, GL_R32F, nx, ny, nz, 0, GL_RED, GL_FLOAT,
                    finite.empty() ? f.bytes.data() : static_cast<const void*>(finite.data()));
      break;
    }
  }
  check_error(gl, "gl::upload_volume()");
  return tex;
}

void check_image_size(const Api& gl, int w, int h) {
  GLint max_tex = 0, max_vp[2] = {0, 0};
  gl.GetIntegerv(GL_MAX_TEXTURE_SIZE, &max_tex);
  gl.GetIntegerv(GL_MAX_VIEWPORT_DIMS, max_vp);
  const int limit = std::min({max_tex, max_vp[0], max_vp[1]});
  if (w > limit || h > limit)
    throw UserError("too_large", w > limit ? "image.width" : "image.height",
                    "image: " + std::to_string(w) + "x" + std::to_string(h) +
                        " exceeds this GL's limit of " + std::to_string(limit) + " pixels a side");
}

}  // namespace ivie::gl
