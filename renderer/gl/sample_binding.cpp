// Field textures, the tables texture and uniform/sampler binding of the shared sample model.
// Depends on: renderer/gl (objects, volume textures), renderer/sample (glsl).
#include "renderer/gl/sample_binding.h"

#include <string>

#include "renderer/gl/volume_texture.h"

namespace ivie::gl {

const Texture& FieldTextures::get(const Api& gl, const Field& f, const char* field_name) {
  for (auto it = entries_.begin(); it != entries_.end(); ++it)
    if (it->id == f.id) {
      entries_.splice(entries_.begin(), entries_, it);
      return entries_.front().texture;
    }
  Texture tex = upload_volume(gl, f, field_name);
  ++uploads_;
  entries_.push_front({f.id, std::move(tex)});
  while (static_cast<int>(entries_.size()) > capacity_) entries_.pop_back();
  return entries_.front().texture;
}

int SampleBinding::bind(const Api& gl, GLuint program, const sample::glsl::Variant& variant,
                        const std::vector<sample::glsl::Uniform>& uniforms,
                        const sample::glsl::TableImage& tables, std::span<const GLuint> volumes,
                        GLuint boundary, int first_unit) {
  if (!tables_ || !(held_ == tables)) {
    if (!tables_) tables_ = nearest_texture(gl, GL_TEXTURE_2D);
    gl.BindTexture(GL_TEXTURE_2D, tables_.id());
    gl.TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, tables.width, tables.rows, 0, GL_RGBA, GL_FLOAT,
                  tables.texels.data());
    check_error(gl, "gl::SampleBinding: tables");
    held_ = tables;
    ++table_uploads_;
  }
  gl.UseProgram(program);
  for (const sample::glsl::Uniform& u : uniforms) {
    const auto count = u.values.size() / static_cast<std::size_t>(u.components);
    for (std::size_t i = 0; i < count; ++i) {
      const std::string name = count > 1 ? u.name + "[" + std::to_string(i) + "]" : u.name;
      const GLint loc = gl.GetUniformLocation(program, name.c_str());
      if (loc < 0) continue;  // optimised away: this program does not read it
      const float* x = u.values.data() + i * static_cast<std::size_t>(u.components);
      if (u.integer) {
        gl.Uniform1i(loc, static_cast<GLint>(x[0]));
        continue;
      }
      switch (u.components) {
        case 1:
          gl.Uniform1f(loc, x[0]);
          break;
        case 2:
          gl.Uniform2f(loc, x[0], x[1]);
          break;
        case 3:
          gl.Uniform3f(loc, x[0], x[1], x[2]);
          break;
        default:
          gl.Uniform4f(loc, x[0], x[1], x[2], x[3]);
          break;
      }
    }
  }
  int unit = first_unit;
  for (const sample::glsl::Sampler& s : sample::glsl::samplers(variant)) {
    using Role = sample::glsl::Sampler::Role;
    const GLuint tex = s.role == Role::volume ? volumes[static_cast<std::size_t>(s.channel)]
                       : s.role == Role::boundary_gradient ? boundary
                                                           : tables_.id();
    const GLenum target = s.role == Role::tables ? GL_TEXTURE_2D
                          : s.is_3d              ? GL_TEXTURE_3D
                                                 : GL_TEXTURE_2D_ARRAY;
    gl.Uniform1i(gl.GetUniformLocation(program, s.name.c_str()), unit);
    gl.ActiveTexture(static_cast<GLenum>(GL_TEXTURE0 + unit));
    gl.BindTexture(target, tex);
    ++unit;
  }
  gl.ActiveTexture(GL_TEXTURE0);
  return unit;
}

}  // namespace ivie::gl
