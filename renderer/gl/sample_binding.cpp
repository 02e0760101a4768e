// Field textures, the tables texture and uniform/sampler binding of the shared sample model, and
// the slice methods' blending.
// Depends on: renderer/gl (objects, volume textures), renderer/sample (glsl).
#include "renderer/gl/sample_binding.h"

#include <string>
#include <utility>

#include "renderer/gl/volume_texture.h"

namespace ivie::gl {

const Texture* FieldTextures::find(std::uint64_t id, bool gradient) {
  for (auto it = entries_.begin(); it != entries_.end(); ++it)
    if (it->id == id && it->gradient == gradient) {
      entries_.splice(entries_.begin(), entries_, it);
      entries_.front().used = true;
      return &entries_.front().texture;
    }
  return nullptr;
}

const Texture& FieldTextures::insert(std::uint64_t id, bool gradient, Texture tex,
                                     std::size_t bytes) {
  ++uploads_;
  entries_.push_front({id, gradient, std::move(tex), bytes, true});
  while (static_cast<int>(entries_.size()) > capacity_) entries_.pop_back();
  return entries_.front().texture;
}

std::size_t FieldTextures::bytes() const {
  std::size_t n = 0;
  for (const Entry& e : entries_) n += e.bytes;
  return n;
}

void FieldTextures::trim(std::size_t max_bytes) {
  std::size_t keep = 0;
  for (Entry& e : entries_) keep += std::exchange(e.used, false);
  while (entries_.size() > keep && bytes() > max_bytes) entries_.pop_back();
}

const Texture& FieldTextures::get(const Api& gl, const Field& f, const char* field_name) {
  if (const Texture* t = find(f.id, false)) return *t;
  // upload_volume(): R16 for 8- and 16-bit samples, R32F for float.
  const std::size_t texel = f.type == SampleType::float32 ? 4 : 2;
  return insert(f.id, false, upload_volume(gl, f, field_name),
                static_cast<std::size_t>(f.voxel_count()) * texel);
}

const Texture& FieldTextures::gradient(const Api& gl, const Field& f) {
  if (const Texture* t = find(f.id, true)) return *t;
  const std::vector<float> texels = sample::glsl::gradient_texels(f);
  Texture tex = linear_texture_3d(gl);
  gl.TexImage3D(GL_TEXTURE_3D, 0, GL_RGB16F, static_cast<GLsizei>(f.dims[0]),
                static_cast<GLsizei>(f.dims[1]), static_cast<GLsizei>(f.dims[2]), 0, GL_RGB,
                GL_FLOAT, texels.data());
  check_error(gl, "gl::FieldTextures::gradient()");
  return insert(f.id, true, std::move(tex), static_cast<std::size_t>(f.voxel_count()) * 6);
}

ChannelTextures channel_textures(const Api& gl, FieldTextures& fields,
                                 const std::vector<ChannelView>& channels, const RenderParams& p,
                                 int table_size) {
  fields.reserve(2 * static_cast<int>(channels.size()) + 2);
  ChannelTextures out;
  for (const ChannelView& ch : channels) {
    out.volumes.push_back(
        fields.get(gl, *ch.field, channels.size() > 1 ? "channels" : "volume").id());
    out.tables.push_back(sample::make_tables(ch, p, table_size));
    out.texel_scales.push_back(texel_scale(ch.field->type));
  }
  return out;
}

void upload_segments(const Api& gl, Texture& tex, const std::vector<float>& texels, int n) {
  if (!tex) tex = linear_texture(gl, GL_TEXTURE_2D_ARRAY);
  const auto layers = static_cast<GLsizei>(
      texels.size() / (4u * static_cast<std::size_t>(n) * static_cast<std::size_t>(n)));
  gl.BindTexture(GL_TEXTURE_2D_ARRAY, tex.id());
  gl.TexImage3D(GL_TEXTURE_2D_ARRAY, 0, GL_RGBA32F, n, n, layers, 0, GL_RGBA, GL_FLOAT,
                texels.data());
  check_error(gl, "gl::upload_segments");
}

int SampleBinding::bind(const Api& gl, GLuint program, const sample::glsl::Variant& variant,
                        const std::vector<sample::glsl::Uniform>& uniforms,
                        const sample::glsl::TableImage& tables, std::span<const GLuint> volumes,
                        std::span<const GLuint> gradients, GLuint boundary, int first_unit) {
  if (!tables_ || held_.width != tables.width || held_.rows != tables.rows ||
      held_.texels != tables.texels) {
    if (!tables_) tables_ = nearest_texture(gl, GL_TEXTURE_2D);
    gl.BindTexture(GL_TEXTURE_2D, tables_.id());
    gl.TexImage2D(GL_TEXTURE_2D, 0, GL_RGBA32F, tables.width, tables.rows, 0, GL_RGBA, GL_FLOAT,
                  tables.texels.data());
    check_error(gl, "gl::SampleBinding: tables");
    held_.width = tables.width, held_.rows = tables.rows, held_.texels = tables.texels;
    ++table_uploads_;
  }
  if (tables.segment_n > 0 && !(held_segments_ == tables.segments)) {
    upload_segments(gl, segments_, tables.segments, tables.segment_n);
    held_segments_ = tables.segments;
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
    const auto c = static_cast<std::size_t>(s.channel);
    const GLuint tex = s.role == Role::volume              ? volumes[c]
                       : s.role == Role::gradient          ? gradients[c]
                       : s.role == Role::boundary_gradient ? boundary
                       : s.role == Role::segments          ? segments_.id()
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

void begin_slice_blending(const Api& gl, Mode mode) {
  gl.Enable(GL_BLEND);
  if (mode == Mode::mip || mode == Mode::minip) {
    gl.BlendEquation(mode == Mode::mip ? GL_MAX : GL_MIN);
  } else if (mode == Mode::average) {
    gl.BlendEquation(GL_FUNC_ADD);
    gl.BlendFunc(GL_ONE, GL_ONE);
  } else {
    // Front to back: what is already there (A_dst) hides (1 - A_dst) of the new slice.
    gl.BlendEquation(GL_FUNC_ADD);
    gl.BlendFunc(GL_ONE_MINUS_DST_ALPHA, GL_ONE);
  }
}

void end_slice_blending(const Api& gl) {
  gl.Disable(GL_BLEND);
  gl.BlendEquation(GL_FUNC_ADD);
}

}  // namespace ivie::gl
