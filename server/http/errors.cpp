// Error mapping: UserError codes to statuses, exceptions to JSON answers. Depends on:
// nlohmann-json.
#include "server/http/errors.h"

#include <map>
#include <nlohmann/json.hpp>

namespace ivie::http {

int status_for_code(const std::string& code) {
  static const std::map<std::string, int> statuses = {
      {"invalid_field", 400},      {"bad_json", 400},          {"bad_query", 400},
      {"bad_file", 400},           {"bad_request", 400},       {"unauthorized", 401},
      {"forbidden", 403},          {"not_found", 404},         {"method_not_allowed", 405},
      {"superseded", 409},         {"too_large", 413},         {"uri_too_long", 414},
      {"unsupported", 422},        {"too_many_sessions", 503}, {"unavailable", 503},
      {"over_memory_budget", 507},
  };
  const auto it = statuses.find(code);
  return it == statuses.end() ? 400 : it->second;
}

HttpError to_http_error(std::exception_ptr e) {
  try {
    std::rethrow_exception(e);
  } catch (const UserError& u) {
    return {status_for_code(u.code()), u.code(), u.what(), u.field()};
  } catch (const nlohmann::json::parse_error& p) {
    // nlohmann's message starts with "[json.exception.parse_error.101] ": keep only the why.
    std::string what = p.what();
    const auto pos = what.find("] ");
    if (pos != std::string::npos) what = what.substr(pos + 2);
    return {400, "bad_json", "request body is not valid JSON: " + what, "body"};
  } catch (const std::bad_alloc&) {
    return {507, "out_of_memory", "the server ran out of memory for this request", ""};
  } catch (const std::exception& x) {
    return {500, "internal", std::string("internal error: ") + x.what(), ""};
  } catch (...) {
    return {500, "internal", "internal error", ""};
  }
}

std::string error_body(const HttpError& e) {
  const nlohmann::json j = {
      {"error", {{"code", e.code}, {"message", e.message}, {"field", e.field}}}};
  return j.dump();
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
    default:
      if (status >= 500) return {status, "internal", "internal error", ""};
      return {status, "bad_request", "malformed HTTP request", ""};
  }
}

UserError not_found(const std::string& field, const std::string& message) {
  return UserError("not_found", field, message);
}

UserError bad_query(const std::string& param, const std::string& message) {
  return UserError("bad_query", param, param + ": " + message);
}

}  // namespace ivie::http
