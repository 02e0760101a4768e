// Volumes: scalar fields on a regular grid (one per fluorescence channel) and their metadata.
// Depends on: renderer/core (Box, errors).
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "renderer/core/camera.h"

namespace ivie {

enum class SampleType { uint8, uint16, float32 };

std::size_t sample_size(SampleType t);
const char* to_string(SampleType t);

using Dims = std::array<std::int64_t, 3>;  // nx, ny, nz
using Spacing = std::array<double, 3>;     // sx, sy, sz in physical units

// One channel: samples x fastest, then y, then z. Immutable once made (shared between sessions,
// caches and render threads through shared_ptr<const Field>).
struct Field {
  Dims dims{0, 0, 0};
  Spacing spacing{1, 1, 1};
  SampleType type = SampleType::uint8;
  std::vector<std::byte> bytes;       // voxel_count() * sample_size(type)
  std::array<double, 2> range{0, 0};  // min and max of the finite samples
  struct NonFinite {
    std::uint64_t nan = 0, pos_inf = 0, neg_inf = 0;
    std::uint64_t total() const { return nan + pos_inf + neg_inf; }
  };
  NonFinite nonfinite;   // float samples that are not finite (counted, not in `range`)
  std::uint64_t id = 0;  // unique per content made in this process: a cache key

  std::int64_t voxel_count() const { return dims[0] * dims[1] * dims[2]; }
  template <class T>
  std::span<const T> samples() const {
    return {reinterpret_cast<const T*>(bytes.data()), bytes.size() / sizeof(T)};
  }
  template <class T>
  std::span<T> samples_mut() {
    return {reinterpret_cast<T*>(bytes.data()), bytes.size() / sizeof(T)};
  }
  // Sample (i, j, k) as a double, whatever the type (slow: for tests and tools).
  double at(std::int64_t i, std::int64_t j, std::int64_t k) const;
  // World box [0,(n-1)s] per axis.
  Box box() const;
  // The contract's unit distance: the smallest voxel spacing.
  double unit() const;
};

// The box every renderer draws for a field: Field::box(), except that an axis of dimension 1
// (zero thickness) becomes a slab one unit (Field::unit()) thick centred on its plane, so a
// single slice is a visible layer rather than nothing (docs/reference.md).
Box render_box(const Field& field);

// Makes a field of the given shape with zeroed samples and a fresh id.
Field make_field(Dims dims, Spacing spacing, SampleType type);
// Recomputes range and assigns a fresh id: call after writing samples.
void finish_field(Field& f);
// A fresh process-unique id for a new field content.
std::uint64_t next_field_id();

// One resolution level of a pyramid (an OME-Zarr store's multiscales): its voxel grid and voxel
// size.
struct LevelInfo {
  Dims dims{0, 0, 0};
  Spacing spacing{1, 1, 1};
};

// A box of voxels [lo, hi) per axis of one pyramid level.
struct LevelRegion {
  int level = 0;
  Dims lo{0, 0, 0};
  Dims hi{0, 0, 0};
  std::int64_t voxels() const { return (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2]); }
  bool operator==(const LevelRegion&) const = default;
};
// "<level> <lo x y z> <hi x y z>": a region's name in cache keys.
std::string to_string(const LevelRegion& r);

struct Volume {
  std::string name;
  std::string unit;                                    // "µm", "mm", "" when the file does not say
  std::vector<std::shared_ptr<const Field>> channels;  // same dims, spacing and type
  std::vector<std::string> notes;  // what the loader assumed, e.g. "z spacing not stored: ..."
  // Display colours (r, g, b in 0..1) the file gives its channels (ImageJ LUTs, OME Channel
  // Color), in channel order; empty (or shorter than the channels) where it gives none.
  std::vector<std::array<double, 3>> channel_colors;
  // Display windows (start, end of the contrast range) the file gives its channels (OME-Zarr's
  // omero metadata), in channel order; empty (or shorter) where it gives none.
  std::vector<std::array<double, 2>> channel_windows;
  // The pyramid level the samples are (0 = the file's finest; a store over the memory budget
  // loads a coarser one over the same world box).
  int level = 0;
  // Every level of the file's pyramid, finest first, each with the spacing that stretches its
  // grid over level 0's box (VolumeInfo::at_level); empty for a file without one.
  std::vector<LevelInfo> levels;
  // Set when the channels hold a part of a volume (the region of a finer level a view needs):
  // where it lies in the whole volume's world, which the camera and the overlays are set in.
  struct Part {
    glm::dvec3 origin{0.0};  // world position of the channels' voxel (0, 0, 0)
    Box whole;               // the whole volume's world box
    std::string key;         // which part of which volume: frames of it are cached under it
  };
  std::optional<Part> part;

  const Field& channel(int c) const { return *channels.at(static_cast<std::size_t>(c)); }
  int channel_count() const { return static_cast<int>(channels.size()); }
  Dims dims() const { return channels.at(0)->dims; }
  Spacing spacing() const { return channels.at(0)->spacing; }
  SampleType type() const { return channels.at(0)->type; }
  int level_count() const { return levels.empty() ? 1 : static_cast<int>(levels.size()); }
};

// For a view of a pyramid that sees `visible` (world units, level 0's box; camera.h's
// visible_box) with pixels `footprint` wide where it is nearest: the coarsest level finer than
// `resident` whose voxels are no wider than a pixel (their smallest spacing), or level 0 when
// none is, and its voxels around `visible`, `halo` more on each side (interpolation, gradients,
// a chain's neighbourhoods); the next coarser level while that region holds more than
// `max_voxels`. Nothing when no level finer than `resident` is needed or fits.
// `levels` as Volume::levels.
std::optional<LevelRegion> region_for_view(const std::vector<LevelInfo>& levels, int resident,
                                           const Box& visible, double footprint, int halo,
                                           std::int64_t max_voxels);

}  // namespace ivie
