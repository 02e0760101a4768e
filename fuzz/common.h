// Helpers shared by the libFuzzer targets: a per-process scratch folder for the file loaders, a
// UTF-8 check for every text that may reach JSON, and an assertion that survives NDEBUG.
// Depends on: renderer/core (text.h).
#pragma once
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>

#include "renderer/core/text.h"

namespace ivie::fuzz {

// Aborts (a crash libFuzzer records with its input) when `ok` is false.
inline void require(bool ok, const char* what, std::string_view detail = {}) {
  if (ok) return;
  std::fprintf(stderr, "fuzz invariant broken: %s: %.*s\n", what, static_cast<int>(detail.size()),
               detail.data());
  std::abort();
}

using ivie::valid_utf8;  // renderer/core/text.h

// A folder of this process's own under the temporary directory, made once.
inline const std::filesystem::path& scratch() {
  static const std::filesystem::path dir = [] {
    auto d = std::filesystem::temp_directory_path() / ("ivie-fuzz-" + std::to_string(::getpid()));
    std::filesystem::create_directories(d);
    return d;
  }();
  return dir;
}

// Writes `size` bytes to `name` in the scratch folder and returns the file's path.
inline std::string write_file(const std::string& name, const std::uint8_t* data, std::size_t size) {
  const auto p = (scratch() / name).string();
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return p;
}

}  // namespace ivie::fuzz
