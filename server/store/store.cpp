// The volume store: name resolution inside the data root (files and OME-Zarr folders), shared
// loading, LRU unloading.
// Depends on: renderer/volume, renderer/core (errors).
#include "server/store/store.h"

#include <algorithm>
#include <cassert>
#include <cstdio>

#include "renderer/core/errors.h"
#include "renderer/volume/demo.h"

namespace ivie::store {

namespace fs = std::filesystem;

namespace {
constexpr const char* kField = "volume.path";
constexpr const char* kTimeField = "volume.time";
constexpr const char* kDemo = "demo";

// True when `p` is `root` or lies below it, compared component by component (a plain string
// prefix would let /data-evil pass for /data).
bool inside(const fs::path& root, const fs::path& p) {
  auto [r, q] = std::mismatch(root.begin(), root.end(), p.begin(), p.end());
  return r == root.end();
}

std::string mib(std::size_t bytes) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.2f MiB", static_cast<double>(bytes) / 1048576.0);
  return buf;
}

std::size_t volume_bytes(const Volume& v) {
  std::size_t n = 0;
  for (const auto& c : v.channels) n += c->bytes.size();
  return n;
}

}  // namespace

Volume respaced(const Volume& v, const Spacing& spacing) {
  Volume out = v;
  for (auto& c : out.channels) {
    Field f = *c;
    f.spacing = spacing;
    f.id = next_field_id();
    c = std::make_shared<const Field>(std::move(f));
  }
  return out;
}

VolumeStore::Reservation::~Reservation() {
  const std::lock_guard lock(store.mutex_);
  store.reserved_ -= bytes;
}

void VolumeStore::check_data_files(const fs::path& path, const VolumeInfo& info,
                                   const std::string& name) const {
  std::error_code ec;
  // Uploads: whoever may upload must not read other files through a header that names them
  // (the root's other volumes, someone else's upload).
  if (!one_file_.empty() && !info.data_files.empty() &&
      inside(fs::weakly_canonical(root_ / one_file_, ec), path))
    throw UserError("forbidden", kField,
                    std::string(kField) + ": '" + name + "' is in " + one_file_ +
                        "/, where a volume is one file, and reads its samples from another (a "
                        "detached NRRD header): upload an attached NRRD or a TIFF");
  // A detached NRRD header with "data file: ../../etc/x" or an absolute path.
  for (const std::string& f : info.data_files) {
    const fs::path p = fs::weakly_canonical(fs::absolute(f), ec);
    if (ec || !inside(root_, p))
      throw UserError("forbidden", kField,
                      std::string(kField) + ": '" + name +
                          "' reads its samples from a file outside the data root");
  }
}

VolumeSource default_source() {
  return {[](const fs::path& p, std::size_t budget, int time) {
            return load_volume(p.string(), LoadOptions{budget, time});
          },
          [](const fs::path& p) { return probe_volume(p.string()); },
          [] { return make_demo_volume(); },
          [](const fs::path& p, const LevelRegion& r, int time, std::size_t budget) {
            return load_volume_region(p.string(), r, LoadOptions{budget, time});
          }};
}

VolumeStore::VolumeStore(fs::path data_root, std::size_t memory_budget, VolumeSource source,
                         std::string one_file_folder)
    : budget_(memory_budget), source_(std::move(source)), one_file_(std::move(one_file_folder)) {
  if (!data_root.empty()) {
    std::error_code ec;
    root_ = fs::weakly_canonical(fs::absolute(data_root), ec);
    if (ec || !fs::is_directory(root_))
      throw UserError("bad_file", "--data-root",
                      "--data-root " + data_root.string() + ": not a folder");
  }
}

