// The recycling pool: a mutex-guarded free list of byte vectors, capped so idle buffers never
// hold more than its capacity. Depends on: renderer/filters (parallel), renderer/volume.
#include "renderer/filters/scratch.h"

#include <algorithm>
#include <mutex>

#include "renderer/filters/parallel.h"

namespace ivie::filters {

namespace {

struct Pool {
  std::mutex mutex;
  std::vector<std::vector<std::byte>> free;
  std::size_t bytes = 0;
  std::size_t capacity = std::size_t{512} << 20;

  // Frees idle buffers, the largest first, until they hold at most `keep` bytes. The caller
  // holds the mutex; the buffers are freed after it lets go.
  std::vector<std::vector<std::byte>> shed(std::size_t keep) {
    std::sort(free.begin(), free.end(),
              [](const auto& a, const auto& b) { return a.capacity() < b.capacity(); });
    std::vector<std::vector<std::byte>> gone;
    while (bytes > keep) {
      bytes -= free.back().capacity();
      gone.push_back(std::move(free.back()));
      free.pop_back();
    }
    return gone;
  }
};

Pool& pool() {
  static Pool p;
  return p;
}

}  // namespace

std::vector<std::byte> take_bytes(std::size_t bytes) {
  Pool& p = pool();
  {
    const std::lock_guard lock(p.mutex);
    // The smallest free buffer that holds `bytes`, unless it would waste more than half.
    auto best = p.free.end();
    for (auto it = p.free.begin(); it != p.free.end(); ++it)
      if (it->capacity() >= bytes && it->capacity() <= 2 * bytes + 4096 &&
          (best == p.free.end() || it->capacity() < best->capacity()))
        best = it;
    if (best != p.free.end()) {
      std::vector<std::byte> v = std::move(*best);
      p.free.erase(best);
      p.bytes -= v.capacity();
      v.resize(bytes);  // only bytes beyond the old size are zeroed
      return v;
    }
  }
  return std::vector<std::byte>(bytes);
}

void recycle_bytes(std::vector<std::byte>&& bytes) {
  if (bytes.capacity() == 0) return;
  Pool& p = pool();
  const std::lock_guard lock(p.mutex);
  if (p.bytes + bytes.capacity() > p.capacity) return;  // the caller's vector frees it
  p.bytes += bytes.capacity();
  p.free.push_back(std::move(bytes));
}

std::size_t pooled_bytes() {
  Pool& p = pool();
  const std::lock_guard lock(p.mutex);
  return p.bytes;
}

void set_pool_capacity(std::size_t bytes) {
  Pool& p = pool();
  std::vector<std::vector<std::byte>> gone;  // declared first: freed once the lock is let go
  const std::lock_guard lock(p.mutex);
  p.capacity = bytes;
  gone = p.shed(bytes);
}

std::size_t pool_capacity() {
  Pool& p = pool();
  const std::lock_guard lock(p.mutex);
  return p.capacity;
}

std::size_t release_pooled() {
  Pool& p = pool();
  std::vector<std::vector<std::byte>> gone;  // declared first: freed once the lock is let go
  const std::lock_guard lock(p.mutex);
  const std::size_t freed = p.bytes;
  gone = p.shed(0);
  return freed;
}

Field make_float_field(const Dims& dims, const Spacing& spacing) {
  Field f;
  f.dims = dims;
  f.spacing = spacing;
  f.type = SampleType::float32;
  f.bytes = take_bytes(static_cast<std::size_t>(f.voxel_count()) * sizeof(float));
  f.id = next_field_id();
  return f;
}

std::shared_ptr<const Field> share_float_field(Field&& field) {
  const auto s = field.samples<float>();
  const auto n = static_cast<std::int64_t>(s.size());
  const auto workers = static_cast<std::int64_t>(worker_count());
  std::vector<std::array<float, 2>> ranges(static_cast<std::size_t>(workers), {s.empty() ? 0.0f : s[0], s.empty() ? 0.0f : s[0]});
  parallel_for(0, workers, [&](std::int64_t w0, std::int64_t w1) {
    for (std::int64_t w = w0; w < w1; ++w) {
      float lo = ranges[static_cast<std::size_t>(w)][0], hi = lo;
      for (std::int64_t i = n * w / workers; i < n * (w + 1) / workers; ++i) {
        lo = std::min(lo, s[static_cast<std::size_t>(i)]);
        hi = std::max(hi, s[static_cast<std::size_t>(i)]);
      }
      ranges[static_cast<std::size_t>(w)] = {lo, hi};
    }
  });
  field.range = {ranges[0][0], ranges[0][1]};
  for (const auto& r : ranges) field.range = {std::min<double>(field.range[0], r[0]), std::max<double>(field.range[1], r[1])};
  field.id = next_field_id();
  return std::shared_ptr<const Field>(new Field(std::move(field)), [](const Field* f) {
    recycle_bytes(std::move(const_cast<Field*>(f)->bytes));
    delete f;
  });
}

}  // namespace ivie::filters
