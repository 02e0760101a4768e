// Volume loaders: TIFF (ImageJ hyperstacks, OME-TIFF), NRRD, headerless raw and OME-Zarr stores,
// with metadata probing. Depends on: renderer/volume/volume.h, renderer/core/errors.h; libtiff,
// zlib and renderer/zarr in the .cpp files.
#pragma once
#include <cstddef>
#include <string>
#include <vector>

#include "renderer/volume/volume.h"

namespace ivie {

// Limits for one load. The budget is checked against dims * channels * bytes per sample before
// any sample buffer is allocated.
struct LoadOptions {
  std::size_t memory_budget = 8ull << 30;
  // The time point to load, 0 to VolumeInfo::times - 1; another is a UserError on "volume.time".
  int time = 0;
};

// What a file holds, read from its header only (no samples): the server lists volumes with it.
struct VolumeInfo {
  std::string name;    // the file name, without directories
  std::string format;  // "tiff", "imagej-tiff", "ome-tiff", "nrrd", "raw", "demo", "ome-zarr"
  Dims dims{0, 0, 0};
  Spacing spacing{1, 1, 1};
  std::string unit;  // "µm", "mm", ... or "" when the file does not say
  SampleType type =
      SampleType::uint8;  // what load_volume() gives (for signed files: see file_type)
  std::string file_type;  // the type stored in the file: "uint8", "int16", "float32", ...
  int channels = 1;
  int times =
      1;  // time points the file holds (ImageJ frames, OME SizeT); LoadOptions::time picks one
  std::vector<std::string> notes;  // what was assumed, e.g. "spacing not stored: 1 1 1 assumed"
  std::vector<std::array<double, 3>> channel_colors;   // as Volume::channel_colors
  std::vector<std::array<double, 2>> channel_windows;  // as Volume::channel_windows
  // The levels finest first; levels[0] is `dims` and `spacing`. Empty for a file without a
  // pyramid (levels_or_one() gives it its one level).
  std::vector<LevelInfo> levels;
  // Other files the samples are read from (a detached NRRD header's "data file"), as the
  // header resolves them: a server checks they stay inside its data root.
  std::vector<std::string> data_files;

  // Bytes of the loaded samples (for signed files of their float32 outcome: an upper bound).
  std::size_t bytes() const;
  // The most load_volume() holds at once, the budget it needs: bytes(), and for a signed file
  // one channel of its integer samples beside the float32 copies it converts them to.
  std::size_t load_bytes() const;
  // For a pyramid: load_bytes() of the finest level that load_volume() loads under `budget` (the
  // coarsest level's when none fits); for one level, load_bytes().
  std::size_t load_bytes(std::size_t budget) const;
  // The index of the level load_volume() picks under `budget`: the finest whose load_bytes()
  // fit, the coarsest when none does (its load is then refused as too large).
  int level_for(std::size_t budget) const;
  // `levels`, or the one level `dims` and `spacing` make.
  std::vector<LevelInfo> levels_or_one() const;
  // This info at level `i` (dims and, so that the world box stays level 0's, the spacing that
  // stretches the level's grid over it): what loading that level holds.
  VolumeInfo at_level(int i) const;
};

// How a headerless raw file is laid out. Channels follow one another, each a whole x-y-z block.
struct RawSpec {
  Dims dims{0, 0, 0};
  SampleType type = SampleType::uint8;
  Spacing spacing{1, 1, 1};
  bool big_endian = false;
  int channels = 1;
  std::size_t header_bytes = 0;  // bytes skipped at the start of the file
};

// Loads a TIFF or NRRD file, chosen by its magic bytes (and its extension for the error message),
// or an OME-Zarr store (a folder, docs/zarr.md): the finest level whose samples fit the budget.
// Throws UserError naming the file for anything wrong with it; code "too_large" over the budget.
Volume load_volume(const std::string& path, const LoadOptions& options = {});
// The samples of one region of one level of a pyramid (an OME-Zarr store), with that level's
// spacing stretched over level 0's box (Volume::levels) and the region's voxel (0,0,0) at the
// world origin: a view's part of a volume too big to hold whole (the caller sets Volume::part).
// Throws like load_volume(), and UserError on "volume.level" for a file without levels or a
// level or region it does not have.
Volume load_volume_region(const std::string& path, const LevelRegion& region,
                          const LoadOptions& options = {});
// Reads only the header of a TIFF or NRRD file or a Zarr store's metadata; throws like
// load_volume().
VolumeInfo probe_volume(const std::string& path);
// True when `path` is a folder load_volume() opens: an OME-Zarr store (it holds zarr.json,
// .zattrs or .zarray). Any other folder is not a volume.
bool is_volume_folder(const std::string& path);
// Loads a headerless raw file laid out as `spec`.
Volume load_raw(const std::string& path, const RawSpec& spec, const LoadOptions& options = {});
// The info of an already loaded (or generated) volume, e.g. the demo volume for a listing.
VolumeInfo describe_volume(const Volume& volume, const std::string& format);

}  // namespace ivie
