// User-facing errors: what a bad file, bad JSON or bad parameter raises.
// Depends on: nothing. The server turns these into HTTP 4xx JSON in exactly one place.
#pragma once
#include <stdexcept>
#include <string>

namespace ivie {

// A failure the user caused. `code` is a stable machine-readable word ("invalid_field",
// "bad_file", "not_found", "too_large", ...); `field` names the JSON field or file at fault.
class UserError : public std::runtime_error {
 public:
  UserError(std::string code, std::string field, const std::string& message)
      : std::runtime_error(without_nul(message)),
        code_(std::move(code)),
        field_(std::move(field)) {}
  const std::string& code() const { return code_; }
  const std::string& field() const { return field_; }

 private:
  // what() is a C string: a NUL the message quotes from a client (a query name "%00", a JSON
  // key "\u0000") would cut it there, often to nothing. Each becomes U+FFFD.
  static std::string without_nul(std::string s) {
    for (std::size_t at = s.find('\0'); at != std::string::npos; at = s.find('\0', at + 3))
      s.replace(at, 1, "\xEF\xBF\xBD");
    return s;
  }
  std::string code_;
  std::string field_;
};

// A JSON field with a wrong type, range or name: `field` is its path, e.g. "transfer.chain[2].sigma".
inline UserError field_error(const std::string& field, const std::string& message) {
  return UserError("invalid_field", field, field + ": " + message);
}

// A volume file that cannot be read: the message names the file and the problem.
inline UserError file_error(const std::string& path, const std::string& message) {
  return UserError("bad_file", path, path + ": " + message);
}

}  // namespace ivie
