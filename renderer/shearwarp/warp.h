// Shear-warp's warp: the intermediate image resampled into the output image, on threads.
// Depends on: renderer/core (image, render, clock), renderer/shearwarp (factor, threads.h).
#pragma once
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <utility>
#include <vector>

#include "renderer/core/clock.h"
#include "renderer/core/image.h"
#include "renderer/core/render.h"
#include "renderer/shearwarp/factor.h"
#include "renderer/shearwarp/threads.h"

namespace ivie::shearwarp::detail {

// Output pixel (x, y) -> intermediate (xi, yi) = (n0 . q, n1 . q) / (d . q), q = (x, y, 1);
// affine when orthographic (d = (0, 0, 1)). The ray exists where d . q > 0.
struct Homography {
  glm::dvec3 n0, n1, d;
};

// The map from output pixels to the intermediate image of `v`.
Homography warp_homography(const View& v);

// The bilinear sample of the intermediate image for output pixel (x, y); false outside it (the
// background exactly, as the reference's rays that miss the box: blending with zero there would
// smear face-on edges).
bool warp_fetch(const std::vector<float>& img, int w, int h, const Homography& m, int x, int y,
                float out[4]);

// round(clamp(v, 0, 1) * 255) (to_byte() without its double and lround).
inline std::uint8_t fast_byte(float v) {
  if (!(v > 0.0f)) return 0;
  return static_cast<std::uint8_t>(std::min(v, 1.0f) * 255.0f + 0.5f);
}

// Fills `out` with pixel(h, x, y) (linear RGB, then to bytes) on `threads` threads: the warp
// shared by both paths.
template <class F>
void warp_image(const View& view, int threads, Image& out, F&& pixel) {
  const Homography h = warp_homography(view);
  std::atomic<int> next_row{0};
  on_threads(threads, [&](int) {
    for (int y = next_row++; y < out.height; y = next_row++) {
      std::uint8_t* o = out.pixel(0, y);
      for (int x = 0; x < out.width; ++x, o += 4) {
        const glm::vec3 rgb = pixel(h, x, y);
        for (int k = 0; k < 3; ++k) o[k] = fast_byte(rgb[k]);
        o[3] = 255;
      }
    }
  });
}

// Both paths' last step: a width x height result of `planes` slices filled by warp_image() with
// pixel(h, x, y); the time it took in `warp_ms`.
template <class F>
RenderResult warp_frame(const View& view, int threads, int width, int height, int planes,
                        double& warp_ms, F&& pixel) {
  const auto warp = std::chrono::steady_clock::now();
  RenderResult result;
  result.image = Image(width, height);
  result.slices = planes;
  warp_image(view, threads, result.image, std::forward<F>(pixel));
  warp_ms = ms_since(warp);
  return result;
}

}  // namespace ivie::shearwarp::detail
