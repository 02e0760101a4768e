// An 8-bit RGBA image, row 0 at the top: what every renderer returns and every encoder takes.
// Depends on: nothing.
#pragma once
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

}  // namespace ivie
