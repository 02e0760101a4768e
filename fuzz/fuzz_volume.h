// What every volume-loader fuzz target checks after a load: a UserError's text and a loaded
// volume's metadata are valid UTF-8 (they reach JSON), and a volume is what its info promised.
// Depends on: renderer/volume (load.h), renderer/core (errors.h), fuzz/common.h.
#pragma once
#include <cmath>
#include <functional>

#include "fuzz/common.h"
#include "renderer/core/errors.h"
#include "renderer/volume/load.h"

namespace ivie::fuzz {

// The memory budget of every fuzzed load: small enough that libFuzzer's 2 GiB RSS limit is
// never the finding, large enough for every seed.
constexpr std::size_t kFuzzBudget = 64u << 20;

// Runs `load`; a UserError is an expected outcome (its message must be valid UTF-8), anything
// else escapes to libFuzzer as a crash. A loaded volume is checked for consistency.
inline void check_load(const std::function<Volume()>& load) {
  try {
    const Volume v = load();
    require(valid_utf8(v.unit), "unit is not UTF-8", v.unit);
    for (const auto& n : v.notes) require(valid_utf8(n), "note is not UTF-8", n);
    require(v.channel_count() >= 1, "a volume without channels");
    for (double sp : v.spacing()) require(sp > 0 && std::isfinite(sp), "spacing not positive");
    std::size_t bytes = 0;
    for (const auto& c : v.channels) {
      require(c->dims == v.dims(), "channels of different dims");
      require(static_cast<std::size_t>(c->voxel_count()) * sample_size(c->type) == c->bytes.size(),
              "sample buffer size differs from dims");
      bytes += c->bytes.size();
    }
    // Signed data may become float32 (twice its bytes), never more.
    require(bytes <= 2 * kFuzzBudget, "a volume over the budget");
  } catch (const UserError& e) {
    require(valid_utf8(e.what()), "error message is not UTF-8", e.what());
    require(valid_utf8(e.code()) && !e.code().empty(), "bad error code", e.code());
  }
}

// Probes `path`; like check_load for the header only.
inline void check_probe(const std::string& path) {
  try {
    const VolumeInfo info = probe_volume(path);
    require(valid_utf8(info.unit), "probed unit is not UTF-8", info.unit);
    for (const auto& n : info.notes) require(valid_utf8(n), "probed note is not UTF-8", n);
  } catch (const UserError& e) {
    require(valid_utf8(e.what()), "probe error message is not UTF-8", e.what());
  }
}

}  // namespace ivie::fuzz
