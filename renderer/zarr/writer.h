// OME-Zarr v0.5 (Zarr v3) pyramids written from level 0's planes as they come: each coarser level
// is the mean of the finer one, built slab by slab, so no level is ever held whole.
// Depends on: zarr.h (DType, Level, Channel), renderer/core/errors.h; nlohmann_json and the
// codecs of codecs.h in writer.cpp.
#pragma once
#include <array>
#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "renderer/zarr/zarr.h"

namespace ivie::zarr {

// How chunks are compressed (after the little-endian bytes codec).
enum class Codec { zstd, blosc, none };

// "zstd", "blosc", "none".
const char* to_string(Codec c);

// What a pyramid holds and how it is cut.
struct PyramidSpec {
  Index3 dims{0, 0, 0};                    // level 0's nx, ny, nz
  std::array<double, 3> spacing{1, 1, 1};  // level 0's voxel size
  std::string unit;  // the space axes' NGFF unit ("micrometer", ...); "" writes none
  DType type = DType::uint16;
  int channels = 1;  // a "c" axis is written when there are several
  int times = 1;     // a "t" axis is written when there are several
  // The omero channels (label, colour) when known; empty writes no omero metadata. Each channel's
  // window is the range of its samples, measured while writing.
  std::vector<Channel> channel_info;
  Index3 chunk{0, 0, 0};  // chunk shape (x, y, z); 0 on an axis: default_chunk()'s
  Codec codec = Codec::zstd;
  std::int64_t top = 256;  // levels are added until the largest axis has at most this many voxels
  std::string name;        // the multiscale's name
  int threads = 0;         // threads compressing chunks; 0: one per core
  // What level 0's slabs (chunk-depth planes of every channel) may hold: the default chunk is
  // made thinner for wider planes (a writer holds about 4/3 of this in all).
  std::int64_t slab_budget = std::int64_t{2} << 30;
};

// About 1 MiB chunks 64 planes deep: 64^3 for 2- and 4-byte samples (512 KiB, 1 MiB),
// 128 x 128 x 64 for bytes (1 MiB).
Index3 default_chunk(DType t);

// The levels `spec` makes, finest first (path "0", "1", ...). The chunk is spec.chunk, else
// default_chunk() halved in depth (and doubled in width) while level 0's slabs would exceed
// spec.slab_budget, clamped to each level's dims.
// Level k+1 halves (rounding up) each axis of level k that has more than one voxel and whose
// spacing is at most 1.5 times the finest such axis's: an anisotropic stack is halved across its
// fine axes until they catch up with the coarse one. Levels are added while an axis has more than
// `spec.top` voxels. A halved axis's origin moves by half a finer voxel (the centre of the pair
// it averages).
std::vector<Level> plan_pyramid(const PyramidSpec& spec);

// Writes one pyramid. Everything goes to `path` + ".partial" first; finish() writes the metadata
// and renames it to `path`, so a store at `path` is always complete. A writer destroyed before
// finish() (an input that failed half way) removes the partial store.
class PyramidWriter {
 public:
  // Creates `path`.partial. Throws UserError when `path` or `path`.partial exists, the folder it
  // would be in does not, or the spec is invalid (no voxels, no channels, a chunk below 1).
  PyramidWriter(std::string path, PyramidSpec spec);
  ~PyramidWriter();
  PyramidWriter(const PyramidWriter&) = delete;
  PyramidWriter& operator=(const PyramidWriter&) = delete;

  const std::vector<Level>& levels() const;
  // Level 0's plane z of channel c and time point t: nx * ny samples, x fastest, the machine's
  // byte order. Each channel's planes come in z order, time point by time point; channels may
  // interleave. Chunks are written as soon as their slab of planes is complete. A plane out of
  // order or of the wrong size is a logic_error (the caller's bug).
  void write_plane(int t, int c, std::int64_t z, std::span<const std::byte> plane);
  // After every plane of every channel and time point: writes the metadata and renames the store.
  void finish();

  struct Stats {
    std::uint64_t chunks = 0;        // chunk files written
    std::uint64_t empty_chunks = 0;  // chunks not written: every sample 0 (the fill value)
    std::uint64_t bytes = 0;         // bytes of the chunk files
  };
  Stats stats() const;

 private:
  struct State;
  std::unique_ptr<State> s_;
};

}  // namespace ivie::zarr
