// What a client sends, read in one place: the URL's query string (percent-decoding, the
// parameters a route allows), the JSON body, and UTF-8 hygiene for text quoted back.
// Depends on: renderer/core, nlohmann-json.
#pragma once
#include <initializer_list>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace ivie::http {

using Query = std::map<std::string, std::string>;

// `s` with %XX escapes decoded and '+' as a space; a '%' not followed by two hex digits is kept.
std::string percent_decode(std::string_view s);
// The decoded parameters of a request target ("/path?a=1&b=2"): UserError "bad_query" naming
// the parameter for one not in `allowed` or given twice. Decoded text may be any bytes: a route
// must treat it as untrusted (errors quote it through utf8_safe()).
Query parse_query(std::string_view target, std::initializer_list<const char*> allowed);

// A request body as a JSON object. UserError "bad_json" naming "body" for a syntax error or a
// body that is not an object, and naming the field (e.g. "camera.zoom") for a number that
// cannot be represented (1e999).
nlohmann::json parse_json_body(const std::string& body);

// `s` as valid UTF-8: every byte that is not part of a well-formed sequence (overlong forms,
// surrogates and code points above U+10FFFF included) becomes U+FFFD, and control characters
// (other than tab) become U+FFFD too, so the text can go into JSON, logs and headers.
std::string utf8_safe(std::string_view s);

}  // namespace ivie::http
