// ImageJ LUT and OME Channel Color parsing. Depends on: renderer/core/text.h (numbers).
#include "renderer/volume/channel_colors.h"

#include <cmath>

#include "renderer/core/text.h"

namespace ivie::volume {

std::vector<std::array<double, 3>> imagej_lut_colors(std::span<const std::uint8_t> blob,
                                                     std::span<const std::uint32_t> counts) {
  constexpr std::uint32_t kLut = 768;  // 256 red, 256 green, 256 blue
  if (counts.empty() || counts[0] < 4 || counts[0] > blob.size() || (counts[0] - 4) % 8 != 0)
    return {};
  // "IJIJ": the header's integers are big-endian; "JIJI": little-endian.
  const bool big = blob[0] == 'I' && blob[1] == 'J' && blob[2] == 'I' && blob[3] == 'J';
  const bool little = blob[0] == 'J' && blob[1] == 'I' && blob[2] == 'J' && blob[3] == 'I';
  if (!big && !little) return {};
  auto u32 = [&](std::size_t at) {
    std::uint32_t v = 0;
    for (std::size_t k = 0; k < 4; ++k)
      v |= std::uint32_t{blob[at + (big ? k : 3 - k)]} << (8 * (3 - k));
    return v;
  };
  std::vector<std::array<double, 3>> colors;
  std::size_t block = 1;           // index into counts of the next data block
  std::size_t offset = counts[0];  // its first byte in the blob
  for (std::size_t h = 4; h + 8 <= counts[0]; h += 8) {
    const std::uint32_t type = u32(h), n = u32(h + 4);
    const bool luts = type == 0x6C757473;  // "luts"
    for (std::uint32_t i = 0; i < n; ++i, ++block) {
      if (block >= counts.size() || offset + counts[block] > blob.size()) return {};
      if (luts && counts[block] == kLut) {
        auto at = [&](int entry) {
          return std::array<double, 3>{
              blob[offset + static_cast<std::size_t>(entry)] / 255.0,
              blob[offset + 256 + static_cast<std::size_t>(entry)] / 255.0,
              blob[offset + 512 + static_cast<std::size_t>(entry)] / 255.0};
        };
        const auto top = at(255);
        colors.push_back(top[0] + top[1] + top[2] > 0 ? top : at(0));
      }
      offset += counts[block];
    }
  }
  return colors;
}

std::optional<std::array<double, 3>> ome_color(const std::string& text) {
  const auto v = parse_number(text);
  if (!v || *v != std::floor(*v) || *v < -2147483648.0 || *v > 4294967295.0) return std::nullopt;
  const auto rgba = static_cast<std::uint32_t>(static_cast<std::int64_t>(*v));
  return std::array<double, 3>{(rgba >> 24 & 0xFF) / 255.0, (rgba >> 16 & 0xFF) / 255.0,
                               (rgba >> 8 & 0xFF) / 255.0};
}

}  // namespace ivie::volume
