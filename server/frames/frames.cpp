// Frame cache and ETags. Depends on: nothing.
#include "server/frames/frames.h"

#include <cstdio>

namespace ivie::frames {

std::string etag_for(const std::string& key) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : key) h = (h ^ c) * 1099511628211ull;
  char buf[24];
  std::snprintf(buf, sizeof buf, "\"%016llx\"", static_cast<unsigned long long>(h));
  return buf;
}

std::size_t footprint(const Frame& f, const std::string& key) {
  return sizeof(Frame) + f.bytes.capacity() + f.content_type.capacity() + f.etag.capacity() +
         f.method.capacity() + 2 * key.size();  // the key is in the map and in the LRU list
}

std::shared_ptr<const Frame> FrameCache::find(const std::string& key) {
  const std::lock_guard lock(mutex_);
  auto it = entries_.find(key);
  if (it == entries_.end()) {
    ++misses_;
    return nullptr;
  }
  ++hits_;
  lru_.splice(lru_.begin(), lru_, it->second.lru);
  return it->second.frame;
}

void FrameCache::insert(const std::string& key, std::shared_ptr<const Frame> frame) {
  const std::size_t size = footprint(*frame, key);
  if (size > max_bytes_) return;
  const std::lock_guard lock(mutex_);
  if (auto it = entries_.find(key); it != entries_.end()) {
    bytes_ -= footprint(*it->second.frame, it->first);
    lru_.erase(it->second.lru);
    entries_.erase(it);
  }
  while (bytes_ + size > max_bytes_ && !lru_.empty()) {
    auto victim = entries_.find(lru_.back());
    bytes_ -= footprint(*victim->second.frame, victim->first);
    entries_.erase(victim);
    lru_.pop_back();
  }
  lru_.push_front(key);
  entries_[key] = Entry{std::move(frame), lru_.begin()};
  bytes_ += size;
}

std::size_t FrameCache::bytes() const {
  const std::lock_guard lock(mutex_);
  return bytes_;
}

std::size_t FrameCache::count() const {
  const std::lock_guard lock(mutex_);
  return entries_.size();
}

std::uint64_t FrameCache::hits() const {
  const std::lock_guard lock(mutex_);
  return hits_;
}

std::uint64_t FrameCache::misses() const {
  const std::lock_guard lock(mutex_);
  return misses_;
}

}  // namespace ivie::frames
