// A tiny embedded 5x7 bitmap font (digits, lower-case letters, '.', '-', 'µ') for labels burned
// into frames. Depends on: renderer/core (Image).
#pragma once
#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include "renderer/core/image.h"

namespace ivie::overlay {

constexpr int kGlyphWidth = 5, kGlyphHeight = 7;
constexpr int kGlyphAdvance = kGlyphWidth + 1;  // one empty column between letters

// The 7 rows of a code point's glyph, top first, bit 4 = leftmost column. A code point without
// a glyph gets a hollow box, so a missing letter shows instead of vanishing.
const std::array<std::uint8_t, kGlyphHeight>& glyph(char32_t c);

// The code points of UTF-8 text (malformed bytes become U+FFFD).
std::u32string decode_utf8(std::string_view text);

// Width and height in pixels of `text` drawn at `scale` (each font pixel a scale x scale block).
int text_width(std::string_view text, int scale);
inline int text_height(int scale) { return kGlyphHeight * scale; }

// Draws `text` with its top-left corner at (x, y), in `rgb` over a one-pixel (times scale) dark
// outline so it reads on any background; clipped to the image.
void draw_text(Image& image, int x, int y, std::string_view text, std::array<std::uint8_t, 3> rgb,
               int scale);

}  // namespace ivie::overlay
