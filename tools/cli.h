// What the command-line programs share: number and JSON-file arguments, and the one place
// that turns an exception into a message and an exit code. Depends on: renderer/core, nlohmann-json.
#pragma once
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

namespace ivie::cli {

// The whole of `text` as a number; a UserError naming `flag` (with `usage` appended) otherwise.
double parse_number(const std::string& flag, const std::string& text, const std::string& usage);
// A JSON document read from a file; a UserError naming the file when it is missing or invalid.
nlohmann::json read_json_file(const std::string& path);
// Runs a program's body: user errors print one line and exit 2, anything else exits 1.
int run(const char* program, const std::function<int()>& body);

}  // namespace ivie::cli
