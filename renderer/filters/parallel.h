// The one threading helper of the filters: splits a range of slices over the CPU cores this
// process may use. Depends on: the C++ standard library (std::thread), Linux sched_getaffinity.
#pragma once
#include <cstdint>
#include <functional>

namespace ivie::filters {

// The number of cores this process may run on (its CPU affinity), at least 1.
int worker_count();

// Calls body(lo_i, hi_i) on disjoint consecutive chunks covering [lo, hi), one chunk per worker,
// in parallel; returns when all are done. Exceptions from a chunk are rethrown here.
void parallel_for(std::int64_t lo, std::int64_t hi, const std::function<void(std::int64_t, std::int64_t)>& body);

// While one lives, parallel_for on this thread runs serially: for callers that are themselves
// one of many threads (a ray caster's workers evaluating small bricks on demand).
class SerialScope {
 public:
  SerialScope();
  ~SerialScope();
  SerialScope(const SerialScope&) = delete;
  SerialScope& operator=(const SerialScope&) = delete;

 private:
  bool previous_;
};

}  // namespace ivie::filters
