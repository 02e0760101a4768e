// The one place where failures become HTTP answers: UserError codes, JSON parse errors and
// server faults map to a status and a JSON body {"error": {"code", "message", "field"}}.
// Depends on: renderer/core (errors), nlohmann-json.
#pragma once
#include <exception>
#include <string>

#include "renderer/core/errors.h"

namespace ivie::http {

struct HttpError {
  int status = 500;
  std::string code;
  std::string message;
  std::string field;
};

// The HTTP status for a UserError code (unknown codes are the client's mistake: 400).
int status_for_code(const std::string& code);
// What an exception thrown while handling a request means for the client.
HttpError to_http_error(std::exception_ptr e);
// The JSON body of an error answer: valid UTF-8 JSON whatever bytes the message quotes.
std::string error_body(const HttpError& e) noexcept;
// The reason in one of nlohmann-json's exception messages, without its "[json.exception...]".
std::string json_reason(const std::exception& e);
// The answer httplib produced on its own (404 route, 413 body, 400 request line) as an error.
HttpError library_error(int status, const std::string& path);

// UserError helpers for the server's own failure kinds.
UserError not_found(const std::string& field, const std::string& message);
UserError bad_query(const std::string& param, const std::string& message);

}  // namespace ivie::http