fs::path VolumeStore::resolve(const std::string& name) const {
  if (name.empty()) throw field_error(kField, "must not be empty");
  // A NUL would cut the name where the file system reads it: another file than the one named.
  if (name.find('\0') != std::string::npos)
    throw field_error(kField, "must not contain a NUL character");
  const fs::path rel(name);
  if (rel.is_absolute() || rel.has_root_name())
    throw UserError("forbidden", kField, std::string(kField) + ": absolute paths are not allowed");
  if (root_.empty())
    throw UserError(
        "not_found", kField,
        std::string(kField) + ": no such volume '" + name + "' (the server has no --data-root)");
  std::error_code ec;
  // weakly_canonical follows symlinks and removes "..": what is left must still be inside.
  const fs::path p = fs::weakly_canonical(root_ / rel, ec);
  if (ec || !inside(root_, p))
    throw UserError("forbidden", kField,
                    std::string(kField) + ": '" + name + "' is outside the data root");
  // A volume is a file, or a folder that is an OME-Zarr store (its chunk files are read by the
  // loader, which keeps every one inside the store).
  if (!fs::is_regular_file(p, ec) && !is_volume_folder(p.string()))
    throw UserError("not_found", kField, std::string(kField) + ": no such volume '" + name + "'");
  return p;
}

void VolumeStore::touch(const std::string& key) {
  lru_.remove(key);
  lru_.push_front(key);
}

bool VolumeStore::make_room(std::size_t need) {
  // Walk from the least recently used end; a volume is unused when the store holds the only
  // reference (nobody can take a new one without mutex_, so use_count()==1 is stable here).
  for (auto it = lru_.end(); it != lru_.begin() && resident_ + reserved_ + need > budget_;) {
    --it;
    auto e = entries_.find(*it);
    assert(e != entries_.end() && "store::make_room(): LRU names a missing entry");
    if (e->second.volume.use_count() != 1) continue;
    resident_ -= e->second.bytes;
    entries_.erase(e);
    it = lru_.erase(it);
  }
  return resident_ + reserved_ + need <= budget_;
}

std::string VolumeStore::key_of(const std::string& name, int time) const {
  const std::string base = name == kDemo ? std::string(kDemo) : resolve(name).string();
  return base + (time ? " @t" + std::to_string(time) : "");  // as acquire(name, time) keys it
}

std::shared_ptr<const Volume> VolumeStore::acquire(const std::string& name, int time,
                                                   const std::optional<Spacing>& spacing) {
  auto base = acquire(name, time);
  if (!spacing || *spacing == base->spacing()) return base;
  char suffix[96];
  std::snprintf(suffix, sizeof suffix, " @s%.17g %.17g %.17g", (*spacing)[0], (*spacing)[1],
                (*spacing)[2]);
  const std::string key = key_of(name, time) + suffix;
  const std::size_t bytes = volume_bytes(*base);
  return copy_of(key, bytes, [&] { return std::make_shared<Volume>(respaced(*base, *spacing)); }, [&] {
    return UserError("over_memory_budget", "volume.spacing",
                     "volume.spacing: '" + name + "' with another voxel size is a copy of " +
                         mib(bytes) + " that does not fit the " + mib(budget_) +
                         " memory budget beside the volumes in use");
  });
}

std::shared_ptr<const Volume> VolumeStore::copy_of(
    const std::string& key, std::size_t bytes, const std::function<std::shared_ptr<Volume>()>& make,
    const std::function<UserError()>& refusal) {
  {
    const std::lock_guard lock(mutex_);
    if (auto it = entries_.find(key); it != entries_.end()) {
      touch(key);
      return it->second.volume;
    }
    if (!make_room(bytes)) throw refusal();
    reserved_ += bytes;
  }
  const Reservation reserved{*this, bytes};
  // Made outside the lock; a request that made the same volume meanwhile wins.
  std::shared_ptr<const Volume> volume = make();
  const std::size_t got = volume_bytes(*volume);
  const std::lock_guard lock(mutex_);
  auto [it, made] = entries_.try_emplace(key, Entry{volume, got});
  if (made) resident_ += got;
  touch(key);
  return it->second.volume;
}

