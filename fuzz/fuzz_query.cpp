// libFuzzer target: the HTTP query parser and the UTF-8 cleaner every client text goes through
// (server/http/query.h). Depends on: server/http (query, errors), fuzz/common.h.
#include <nlohmann/json.hpp>

#include "fuzz/common.h"
#include "renderer/core/errors.h"
#include "server/http/errors.h"
#include "server/http/query.h"

// The input is a request target ("/api/v1/sessions/x/slice?axis=z&index=3"). Parsing either
// gives parameters (any bytes: routes treat them as untrusted) or a UserError, which the server's
// one error path (to_http_error, error_body) turns into a 4xx whose body is valid UTF-8 JSON;
// utf8_safe() always gives valid UTF-8 and is idempotent.
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ivie;
  const std::string_view target(reinterpret_cast<const char*>(data), size);
  try {
    const http::Query q = http::parse_query(
        target, {"motion", "axis", "index", "format", "width", "height", "quality", "bins"});
    for (const auto& [key, value] : q)
      fuzz::require(key.size() <= target.size() && value.size() <= target.size(),
                    "a parameter longer than the target", key);
  } catch (const UserError&) {
    const http::HttpError e = http::to_http_error(std::current_exception());
    fuzz::require(e.status >= 400 && e.status < 500, "a query mistake is not a 4xx", e.code);
    const std::string body = http::error_body(e);
    fuzz::require(fuzz::valid_utf8(body), "error body is not UTF-8", body);
    const auto j = nlohmann::json::parse(body, nullptr, false);
    fuzz::require(!j.is_discarded() && j["error"]["field"].is_string(), "error body", body);
  }
  const std::string safe = http::utf8_safe(target);
  fuzz::require(fuzz::valid_utf8(safe), "utf8_safe() output is not UTF-8", safe);
  fuzz::require(http::utf8_safe(safe) == safe, "utf8_safe() is not idempotent", safe);
  http::percent_decode(target);
  return 0;
}
