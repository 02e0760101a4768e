// Shared command-line helpers. Depends on: renderer/core, nlohmann-json.
#include "tools/cli.h"

#include <fstream>
#include <iostream>

#include "renderer/core/errors.h"
#include "renderer/core/text.h"

namespace ivie::cli {

double parse_number(const std::string& flag, const std::string& text, const std::string& usage) {
  const auto v = ivie::parse_number(text);
  if (!v) throw UserError("usage", flag, flag + ": \"" + text + "\" is not a number\n" + usage);
  return *v;
}

nlohmann::json read_json_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw file_error(path, "cannot be opened");
  try {
    return nlohmann::json::parse(in);
  } catch (const nlohmann::json::parse_error& e) {
    throw file_error(path, std::string("not valid JSON: ") + e.what());
  }
}

int run(const char* program, const std::function<int()>& body) {
  try {
    return body();
  } catch (const UserError& e) {
    std::cerr << program << ": " << e.what() << "\n";
    return 2;
  } catch (const std::exception& e) {
    std::cerr << program << ": internal error: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace ivie::cli
