// Texture stacks: CPU gather into layer order, chunked upload, per-layer ranges, LRU eviction.
// Depends on: renderer/gl, renderer/volume, renderer/core/errors.h.
#include "renderer/slices2d/stacks.h"

#include <algorithm>
#include <cassert>
#include <cstring>
#include <string>
#include <utility>

#include "renderer/core/errors.h"
#include "renderer/gl/volume_texture.h"
#include "renderer/slices2d/plan.h"

namespace ivie::slices2d {

namespace {

// Uploads go in pieces of about this many bytes, so the gather buffer stays small.
constexpr std::size_t kChunkBytes = std::size_t{64} << 20;

struct Format {
  GLenum internal, type;
};

Format texture_format(SampleType t) {
  switch (t) {
    case SampleType::uint8:
      return {GL_R8, GL_UNSIGNED_BYTE};
    case SampleType::uint16:
      return {GL_R16, GL_UNSIGNED_SHORT};  // full 16-bit precision
    case SampleType::float32:
      return {GL_R32F, GL_FLOAT};
  }
  return {GL_R8, GL_UNSIGNED_BYTE};
}

// x-axis layers: each output texel comes from a different row, so this one is a strided gather
// (Word: an unsigned type of the sample's size).
template <class Word>
void gather_x(const Field& f, std::int64_t first, std::int64_t count, std::byte* out) {
  const auto [nx, ny, nz] = f.dims;
  const auto* in = reinterpret_cast<const Word*>(f.bytes.data());
  auto* o = reinterpret_cast<Word*>(out);
  for (std::int64_t k = 0; k < nz; ++k)
    for (std::int64_t j = 0; j < ny; ++j) {
      const Word* row = in + (k * ny + j) * nx + first;
      for (std::int64_t i = 0; i < count; ++i) o[(i * nz + k) * ny + j] = row[i];
    }
}

// The tile ranges of `count` layers of w x h texels (layer-major, u fastest).
template <class T>
void tile_ranges(const std::byte* data, std::int64_t w, std::int64_t h, std::int64_t count,
                 int tiles_u, int tiles_v, std::array<float, 2>* out) {
  const auto* v = reinterpret_cast<const T*>(data);
  for (std::int64_t l = 0; l < count; ++l)
    for (int tv = 0; tv < tiles_v; ++tv)
      for (int tu = 0; tu < tiles_u; ++tu) {
        const std::int64_t u0 = std::int64_t{tu} * kTile, u1 = std::min(u0 + kTile, w - 1);
        const std::int64_t v0 = std::int64_t{tv} * kTile, v1 = std::min(v0 + kTile, h - 1);
        T lo = v[(l * h + v0) * w + u0], hi = lo;
        for (std::int64_t y = v0; y <= v1; ++y) {
          const T* row = v + (l * h + y) * w;
          const auto [a, b] = std::minmax_element(row + u0, row + u1 + 1);
          lo = std::min(lo, *a), hi = std::max(hi, *b);
        }
        *out++ = {static_cast<float>(lo), static_cast<float>(hi)};
      }
}

void compute_tile_ranges(SampleType t, const std::byte* data, std::int64_t w, std::int64_t h,
                         std::int64_t count, int tiles_u, int tiles_v, std::array<float, 2>* out) {
  switch (t) {
    case SampleType::uint8:
      return tile_ranges<std::uint8_t>(data, w, h, count, tiles_u, tiles_v, out);
    case SampleType::uint16:
      return tile_ranges<std::uint16_t>(data, w, h, count, tiles_u, tiles_v, out);
    case SampleType::float32:
      return tile_ranges<float>(data, w, h, count, tiles_u, tiles_v, out);
  }
}

}  // namespace

int tile_count(std::int64_t n) {
  return static_cast<int>(std::max<std::int64_t>(1, (n - 1 + kTile - 1) / kTile));
}

double texel_scale(SampleType t) {
  switch (t) {
    case SampleType::uint8:
      return 255.0;
    case SampleType::uint16:
      return 65535.0;
    case SampleType::float32:
      return 1.0;
  }
  return 1.0;
}

std::vector<std::byte> gather_layers(const Field& f, int axis, std::int64_t first,
                                     std::int64_t count) {
  assert(first >= 0 && count >= 0 && first + count <= f.dims[axis] &&
         "slices2d::gather_layers(): layers out of range");
  const auto es = static_cast<std::int64_t>(sample_size(f.type));
  const auto [nx, ny, nz] = f.dims;
  std::vector<std::byte> out(static_cast<std::size_t>(count * es * f.voxel_count() / f.dims[axis]));
  if (axis == 2) {
    std::memcpy(out.data(), f.bytes.data() + first * nx * ny * es, out.size());
  } else if (axis == 1) {
    // y layers: rows of x stay contiguous, one row per (layer, z).
    const auto row = static_cast<std::size_t>(nx * es);
    for (std::int64_t j = 0; j < count; ++j)
      for (std::int64_t k = 0; k < nz; ++k)
        std::memcpy(out.data() + static_cast<std::size_t>(j * nz + k) * row,
                    f.bytes.data() + static_cast<std::size_t>(k * ny + first + j) * row, row);
  } else if (es == 1) {
    gather_x<std::uint8_t>(f, first, count, out.data());
  } else if (es == 2) {
    gather_x<std::uint16_t>(f, first, count, out.data());
  } else {
    gather_x<std::uint32_t>(f, first, count, out.data());
  }
  return out;
}

StackCache::StackCache(const gl::Api& gl, int capacity)
    : gl_(gl), capacity_(std::max(capacity, 2)) {}

const Stack& StackCache::get(const Field& field, int axis) {
  auto it = std::find_if(entries_.begin(), entries_.end(),
                         [&](const Entry& e) { return e.id == field.id; });
  if (it == entries_.end()) {
    if (static_cast<int>(entries_.size()) >= capacity_) entries_.pop_back();
    entries_.emplace_front();
    entries_.front().id = field.id;
  } else {
    entries_.splice(entries_.begin(), entries_, it);
  }
  entries_.front().used = true;
  Stack& stack = entries_.front().stacks[static_cast<std::size_t>(axis)];
  if (!stack.texture) upload(stack, field, axis);
  return stack;
}

std::size_t StackCache::bytes() const {
  std::size_t n = 0;
  for (const Entry& e : entries_)
    for (const Stack& s : e.stacks) n += s.bytes;
  return n;
}

void StackCache::trim(std::size_t max_bytes) {
  // The fields drawn since the last trim are the most recently used ones: they stay.
  std::size_t keep = 0;
  for (Entry& e : entries_) keep += std::exchange(e.used, false);
  while (entries_.size() > std::max<std::size_t>(keep, 1) && bytes() > max_bytes)
    entries_.pop_back();
}

void StackCache::upload(Stack& stack, const Field& field, int axis) {
  const auto [u, v] = plane_axes(axis);
  const std::int64_t w = field.dims[u], h = field.dims[v], layers = field.dims[axis];
  GLint max_size = 0, max_layers = 0;
  gl_.GetIntegerv(GL_MAX_TEXTURE_SIZE, &max_size);
  gl_.GetIntegerv(GL_MAX_ARRAY_TEXTURE_LAYERS, &max_layers);
  if (w > max_size || h > max_size || layers > max_layers)
    throw UserError("too_large", "volume",
                    "volume: " + std::to_string(field.dims[0]) + "x" +
                        std::to_string(field.dims[1]) + "x" + std::to_string(field.dims[2]) +
                        " exceeds this GL's 2-D texture limits (" + std::to_string(max_size) +
                        " texels a side, " + std::to_string(max_layers) + " layers)");
  const Format fmt = texture_format(field.type);
  // ±Inf clamped to the finite range before filtering, as the 3-D texture methods do.
  const std::vector<float> finite = gl::finite_samples(field);
  Field clamped;
  if (!finite.empty()) {
    clamped = field;
    std::memcpy(clamped.bytes.data(), finite.data(), clamped.bytes.size());
  }
  const Field& src = finite.empty() ? field : clamped;
  gl::Texture tex = gl::linear_texture(gl_, GL_TEXTURE_2D_ARRAY);
  gl_.PixelStorei(GL_UNPACK_ALIGNMENT, 1);  // rows of odd widths are not padded
  const auto W = static_cast<GLsizei>(w), H = static_cast<GLsizei>(h);
  gl_.TexImage3D(GL_TEXTURE_2D_ARRAY, 0, static_cast<GLint>(fmt.internal), W, H,
                 static_cast<GLsizei>(layers), 0, GL_RED, fmt.type, nullptr);
  stack.tiles_u = tile_count(w), stack.tiles_v = tile_count(h);
  const auto tiles_per_layer = static_cast<std::size_t>(stack.tiles_u * stack.tiles_v);
  stack.tile_range.assign(tiles_per_layer * static_cast<std::size_t>(layers), {0.0f, 0.0f});
  stack.bytes = static_cast<std::size_t>(w * h * layers) * sample_size(field.type) +
                stack.tile_range.size() * sizeof(stack.tile_range[0]);
  const std::int64_t layer_bytes = w * h * static_cast<std::int64_t>(sample_size(field.type));
  const std::int64_t chunk =
      std::max<std::int64_t>(1, static_cast<std::int64_t>(kChunkBytes) / layer_bytes);
  for (std::int64_t first = 0; first < layers; first += chunk) {
    const std::int64_t count = std::min(chunk, layers - first);
    // z layers are the field's own memory order: no copy.
    std::vector<std::byte> gathered;
    const std::byte* data = src.bytes.data() + first * layer_bytes;
    if (axis != 2) {
      gathered = gather_layers(src, axis, first, count);
      data = gathered.data();
    }
    compute_tile_ranges(
        field.type, data, w, h, count, stack.tiles_u, stack.tiles_v,
        stack.tile_range.data() + tiles_per_layer * static_cast<std::size_t>(first));
    gl_.TexSubImage3D(GL_TEXTURE_2D_ARRAY, 0, 0, 0, static_cast<GLint>(first), W, H,
                      static_cast<GLsizei>(count), GL_RED, fmt.type, data);
  }
  gl::check_error(gl_, "slices2d::StackCache::upload()");
  stack.texture = std::move(tex);
  ++uploads_;
}

}  // namespace ivie::slices2d
