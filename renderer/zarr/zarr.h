// OME-Zarr stores (NGFF v0.4 on Zarr v2, v0.5 on Zarr v3 with sharding): the metadata of every
// pyramid level, and any box of one level, channel and time point read from the chunks it touches.
// Depends on: renderer/core/errors.h; nlohmann_json, zlib, libzstd and libblosc in the .cpp files.
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

namespace ivie::zarr {

// The sample types IVIE loads (signed ones become unsigned or float32 in renderer/volume).
enum class DType { uint8, int8, uint16, int16, float32 };

// Bytes per sample.
std::size_t dtype_size(DType t);
// "uint8", "int16", ...
const char* to_string(DType t);

using Index3 = std::array<std::int64_t, 3>;  // x, y, z

// One resolution level of the pyramid.
struct Level {
  std::string path;                        // the array's path inside the store ("0", "s1", ...)
  Index3 dims{0, 0, 0};                    // nx, ny, nz (nz = 1 for a 2-D image)
  std::array<double, 3> spacing{1, 1, 1};  // voxel size sx, sy, sz from the scale transformations
  std::array<double, 3> origin{0, 0, 0};   // world position of voxel (0,0,0): the translations
  Index3 chunk{0, 0, 0};                   // the decoded unit: a chunk, or a shard's inner chunk
  bool sharded = false;
};

// A channel's display defaults from the "omero" metadata.
struct Channel {
  std::string label;
  bool has_color = false;
  std::array<double, 3> color{1, 1, 1};  // r, g, b in 0..1
  bool has_window = false;
  std::array<double, 2> window{0, 0};  // start, end
};

// What a store holds, from its metadata alone.
struct StoreInfo {
  std::string path;     // the store's folder, as given
  int zarr_format = 2;  // 2 (NGFF 0.4) or 3 (NGFF 0.5)
  std::string ngff_version;
  DType type = DType::uint8;
  int channels = 1;
  int times = 1;
  std::string unit;           // the spatial axes' unit as written ("micrometer"), "" when none
  std::vector<Level> levels;  // finest first
  std::vector<Channel> channel_info;  // as many as the omero metadata lists (may be none)
  std::vector<std::string> notes;     // what was assumed
};

// A box of voxels [lo, hi) per axis (x, y, z).
struct Region {
  Index3 lo{0, 0, 0};
  Index3 hi{0, 0, 0};
  Index3 size() const { return {hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]}; }
  std::int64_t voxels() const { return size()[0] * size()[1] * size()[2]; }
};

// True when `path` names a folder that looks like a Zarr store (has .zgroup, .zattrs or zarr.json).
bool is_store(const std::string& path);

namespace detail {
struct Array;
}

// An opened store: its metadata read once and validated; samples are read on demand.
// Copyable and cheap to share; reads are const and safe from several threads at once.
class Store {
 public:
  // Reads and checks every level's metadata. Throws UserError ("bad_file", naming the metadata
  // file and what is wrong) for a malformed or unsupported store, "not_found" for a missing one.
  static Store open(const std::string& path);

  const StoreInfo& info() const { return *info_; }
  // Reads `box` of one level, channel and time point into `out` (x fastest, then y, then z; the
  // machine's byte order), decoding only the chunks the box touches; missing chunks read as the
  // fill value. `out` must hold box.voxels() * dtype_size(info().type) bytes. Throws UserError for
  // a box outside the level, a bad index and every corrupt chunk or shard.
  void read_region(int level, int channel, int time, const Region& box,
                   std::span<std::byte> out) const;

 private:
  std::shared_ptr<const StoreInfo> info_;
  std::vector<std::shared_ptr<const detail::Array>> arrays_;  // one per level
};

// The whole box of a level.
Region full_region(const Level& level);

}  // namespace ivie::zarr
