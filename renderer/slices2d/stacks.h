// The paper's three stacks of 2-D textures per field, one GL_TEXTURE_2D_ARRAY per axis (layers are
// 2-D textures: bilinear in-plane, never filtered across layers), uploaded on first use and kept
// in an LRU cache keyed by Field::id. Depends on: renderer/gl, renderer/volume.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <list>
#include <vector>

#include "renderer/gl/objects.h"
#include "renderer/volume/volume.h"

namespace ivie::slices2d {

// Texels a side of the tiles whose value ranges let a frame skip transparent parts of a slice.
constexpr int kTile = 16;

// Tiles along an axis of n texels: tile t covers texels [t*kTile, min((t+1)*kTile, n-1)], so
// neighbours share their edge texel (what bilinear filtering between them reads).
int tile_count(std::int64_t n);

// One axis's stack of a field.
struct Stack {
  gl::Texture texture;  // empty until uploaded
  std::size_t bytes = 0;  // texels and tile ranges held
  int tiles_u = 0, tiles_v = 0;
  // Min and max sample of each tile of each layer, layer-major, then v, then u.
  std::vector<std::array<float, 2>> tile_range;
  const std::array<float, 2>& range(std::int64_t layer, int tv, int tu) const {
    return tile_range[static_cast<std::size_t>((layer * tiles_v + tv) * tiles_u + tu)];
  }
};

// How the shader turns a texel back into data units: value = texel * scale (R8 and R16 are
// normalised, R32F holds the value itself).
double texel_scale(SampleType t);

// `count` layers of `field` along `axis` from `first_layer`, in texture order: each layer is
// plane_axes(axis)[0] fastest, then plane_axes(axis)[1]; the samples' bytes are unchanged.
std::vector<std::byte> gather_layers(const Field& field, int axis, std::int64_t first_layer,
                                     std::int64_t count);

// The resident stacks. Lives on the GL context's thread.
class StackCache {
 public:
  // Keeps the stacks of at most `capacity` fields (at least 2: a field and its gradient).
  StackCache(const gl::Api& gl, int capacity);

  // The stack of `field` along `axis`, uploaded now if it is not resident. Throws UserError
  // "too_large" when the field exceeds the GL limits on texture size or layer count.
  const Stack& get(const Field& field, int axis);

  // Stacks uploaded since construction: one per (field, axis) the first time it is drawn.
  std::uint64_t uploads() const { return uploads_; }
  int resident() const { return static_cast<int>(entries_.size()); }
  // Bytes of the resident stacks (texture memory: the process's own with llvmpipe).
  std::size_t bytes() const;
  // Drops least recently used fields' stacks until bytes() <= max_bytes, keeping those drawn
  // since the last trim (at least the most recently used field's).
  void trim(std::size_t max_bytes);

 private:
  struct Entry {
    std::uint64_t id = 0;
    bool used = false;  // drawn since the last trim()
    std::array<Stack, 3> stacks;
  };
  void upload(Stack& stack, const Field& field, int axis);

  const gl::Api& gl_;
  int capacity_;
  std::list<Entry> entries_;  // most recently used first; a list keeps references stable
  std::uint64_t uploads_ = 0;
};

}  // namespace ivie::slices2d
