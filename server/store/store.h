// The volume store: resolves names inside the data root (never outside it), loads each file
// once whatever the spelling of its name (keyed by canonical path), shares it between sessions
// (reference-counted by shared_ptr) and keeps the resident volumes within a memory budget,
// unloading unused ones least recently used first. Loads of different files run side by side;
// requests for a file being loaded wait for that one load. Volumes of one folder (the uploads)
// may be made to read no other file.
// Depends on: renderer/volume (loaders, VolumeInfo), renderer/core (errors).
#pragma once
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <future>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "renderer/core/errors.h"
#include "renderer/volume/load.h"
#include "renderer/volume/volume.h"

namespace ivie::store {

// How volumes are read: the volume module's loaders in the server, stand-ins in tests.
// `load` is given the bytes it may use at most and the time point to read.
struct VolumeSource {
  std::function<Volume(const std::filesystem::path&, std::size_t budget, int time)> load;
  std::function<VolumeInfo(const std::filesystem::path&)> probe;
  std::function<Volume()> demo;
  // One region of one level of a pyramid (load_volume_region); empty: the source has none.
  std::function<Volume(const std::filesystem::path&, const LevelRegion&, int time,
                       std::size_t budget)>
      region;
};

// The volume module's loaders (load_volume, probe_volume, make_demo_volume).
VolumeSource default_source();

// A copy of `v` whose channels have the voxel spacing `spacing` (fresh field ids: filter results
// and frames of the file's spacing do not apply to it).
Volume respaced(const Volume& v, const Spacing& spacing);

class VolumeStore {
 public:
  // `data_root` empty: only "demo" exists. `memory_budget` bytes bounds resident volumes.
  // `one_file_folder` (a folder below the root: the uploads): its volumes read no file but their
  // own, so a detached header there is refused (403) and not listed.
  VolumeStore(std::filesystem::path data_root, std::size_t memory_budget, VolumeSource source,
              std::string one_file_folder = "");

  // The file (or OME-Zarr store folder) a name stands for, inside the data root. Throws
  // UserError (field "volume.path")
  // for absolute names, names that leave the root (.., symlinks) and missing files.
  std::filesystem::path resolve(const std::string& name) const;
  // The volume at time point `time` (each time point is a volume of its own), loaded if needed;
  // it stays resident while the returned pointer (or a copy) lives. Throws UserError
  // "over_memory_budget" when it cannot fit even after unloading unused volumes, and one on
  // "volume.time" for a time point the file does not hold.
  std::shared_ptr<const Volume> acquire(const std::string& name, int time = 0);
  // The same volume with its voxel spacing replaced (scene volume.spacing) when `spacing` is
  // given and differs from the file's: a copy of its samples (fields own their samples), made
  // once and shared by every scene that asks for the same spacing, counted against the budget
  // and unloaded like any volume.
  std::shared_ptr<const Volume> acquire(const std::string& name, int time,
                                        const std::optional<Spacing>& spacing);
  // One region of one level of a pyramid's time point (what a view of a volume too big to hold
  // whole needs), loaded if needed, cached like a volume (LRU under the same budget, unloaded
  // when unused) and shared by every view that needs the same region. Throws UserError
  // "over_memory_budget" when it does not fit beside the volumes in use, and as acquire() for
  // a file without levels.
  std::shared_ptr<const Volume> acquire_region(const std::string& name, int time,
                                               const LevelRegion& region);
  // Forgets the file `name` stands for (every time point; its file may be gone already): the next
  // acquire reads the file again or finds it missing. A volume that sessions still hold stays
  // theirs, and counted against the budget, until the last of them lets it go.
  void forget(const std::string& name);
  // "demo" and every readable volume in the data root (subfolders included; an OME-Zarr store
  // is one volume, its folder's name), sorted by name.
  std::vector<VolumeInfo> list();

  std::size_t resident_bytes() const;
  // Bytes reserved for loads in progress (their samples fill in as they are read or inflated).
  std::size_t loading_bytes() const;
  std::size_t resident_count() const;
  std::size_t memory_budget() const { return budget_; }

 private:
  struct Entry {
    std::shared_ptr<const Volume> volume;
    std::size_t bytes = 0;
  };
  using Loading = std::shared_future<std::shared_ptr<const Volume>>;
  // Gives `bytes` of reserved_ back when it goes, however the load it was made for ends.
  struct Reservation {
    VolumeStore& store;
    std::size_t bytes;
    ~Reservation();
  };
  // The entry `key`, else the volume `make()` returns (made outside mutex_, `bytes` reserved for it
  // meanwhile) entered under `key`: a copy or a region of a loaded volume. Throws `refusal()`
  // when `bytes` do not fit beside the volumes in use.
  std::shared_ptr<const Volume> copy_of(const std::string& key, std::size_t bytes,
                                        const std::function<std::shared_ptr<Volume>()>& make,
                                        const std::function<UserError()>& refusal);
  // Unloads unused volumes, least recently used first, until `need` more bytes fit beside the
  // resident and reserved ones. Call with mutex_ held.
  bool make_room(std::size_t need);
  // Probes, reserves room for and loads a volume (`path` empty: the demo), without mutex_.
  std::shared_ptr<const Volume> load(const std::string& key, const std::string& name,
                                     const std::filesystem::path& path, int time);
  void touch(const std::string& key);
  // The entries_ key of a name's time point: canonical path (or "demo"), " @t<time>" after it
  // for later time points.
  std::string key_of(const std::string& name, int time) const;
  // Refuses (403) the volume `name` at `path` when its header reads samples from a file outside
  // the root, or from any other file for a volume in the one-file folder.
  void check_data_files(const std::filesystem::path& path, const VolumeInfo& info,
                        const std::string& name) const;

  std::filesystem::path root_;  // weakly canonical; empty when there is no data root
  std::size_t budget_;
  VolumeSource source_;
  std::string one_file_;      // relative to root_; empty: none
  mutable std::mutex mutex_;  // guards everything below
  // By canonical path ("demo" for the demo), with " @t<time>" after it for later time points and
  // " @s<sx> <sy> <sz>" after that for a copy with another spacing, " @L<level> <lo> <hi>" for
  // a region of a level.
  std::map<std::string, Entry> entries_;
  std::map<std::string, Loading> loading_;  // loads in progress, by the same keys
  std::list<std::string> lru_;              // front = most recently used
  std::uint64_t forgotten_ = 0;             // numbers the keys of forgotten volumes still in use
  std::size_t resident_ = 0;
  std::size_t reserved_ = 0;  // bytes promised to loads in progress
};

}  // namespace ivie::store
