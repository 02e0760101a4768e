// Resident set from /proc, the allocator's figures from mallinfo2, malloc_trim.
// Depends on: glibc, renderer/filters (scratch).
#include "server/memory/memory.h"

#include <malloc.h>
#include <unistd.h>

#include <fstream>

#include "renderer/filters/scratch.h"

namespace ivie::memory {

namespace {
std::size_t resident_bytes() {
  std::ifstream statm("/proc/self/statm");
  std::size_t pages = 0, resident = 0;
  statm >> pages >> resident;
  return resident * static_cast<std::size_t>(sysconf(_SC_PAGESIZE));
}
}  // namespace

ProcessMemory process_memory() {
  if constexpr (kSanitizerMalloc) return {resident_bytes()};
  const struct mallinfo2 m = mallinfo2();
  return {resident_bytes(), m.arena, m.hblkhd, m.uordblks + m.hblkhd, m.fordblks};
}

std::size_t give_back(bool idle) {
  const std::size_t before = resident_bytes();
  if (idle) filters::release_pooled();
  if constexpr (!kSanitizerMalloc) malloc_trim(0);
  const std::size_t after = resident_bytes();
  return before > after ? before - after : 0;
}

}  // namespace ivie::memory
