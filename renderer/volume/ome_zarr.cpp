// OME-Zarr stores as volumes: infos with levels, box reads into fields, the level load_volume()
// picks under a budget. Depends on: ome_zarr.h, detail.h, renderer/zarr, renderer/core/errors.h.
#include "renderer/volume/ome_zarr.h"

#include <filesystem>
#include <utility>

#include "renderer/core/errors.h"
#include "renderer/volume/detail.h"

namespace ivie {

namespace {

// The sample types a file and a store share, each with its name in the other.
constexpr std::pair<volume::FileType, zarr::DType> kTypes[] = {
    {volume::FileType::uint8, zarr::DType::uint8},
    {volume::FileType::int8, zarr::DType::int8},
    {volume::FileType::uint16, zarr::DType::uint16},
    {volume::FileType::int16, zarr::DType::int16},
    {volume::FileType::float32, zarr::DType::float32}};

volume::FileType stored_type(zarr::DType t) {
  for (const auto& [file, store] : kTypes)
    if (store == t) return file;
  return volume::FileType::uint8;
}

Dims dims_of(const zarr::Level& l) { return {l.dims[0], l.dims[1], l.dims[2]}; }

}  // namespace

VolumeInfo describe_store(const zarr::Store& store) {
  const auto& s = store.info();
  const auto& l0 = s.levels.front();
  auto info = volume::make_info(s.path, "ome-zarr", dims_of(l0), s.channels, stored_type(s.type),
                                l0.spacing, volume::normalize_unit(s.unit));
  // "NAME.zarr/" names NAME.zarr, not the empty name after its '/'.
  auto p = std::filesystem::path(s.path).lexically_normal();
  if (p.filename().empty()) p = p.parent_path();
  info.name = p.filename().string();
  info.times = s.times;
  for (const auto& l : s.levels) {
    volume::checked_bytes(s.path, dims_of(l), s.channels, zarr::dtype_size(s.type));
    info.levels.push_back({dims_of(l), l.spacing});
  }
  // Colours and windows in channel order, up to the first channel that gives none.
  for (const auto& c : s.channel_info) {
    if (!c.has_color || info.channel_colors.size() >= static_cast<std::size_t>(s.channels)) break;
    info.channel_colors.push_back(c.color);
  }
  for (const auto& c : s.channel_info) {
    if (!c.has_window || info.channel_windows.size() >= static_cast<std::size_t>(s.channels)) break;
    info.channel_windows.push_back(c.window);
  }
  info.notes.insert(info.notes.end(), s.notes.begin(), s.notes.end());
  if (s.levels.size() > 1)
    info.notes.push_back("OME-Zarr " + (s.ngff_version.empty() ? "" : s.ngff_version + " ") +
                         "pyramid of " + std::to_string(s.levels.size()) + " levels");
  return info;
}

Field read_zarr_field(const zarr::Store& store, int level, int channel, int time,
                      const zarr::Region& box, const LoadOptions& options) {
  const auto& s = store.info();
  if (level < 0 || level >= static_cast<int>(s.levels.size()))
    throw field_error("volume.level", "level " + std::to_string(level) + " does not exist: " +
                                          s.path + " has " + std::to_string(s.levels.size()));
  const auto type = stored_type(s.type);
  const Dims dims{box.size()[0], box.size()[1], box.size()[2]};
  volume::check_budget(s.path, volume::checked_bytes(s.path, dims, 1, volume::file_type_size(type)),
                       options);
  Field f = make_field(dims, s.levels[static_cast<std::size_t>(level)].spacing,
                       volume::storage_type(type));
  store.read_region(level, channel, time, box, f.bytes);
  finish_field(f);
  return f;
}

namespace volume {

zarr::DType zarr_type(FileType t) {
  for (const auto& [file, store] : kTypes)
    if (file == t) return store;
  return zarr::DType::uint8;
}

bool is_zarr_store(const std::string& path) { return zarr::is_store(path); }

VolumeInfo probe_zarr(const std::string& path) { return describe_store(zarr::Store::open(path)); }

namespace {

// Every level's dims with the spacing that stretches it over level 0's box (Volume::levels).
std::vector<LevelInfo> stretched_levels(const VolumeInfo& all) {
  std::vector<LevelInfo> out;
  for (int i = 0; i < static_cast<int>(all.levels.size()); ++i) {
    const VolumeInfo l = all.at_level(i);
    out.push_back({l.dims, l.spacing});
  }
  return out;
}

// The samples of `box` of `level` as a volume whose voxel spacing is the level's stretched one.
Volume load_box(const std::string& path, const zarr::Store& store, const VolumeInfo& all,
                int level, const zarr::Region& box, const LoadOptions& options,
                std::vector<std::string> notes) {
  VolumeInfo info = all.at_level(level);
  info.dims = {box.size()[0], box.size()[1], box.size()[2]};
  info.notes.insert(info.notes.end(), notes.begin(), notes.end());
  const auto type = stored_type(store.info().type);
  auto fields = allocate_channels(path, info, type, options);
  for (int c = 0; c < info.channels; ++c)
    store.read_region(level, c, options.time, box, fields[static_cast<std::size_t>(c)].bytes);
  Volume v = finish_volume(path, std::move(fields), type, std::move(info), options);
  v.level = level;
  v.levels = stretched_levels(all);
  return v;
}

}  // namespace

Volume load_zarr(const std::string& path, const LoadOptions& options) {
  const auto store = zarr::Store::open(path);
  const VolumeInfo all = describe_store(store);
  const int level = all.level_for(options.memory_budget);
  const auto& l = store.info().levels[static_cast<std::size_t>(level)];
  std::vector<std::string> notes;
  if (level > 0) {
    notes.push_back(
        "level " + std::to_string(level) + " of " + std::to_string(all.levels.size()) +
        " loaded (" + std::to_string(l.dims[0]) + "x" + std::to_string(l.dims[1]) + "x" +
        std::to_string(l.dims[2]) + "): level 0 needs " + std::to_string(all.load_bytes()) +
        " bytes, more than the memory budget of " + std::to_string(options.memory_budget) +
        "; its voxels span level 0's box");
  }
  return load_box(path, store, all, level, zarr::full_region(l), options, std::move(notes));
}

Volume load_zarr_region(const std::string& path, const LevelRegion& region,
                        const LoadOptions& options) {
  const auto store = zarr::Store::open(path);
  const VolumeInfo all = describe_store(store);
  if (region.level < 0 || region.level >= static_cast<int>(all.levels.size()))
    throw field_error("volume.level", "level " + std::to_string(region.level) +
                                          " does not exist: the store has " +
                                          std::to_string(all.levels.size()));
  const auto& l = all.levels[static_cast<std::size_t>(region.level)];
  for (std::size_t a = 0; a < 3; ++a)
    if (region.lo[a] < 0 || region.hi[a] > l.dims[a] || region.lo[a] >= region.hi[a])
      throw field_error("volume.region", "the region leaves level " +
                                             std::to_string(region.level) + "'s voxels");
  return load_box(path, store, all, region.level,
                  {{region.lo[0], region.lo[1], region.lo[2]}, {region.hi[0], region.hi[1], region.hi[2]}},
                  options, {});
}

}  // namespace volume

}  // namespace ivie
