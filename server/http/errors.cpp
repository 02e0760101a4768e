// Error mapping: UserError codes to statuses, exceptions to JSON answers. Depends on:
// nlohmann-json.
#include "server/http/errors.h"

#include <map>
#include <nlohmann/json.hpp>

#include "server/http/query.h"

namespace ivie::http {

int status_for_code(const std::string& code) {
  static const std::map<std::string, int> statuses = {
      {"invalid_field", 400},      {"bad_json", 400},          {"bad_query", 400},
      {"bad_file", 400},           {"bad_request", 400},       {"unauthorized", 401},
      {"forbidden", 403},          {"not_found", 404},         {"method_not_allowed", 405},
      {"superseded", 409},         {"too_large", 413},         {"uri_too_long", 414},
      {"unsupported", 422},        {"too_many_sessions", 503}, {"unavailable", 503},
      {"over_memory_budget", 507}, {"length_required", 411},  {"bad_range", 416},
      {"too_costly", 422},         {"frame_timeout", 503},    {"too_many_connections", 503},
      {"cancelled", 499},          {"unsupported_media_type", 415},
  };
  const auto it = statuses.find(code);
  return it == statuses.end() ? 400 : it->second;
}

std::string json_reason(const std::exception& e) {
  // nlohmann's message starts with "[json.exception.parse_error.101] ": keep only the why.
  std::string what = e.what();
  const auto pos = what.find("] ");
  if (pos != std::string::npos) what = what.substr(pos + 2);
  return what;
}

HttpError to_http_error(std::exception_ptr e) {
  try {
    std::rethrow_exception(e);
  } catch (const UserError& u) {
    return {status_for_code(u.code()), u.code(), u.what(), u.field()};
  } catch (const nlohmann::json::parse_error& p) {
    return {400, "bad_json", "request body is not valid JSON: " + json_reason(p), "body"};
  } catch (const std::bad_alloc&) {
    return {507, "out_of_memory", "the server ran out of memory for this request", "server"};
  } catch (const std::exception& x) {
    return {500, "internal", std::string("internal error: ") + x.what(), "server"};
  } catch (...) {
    return {500, "internal", "internal error", "server"};
  }
}

std::string error_body(const HttpError& e) noexcept {
  // Messages quote what the client sent (paths, keys, values): made valid UTF-8 first, and the
  // dump replaces anything that still is not, so this can never throw on a client's bytes.
  try {
    const nlohmann::json j = {{"error",
                               {{"code", utf8_safe(e.code)},
                                {"message", utf8_safe(e.message)},
                                {"field", utf8_safe(e.field)}}}};
    return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  } catch (...) {  // out of memory: a fixed answer
    return R"({"error":{"code":"internal","message":"internal error","field":""}})";
  }
}

HttpError library_error(int status, const std::string& path) {
  switch (status) {
    case 404:
      return {404, "not_found", "no such route: " + path, "path"};
    case 405:
      return {405, "method_not_allowed", "method not allowed on " + path, "method"};
    case 413:
      return {413, "too_large", "request body exceeds the server's limit", "body"};
    case 414:
      return {414, "uri_too_long", "request URI too long", "path"};
    case 416:
      return {416, "bad_range", "the Range header cannot be read", "Range"};
    default:
      if (status >= 500) return {status, "internal", "internal error", "server"};
      // The library refused the request itself: request line (method, version), headers or a
      // chunk size it could not read.
      return {status, "bad_request",
              "malformed HTTP request (request line, headers or body framing)", "request"};
  }
}

UserError not_found(const std::string& field, const std::string& message) {
  return UserError("not_found", field, message);
}

UserError bad_query(const std::string& param, const std::string& message) {
  return UserError("bad_query", param, param + ": " + message);
}

}  // namespace ivie::http
