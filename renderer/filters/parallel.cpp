// Slab-parallel loops over std::thread. Depends on: the C++ standard library, Linux affinity.
#include "renderer/filters/parallel.h"

#include <sched.h>

#include <algorithm>
#include <exception>
#include <thread>
#include <vector>

namespace ivie::filters {

int worker_count() {
  // hardware_concurrency() reports the host's cores; a container limited by affinity has fewer.
  static const int n = [] {
    cpu_set_t set;
    CPU_ZERO(&set);
    if (sched_getaffinity(0, sizeof(set), &set) == 0) return std::max(1, CPU_COUNT(&set));
    return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
  }();
  return n;
}

namespace {
thread_local bool serial = false;
}  // namespace

SerialScope::SerialScope() : previous_(serial) { serial = true; }
SerialScope::~SerialScope() { serial = previous_; }

void parallel_for(std::int64_t lo, std::int64_t hi, const std::function<void(std::int64_t, std::int64_t)>& body) {
  const std::int64_t n = hi - lo;
  if (n <= 0) return;
  const std::int64_t workers = serial ? 1 : std::min<std::int64_t>(worker_count(), n);
  if (workers <= 1) {
    body(lo, hi);
    return;
  }
  std::vector<std::exception_ptr> errors(static_cast<std::size_t>(workers));
  std::vector<std::thread> threads;
  for (std::int64_t w = 1; w < workers; ++w) {
    threads.emplace_back([&, w] {
      try {
        body(lo + n * w / workers, lo + n * (w + 1) / workers);
      } catch (...) {
        errors[static_cast<std::size_t>(w)] = std::current_exception();
      }
    });
  }
  try {
    body(lo, lo + n / workers);
  } catch (...) {
    errors[0] = std::current_exception();
  }
  for (auto& t : threads) t.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

}  // namespace ivie::filters
