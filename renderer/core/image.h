// An 8-bit RGBA image, row 0 at the top: what every renderer returns and every encoder takes.
// Depends on: nothing.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

namespace ivie {

struct Image {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgba;  // width*height*4 bytes, row 0 = top row, alpha = 255

  Image() = default;
  Image(int w, int h) : width(w), height(h), rgba(static_cast<std::size_t>(w) * h * 4, 0) {}
  std::uint8_t* pixel(int x, int y) {
    return rgba.data() + (static_cast<std::size_t>(y) * width + x) * 4;
  }
  const std::uint8_t* pixel(int x, int y) const {
    return rgba.data() + (static_cast<std::size_t>(y) * width + x) * 4;
  }
  bool operator==(const Image&) const = default;
};

// A linear RGBA image before 8-bit rounding (same layout as Image, values nominally in [0, 1]):
// what the reference renderer can return for comparisons finer than one 8-bit step.
struct ImageF {
  int width = 0;
  int height = 0;
  std::vector<float> rgba;  // width*height*4 values, row 0 = top row

  ImageF() = default;
  ImageF(int w, int h) : width(w), height(h), rgba(static_cast<std::size_t>(w) * h * 4, 0.0f) {}
  float* pixel(int x, int y) { return rgba.data() + (static_cast<std::size_t>(y) * width + x) * 4; }
  const float* pixel(int x, int y) const {
    return rgba.data() + (static_cast<std::size_t>(y) * width + x) * 4;
  }
};

// The 8-bit value of a linear one: round(clamp(x, 0, 1) * 255), NaN -> 0.
inline std::uint8_t to_byte(double x) {
  if (!(x > 0.0)) return 0;
  return static_cast<std::uint8_t>(std::lround(std::min(x, 1.0) * 255.0));
}

// The 8-bit image of a linear one, channel by channel with to_byte().
inline Image to_image8(const ImageF& f) {
  Image out(f.width, f.height);
  std::transform(f.rgba.begin(), f.rgba.end(), out.rgba.begin(), [](float v) { return to_byte(v); });
  return out;
}

}  // namespace ivie
