// Shear-warp's threads: a frame's rows handed out in bands to the CPU's cores.
// Depends on: the C++ standard library alone.
#pragma once
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <functional>
#include <thread>
#include <vector>

namespace ivie::shearwarp::detail {

// Runs f(thread index) on `threads` threads (the caller's included).
template <class F>
void on_threads(int threads, F&& f) {
  std::vector<std::jthread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(f, t);
  f(0);
}

// Rows of the intermediate image per unit of work handed to a thread.
constexpr int kBandRows = 8;

// Runs band(y0, y1) over the bands of kBandRows rows of an image `height` rows high, on `threads`
// threads, and returns the sum of what they return (samples visited). Stops handing out bands
// once cancelled() (may be empty) says so: the image is then discarded.
template <class F>
std::int64_t for_each_band(int threads, int height, const std::function<bool()>& cancelled,
                           F&& band) {
  std::atomic<int> next{0};
  std::vector<std::int64_t> counts(static_cast<std::size_t>(threads), 0);
  on_threads(threads, [&](int t) {
    for (int b = next++; b * kBandRows < height; b = next++) {
      if (cancelled && cancelled()) return;  // the image is discarded
      counts[static_cast<std::size_t>(t)] +=
          band(b * kBandRows, std::min(height, (b + 1) * kBandRows));
    }
  });
  std::int64_t total = 0;
  for (auto n : counts) total += n;
  return total;
}

}  // namespace ivie::shearwarp::detail
