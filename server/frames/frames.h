// Encoded frames and the bounded LRU cache that serves an unchanged (scene, quality) without
// rendering it again; cache keys double as ETags. Depends on: nothing.
#pragma once
#include <cstddef>
#include <cstdint>
#include <list>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace ivie::frames {

// One encoded frame and how it was made (the X-Ivie-* headers).
struct Frame {
  std::vector<std::uint8_t> bytes;  // JPEG or PNG file
  std::string content_type;         // "image/jpeg" or "image/png"
  std::string etag;                 // quoted, from the cache key
  std::string method;
  bool motion = false;
  int width = 0, height = 0;  // encoded size (the requested size)
  int slices = 0;             // what the renderer drew
  double scale = 1;           // render resolution / requested resolution
  double render_ms = 0, readback_ms = 0, encode_ms = 0, chain_ms = 0;
  bool partial = false;  // a motion frame of a chain output evaluated on its drawn slices only
  // A still's PSNR against the reference as target::estimate judged it (X-Ivie-Estimated-Db);
  // motion frames have none.
  std::optional<double> estimated_db;
  // The pyramid level drawn (X-Ivie-Level, 0 the finest): volumes with several levels only.
  std::optional<int> level;
};

// What a cached frame holds in memory under `key`: its buffers' capacity, not just their size
// (what FrameCache counts against its bound).
std::size_t footprint(const Frame& f, const std::string& key);

// A strong ETag for a cache key: 64-bit FNV-1a in hex, quoted.
std::string etag_for(const std::string& key);

class FrameCache {
 public:
  explicit FrameCache(std::size_t max_bytes) : max_bytes_(max_bytes) {}
  // The cached frame, or null; a hit makes it most recently used.
  std::shared_ptr<const Frame> find(const std::string& key);
  // Stores a frame, evicting least recently used ones beyond the byte bound. A frame larger than
  // the whole bound is not stored.
  void insert(const std::string& key, std::shared_ptr<const Frame> frame);
  std::size_t bytes() const;
  std::size_t count() const;
  std::uint64_t hits() const;
  std::uint64_t misses() const;

 private:
  struct Entry {
    std::shared_ptr<const Frame> frame;
    std::list<std::string>::iterator lru;
  };
  std::size_t max_bytes_;
  mutable std::mutex mutex_;
  std::map<std::string, Entry> entries_;
  std::list<std::string> lru_;  // front = most recently used
  std::size_t bytes_ = 0;
  std::uint64_t hits_ = 0, misses_ = 0;
};

}  // namespace ivie::frames
