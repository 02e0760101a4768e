// Reading numbers from text (flags, query parameters, file headers) the same way everywhere, and
// telling well-formed UTF-8 from other bytes.
// Depends on: nothing (header-only, so the volume loaders below core can use it).
#pragma once
#include <charconv>
#include <cmath>
#include <optional>
#include <string_view>

namespace ivie {

// The whole of `text` as a finite number (surrounding spaces, tabs and CRs allowed); nullopt for
// anything else: empty text, trailing characters, inf, nan, out of range.
inline std::optional<double> parse_number(std::string_view text) {
  const auto first = text.find_first_not_of(" \t\r");
  if (first == std::string_view::npos) return std::nullopt;
  text = text.substr(first, text.find_last_not_of(" \t\r") - first + 1);
  if (text.front() == '+') text.remove_prefix(1);  // from_chars takes no plus sign
  double v = 0;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (error != std::errc() || end != text.data() + text.size() || !std::isfinite(v))
    return std::nullopt;
  return v;
}

// True when `s` is well-formed UTF-8 (RFC 3629: no overlong forms, surrogates or code points
// past U+10FFFF): text that may go into JSON as it is.
inline bool valid_utf8(std::string_view s) {
  for (std::size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c < 0x80) {
      ++i;
      continue;
    }
    // Continuation bytes after the lead byte: 110xxxxx 1, 1110xxxx 2, 11110xxx 3.
    const std::size_t n = (c >> 5) == 6 ? 1 : (c >> 4) == 14 ? 2 : (c >> 3) == 30 ? 3 : 0;
    if (n == 0 || n >= s.size() - i) return false;
    unsigned cp = c & (0x3Fu >> n);
    for (std::size_t k = 1; k <= n; ++k) {
      const auto d = static_cast<unsigned char>(s[i + k]);
      if ((d >> 6) != 2) return false;
      cp = cp << 6 | (d & 0x3Fu);
    }
    constexpr unsigned kMin[] = {0, 0x80, 0x800, 0x10000};  // below: an overlong form
    if (cp < kMin[n] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return false;
    i += n + 1;
  }
  return true;
}

}  // namespace ivie