std::shared_ptr<const Volume> VolumeStore::acquire_region(const std::string& name, int time,
                                                          const LevelRegion& region) {
  const auto base = acquire(name, time);
  if (!source_.region || base->level_count() == 1)
    throw field_error("volume.level", std::string(kField) + ": '" + name +
                                          "' has no levels to read regions of");
  const std::string key = key_of(name, time) + " @L" + to_string(region);
  const std::size_t bytes = static_cast<std::size_t>(region.voxels()) *
                            static_cast<std::size_t>(base->channel_count()) *
                            sample_size(base->type());
  return copy_of(
      key, bytes,
      [&] {
        auto volume = std::make_shared<Volume>(source_.region(resolve(name), region, time, budget_));
        volume->name = name;
        return volume;
      },
      [&] {
        return UserError("over_memory_budget", "volume.level",
                         "volume.level: a region of level " + std::to_string(region.level) +
                             " of '" + name + "' needs " + mib(bytes) + ", which does not fit the " +
                             mib(budget_) + " memory budget beside the volumes in use");
      });
}

std::shared_ptr<const Volume> VolumeStore::acquire(const std::string& name, int time) {
  const bool demo = name == kDemo;
  if (demo && time != 0)
    throw field_error(
        kTimeField, "time point " + std::to_string(time) + " does not exist: the demo holds 1 (0)");
  const fs::path path = demo ? fs::path() : resolve(name);
  const std::string key =
      (demo ? std::string(kDemo) : path.string()) + (time ? " @t" + std::to_string(time) : "");
  std::promise<std::shared_ptr<const Volume>> promise;
  Loading wait;
  {
    const std::lock_guard lock(mutex_);
    if (auto it = entries_.find(key); it != entries_.end()) {
      touch(key);
      return it->second.volume;
    }
    if (auto it = loading_.find(key); it != loading_.end()) {
      wait = it->second;
    } else {
      loading_.emplace(key, promise.get_future().share());
    }
  }
  if (wait.valid()) return wait.get();  // another request is loading this file: its result
  try {
    auto volume = load(key, name, path, time);
    promise.set_value(volume);
    const std::lock_guard lock(mutex_);
    loading_.erase(key);
    return volume;
  } catch (const UserError& e) {
    // The loaders name the file by its absolute path: name the field, and not the server's folders.
    std::string message = e.what();
    for (auto at = message.find(path.string()); !path.empty() && at != std::string::npos;
         at = message.find(path.string()))
      message.replace(at, path.string().size(), "'" + name + "'");
    // Other files (a detached header's data file) by their path from the data root.
    const std::string root = root_.string() + "/";
    for (auto at = message.find(root); !root_.empty() && at != std::string::npos;
         at = message.find(root, at))
      message.erase(at, root.size());
    // A time point the file does not hold stays an error of volume.time.
    const bool of_time = e.field() == kTimeField;
    const UserError named(
        e.code(), of_time ? kTimeField : kField,
        e.field() == kField || of_time ? message : std::string(kField) + ": " + message);
    promise.set_exception(std::make_exception_ptr(named));
    const std::lock_guard lock(mutex_);
    loading_.erase(key);
    throw named;
  } catch (...) {
    promise.set_exception(std::current_exception());
    const std::lock_guard lock(mutex_);
    loading_.erase(key);
    throw;
  }
}

std::shared_ptr<const Volume> VolumeStore::load(const std::string& key, const std::string& name,
                                                const fs::path& path, int time) {
  const bool demo = path.empty();
  std::size_t need = 0, allow = budget_;
  if (!demo) {
    const VolumeInfo info = source_.probe(path);
    check_data_files(path, info, name);
    // A signed file's conversion needs more than it keeps; a pyramid loads the finest level that
    // fits the whole budget (load_volume() picks the same level under `need`).
    need = info.load_bytes(budget_);
    const std::lock_guard lock(mutex_);
    if (!make_room(need))
      throw UserError("over_memory_budget", kField,
                      std::string(kField) + ": '" + name + "' needs " + mib(need) + " but only " +
                          mib(budget_ - std::min(budget_, resident_ + reserved_)) + " of the " +
                          mib(budget_) +
                          " memory budget can be freed (volumes in use stay loaded)");
    reserved_ += need;
    allow = need;
  }
  const Reservation reserved{*this, need};
  auto volume = std::make_shared<Volume>(demo ? source_.demo() : source_.load(path, allow, time));
  volume->name = name;
  for (int c = 0; c < volume->channel_count(); ++c)
    if (const auto& n = volume->channel(c).nonfinite; n.total() > 0)
      volume->notes.push_back("channel " + std::to_string(c) + ": " + std::to_string(n.nan) +
                              " NaN voxels (transparent), " + std::to_string(n.pos_inf) +
                              " +Inf and " + std::to_string(n.neg_inf) +
                              " -Inf (clamped to the finite range)");
  const std::size_t bytes = volume_bytes(*volume);
  const std::lock_guard lock(mutex_);
  // The probe's size is a promise; a loader that returns more still counts what it returned,
  // and is refused if that does not fit.
  if (bytes > need && !make_room(bytes - need))
    throw UserError("over_memory_budget", kField,
                    std::string(kField) + ": '" + name + "' holds " + mib(bytes) +
                        ", more than its header said, and that does not fit the memory budget");
  entries_[key] = Entry{volume, bytes};
  resident_ += bytes;
  touch(key);
  return volume;
}

