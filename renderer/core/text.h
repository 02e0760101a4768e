// Reading numbers from text (flags, query parameters, file headers) the same way everywhere.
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

}  // namespace ivie
