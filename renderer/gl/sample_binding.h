// The GL side of the shared sample model (renderer/sample/glsl.h): per-field textures uploaded
// once per Field::id, the classification tables as one texture re-sent only when they change,
// the binding of a frame's uniforms and samplers to a program, and the slice methods' blending.
// Depends on: renderer/gl (objects, volume textures), renderer/sample (glsl).
#pragma once
#include <cstdint>
#include <list>
#include <span>
#include <vector>

#include "renderer/gl/objects.h"
#include "renderer/sample/glsl.h"
#include "renderer/sample/sample.h"
#include "renderer/volume/volume.h"

namespace ivie::gl {

// 3-D textures of the fields a method draws (channels, gradients), keyed by Field::id and kept
// while they are among the `capacity` most recently used: a frame that changes only a colour
// map uploads nothing.
class FieldTextures {
 public:
  explicit FieldTextures(int capacity) : capacity_(capacity) {}
  // The texture of `f` (upload_volume() on first use; UserError "too_large" names `field_name`).
  const Texture& get(const Api& gl, const Field& f, const char* field_name);
  // The RGB16F texture of `f`'s per-voxel gradient (sample::glsl::gradient_texels()), made on
  // first use and kept like the fields' textures.
  const Texture& gradient(const Api& gl, const Field& f);
  // Raises the capacity (a frame must keep every field it draws resident).
  void reserve(int capacity) { capacity_ = std::max(capacity_, capacity); }
  // 3-D textures uploaded since construction (fields and gradients).
  int uploads() const { return uploads_; }
  // Bytes of the resident textures (texture memory: the process's own with llvmpipe).
  std::size_t bytes() const;
  // Drops least recently used textures until bytes() <= max_bytes, keeping those used since the
  // last trim (what the last frame drew).
  void trim(std::size_t max_bytes);

 private:
  struct Entry {
    std::uint64_t id;
    bool gradient;
    Texture texture;
    std::size_t bytes;
    bool used;  // since the last trim()
  };
  const Texture* find(std::uint64_t id, bool gradient);
  const Texture& insert(std::uint64_t id, bool gradient, Texture tex, std::size_t bytes);
  int capacity_;
  std::list<Entry> entries_;  // most recently used first
  int uploads_ = 0;
};

// A frame's channels as the sample model's shaders read them (sample::glsl::uniforms(),
// SampleBinding::bind()): per channel its field's texture (kept in `fields`, first raised to hold
// every channel with its gradient, and a boundary gradient), its tables of `table_size` entries
// and its texel scale.
struct ChannelTextures {
  std::vector<GLuint> volumes;
  std::vector<sample::ChannelTables> tables;
  std::vector<double> texel_scales;
};
ChannelTextures channel_textures(const Api& gl, FieldTextures& fields,
                                 const std::vector<ChannelView>& channels, const RenderParams& p,
                                 int table_size);

// Uploads pre-integrated segment tables (n x n RGBA floats each, sample::SegmentTable::values
// laid end to end) as the layers of a linearly filtered 2-D array texture, made on first use; the
// caller's active texture unit is used for the upload.
void upload_segments(const Api& gl, Texture& tex, const std::vector<float>& texels, int n);

// The blending a slice method (slices2d, slices3d) draws its slices with, front to back into a
// target cleared to sample::glsl::projection_clear(mode) (0 in the composite-like modes):
// premultiplied samples under what is in front, (1 − A_dst) of each; project_pack()'s pairs by
// max (mip), min (minip) or addition (average). Enabled until end_slice_blending().
void begin_slice_blending(const Api& gl, Mode mode);
// Disables blending and restores the default equation.
void end_slice_blending(const Api& gl);

// The frame's sample model on a program: the tables texture (re-sent only when its texels
// change), the uniforms, and the samplers bound to texture units from `first_unit` on.
class SampleBinding {
 public:
  // `volumes[c]` is channel c's texture (3-D, or a 2-D array for stack2d), `gradients[c]` its
  // gradient texture (variant.gradient_textures), `boundary` the boundary-mode gradient's (0
  // when unused). Leaves GL_TEXTURE0 active. Returns the first texture unit after the sample
  // model's.
  int bind(const Api& gl, GLuint program, const sample::glsl::Variant& variant,
           const std::vector<sample::glsl::Uniform>& uniforms,
           const sample::glsl::TableImage& tables, std::span<const GLuint> volumes,
           std::span<const GLuint> gradients, GLuint boundary, int first_unit);
  // Table texture uploads since construction (the segment tables' included).
  int table_uploads() const { return table_uploads_; }

 private:
  Texture tables_;
  sample::glsl::TableImage held_;  // its tables (not its segments)
  Texture segments_;
  std::vector<float> held_segments_;
  int table_uploads_ = 0;
};

}  // namespace ivie::gl
