// Timing: what every renderer, the chain evaluator, the server and the benchmarks report frames in.
// Depends on: nothing.
#pragma once
#include <chrono>

namespace ivie {

// Milliseconds of the steady clock since `start`.
inline double ms_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
}

}  // namespace ivie
