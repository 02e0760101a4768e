// Query strings and UTF-8 hygiene for text that came from a client. Depends on: renderer/core.
#include "server/http/query.h"

#include <set>
#include <vector>

#include "server/http/errors.h"

namespace ivie::http {

namespace {
int hex_digit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

// The length of the well-formed UTF-8 sequence at s[i] (RFC 3629), 0 when there is none.
std::size_t sequence_length(std::string_view s, std::size_t i) {
  const auto b = [&](std::size_t k) { return static_cast<unsigned char>(s[i + k]); };
  const unsigned char c = b(0);
  if (c < 0x80) return 1;
  std::size_t n = 0;
  unsigned char lo = 0x80, hi = 0xBF;  // the allowed range of the second byte
  if (c >= 0xC2 && c <= 0xDF) {
    n = 2;
  } else if (c >= 0xE0 && c <= 0xEF) {
    n = 3;
    if (c == 0xE0) lo = 0xA0;  // no overlong forms
    if (c == 0xED) hi = 0x9F;  // no surrogates
  } else if (c >= 0xF0 && c <= 0xF4) {
    n = 4;
    if (c == 0xF0) lo = 0x90;
    if (c == 0xF4) hi = 0x8F;  // nothing above U+10FFFF
  } else {
    return 0;
  }
  if (i + n > s.size() || b(1) < lo || b(1) > hi) return 0;
  for (std::size_t k = 2; k < n; ++k)
    if (b(k) < 0x80 || b(k) > 0xBF) return 0;
  return n;
}
}  // namespace

std::string percent_decode(std::string_view s) {
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] == '+') {
      out += ' ';
    } else if (s[i] == '%' && i + 2 < s.size() && hex_digit(s[i + 1]) >= 0 &&
               hex_digit(s[i + 2]) >= 0) {
      out += static_cast<char>(hex_digit(s[i + 1]) * 16 + hex_digit(s[i + 2]));
      i += 2;
    } else {
      out += s[i];
    }
  }
  return out;
}

Query parse_query(std::string_view target, std::initializer_list<const char*> allowed) {
  const std::set<std::string_view> ok(allowed.begin(), allowed.end());
  Query q;
  const auto mark = target.find('?');
  if (mark == std::string_view::npos) return q;
  std::size_t pos = mark + 1;
  while (pos <= target.size()) {
    const std::size_t end = std::min(target.find('&', pos), target.size());
    const std::string_view item = target.substr(pos, end - pos);
    pos = end + 1;
    if (item.empty()) continue;
    const auto eq = item.find('=');
    const std::string key = percent_decode(item.substr(0, eq));
    const std::string value =
        eq == std::string_view::npos ? "" : percent_decode(item.substr(eq + 1));
    if (!ok.count(key)) throw bad_query(key, "unknown query parameter");
    if (!q.emplace(key, value).second) throw bad_query(key, "given more than once");
  }
  return q;
}

nlohmann::json parse_json_body(const std::string& body) {
  using nlohmann::json;
  if (body.empty()) throw UserError("bad_json", "body", "body: a JSON object is required");
  // Where the parser is, so an error inside a value can name its field.
  struct Frame {
    bool array;
    std::string key;
    std::size_t index;
  };
  std::vector<Frame> at;
  auto path = [&] {
    std::string p;
    for (const Frame& f : at) {
      if (f.array)
        p += "[" + std::to_string(f.index) + "]";
      else if (!f.key.empty())
        p += (p.empty() ? "" : ".") + f.key;
    }
    return p.empty() ? std::string("body") : p;
  };
  auto next = [&] {
    if (!at.empty() && at.back().array) ++at.back().index;
  };
  const json::parser_callback_t track = [&](int, json::parse_event_t event, json& parsed) {
    switch (event) {
      case json::parse_event_t::object_start:
      case json::parse_event_t::array_start:
        at.push_back({event == json::parse_event_t::array_start, "", 0});
        break;
      case json::parse_event_t::key:
        if (!at.empty()) at.back().key = parsed.is_string() ? parsed.get<std::string>() : "";
        break;
      case json::parse_event_t::object_end:
      case json::parse_event_t::array_end:
        if (!at.empty()) at.pop_back();
        next();
        break;
      case json::parse_event_t::value:
        next();
        break;
    }
    return true;
  };
  json j;
  try {
    j = json::parse(body, track);
  } catch (const json::parse_error& e) {
    throw UserError("bad_json", "body", "request body is not valid JSON: " + json_reason(e));
  } catch (const json::exception& e) {
    // out_of_range.406 (1e999): the value being read is the field at fault.
    const std::string field = utf8_safe(path());
    throw UserError("invalid_field", field,
                    field + ": not a representable number (" + json_reason(e) + ")");
  }
  if (!j.is_object()) throw UserError("bad_json", "body", "body: must be a JSON object");
  return j;
}

std::string utf8_safe(std::string_view s) {
  static constexpr std::string_view kReplacement = "\xEF\xBF\xBD";
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size();) {
    const std::size_t n = sequence_length(s, i);
    const auto c = static_cast<unsigned char>(s[i]);
    if (n == 0 || (n == 1 && ((c < 0x20 && c != '\t') || c == 0x7F))) {
      out += kReplacement;
      ++i;
    } else {
      out.append(s.substr(i, n));
      i += n;
    }
  }
  return out;
}

}  // namespace ivie::http
