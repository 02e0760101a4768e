// The display colours files give their channels: ImageJ's LUTs (the IJMetadata TIFF tags) and
// OME-XML's Channel Color. Pure parsers over the bytes the loaders read. Depends on: nothing.
#pragma once
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace ivie::volume {

// The colour at the top of each LUT (entry 255, or entry 0 for an inverted LUT whose top is
// black) in ImageJ's IJMetadata blob (tag 50839) with its block sizes (tag 50838); empty when the
// blob has no LUTs or is malformed.
std::vector<std::array<double, 3>> imagej_lut_colors(std::span<const std::uint8_t> blob,
                                                     std::span<const std::uint32_t> counts);

// OME's Channel Color: a signed 32-bit RGBA integer as text ("-16776961" = 0xFF0000FF is red);
// nothing for text that is not one.
std::optional<std::array<double, 3>> ome_color(const std::string& text);

}  // namespace ivie::volume
