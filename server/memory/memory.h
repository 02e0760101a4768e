// What the server process holds as the system and the C allocator see it, beside what its parts
// account for, and the hook that gives freed memory back to the system.
// Depends on: glibc (mallinfo2, malloc_trim), renderer/filters (the recycling pool).
#pragma once
#include <cstddef>

// AddressSanitizer and ThreadSanitizer bring their own malloc: glibc's arenas then hold nothing,
// and walking them from several threads at once crashes (CI's TSan stage: mallinfo2 read address
// 8). The allocator's figures are then zero and malloc_trim is not called.
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
#define IVIE_SANITIZER_MALLOC 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
#define IVIE_SANITIZER_MALLOC 1
#endif
#endif
#ifndef IVIE_SANITIZER_MALLOC
#define IVIE_SANITIZER_MALLOC 0
#endif

namespace ivie::memory {

inline constexpr bool kSanitizerMalloc = IVIE_SANITIZER_MALLOC;

struct ProcessMemory {
  std::size_t resident = 0;  // the resident set (/proc/self/statm)
  std::size_t heap = 0;      // malloc's arenas: bytes taken from the system for them
  std::size_t mapped = 0;    // malloc's large blocks, each in a mapping of its own
  std::size_t in_use = 0;    // allocated and not yet freed (arenas and large blocks)
  std::size_t free = 0;      // freed, kept in the arenas for reuse (malloc_trim returns its pages)
};

// The figures now (a walk over malloc's arenas: cheap, but takes their locks; the allocator's
// figures are zero under a sanitizer's malloc).
ProcessMemory process_memory();

// Gives memory back to the system: the filters' idle buffers when `idle` (no session is open, so
// none will be reused soon), then malloc's free pages. Answers the resident bytes it gave back.
std::size_t give_back(bool idle);

}  // namespace ivie::memory