void VolumeStore::forget(const std::string& name) {
  if (root_.empty() || name.empty() || name == kDemo || name.find('\0') != std::string::npos ||
      fs::path(name).is_absolute())
    return;
  std::error_code ec;
  // The key acquire() used: the file need not exist any more for the path to be the same.
  const fs::path p = fs::weakly_canonical(root_ / fs::path(name), ec);
  if (ec || !inside(root_, p)) return;
  const std::string path = p.string();
  const std::lock_guard lock(mutex_);
  for (auto it = entries_.begin(); it != entries_.end();) {
    const std::string key = it->first;
    if (key != path && key.rfind(path + " @t", 0) != 0 && key.rfind(path + " @s", 0) != 0 &&
        key.rfind(path + " @L", 0) != 0) {
      ++it;
      continue;
    }
    lru_.remove(key);
    if (it->second.volume.use_count() == 1) {
      resident_ -= it->second.bytes;
    } else {
      // In use: kept under a key no name resolves to (a path holds no NUL), so make_room()
      // unloads it once its sessions have ended.
      const std::string kept =
          std::string(1, '\0') + "forgotten " + std::to_string(forgotten_++) + " " + key;
      entries_.emplace(kept, std::move(it->second));
      lru_.push_back(kept);  // the least recently used end: the first to go
    }
    it = entries_.erase(it);
  }
}

std::vector<VolumeInfo> VolumeStore::list() {
  std::vector<VolumeInfo> out;
  // The demo is always present: listing it makes it once.
  VolumeInfo demo = describe_volume(*acquire(kDemo), "demo");
  demo.name = kDemo;
  out.push_back(std::move(demo));
  if (root_.empty()) return out;
  std::error_code ec;
  for (auto it = fs::recursive_directory_iterator(
           root_, fs::directory_options::skip_permission_denied, ec);
       !ec && it != fs::recursive_directory_iterator(); it.increment(ec)) {
    const bool folder = it->is_directory(ec);
    // An OME-Zarr store is one volume: listed as its folder, its chunk files never walked (a
    // big store holds millions). A folder named *.zarr that is no store is not walked either.
    const bool store = folder && is_volume_folder(it->path().string());
    if (folder && (store || it->path().extension() == ".zarr")) it.disable_recursion_pending();
    if (!store && !it->is_regular_file(ec)) continue;
    // Lexical: fs::relative would follow a symlink and list it under its target's name.
    const std::string name = it->path().lexically_relative(root_).generic_string();
    try {
      const fs::path path = resolve(name);
      VolumeInfo info = source_.probe(path);
      check_data_files(path, info, name);
      info.name = name;
      out.push_back(std::move(info));
    } catch (const UserError&) {
      // Not a volume (a README, a checksum list) or outside the root: not listed.
    }
  }
  std::sort(out.begin() + 1, out.end(),
            [](const auto& a, const auto& b) { return a.name < b.name; });
  return out;
}

std::size_t VolumeStore::resident_bytes() const {
  const std::lock_guard lock(mutex_);
  return resident_;
}

std::size_t VolumeStore::loading_bytes() const {
  const std::lock_guard lock(mutex_);
  return reserved_;
}

std::size_t VolumeStore::resident_count() const {
  const std::lock_guard lock(mutex_);
  return entries_.size();
}

}  // namespace ivie::store
