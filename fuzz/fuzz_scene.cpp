// libFuzzer target: the scene JSON parser, merge and serialiser (protocol/scene.h).
// Depends on: protocol, nlohmann-json, fuzz/common.h.
#include <nlohmann/json.hpp>

#include "fuzz/common.h"
#include "protocol/scene.h"
#include "renderer/core/errors.h"

// The input is a scene, optionally followed by a NUL byte and a patch for merge_scene (JSON text
// holds no raw NUL, so the split is unambiguous). A scene that parses must serialise (to_json
// and dump, which throws on invalid UTF-8) and parse back to itself; a UserError is the expected
// outcome of a bad scene and must carry a UTF-8 message and field.
extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ivie;
  using nlohmann::json;
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const auto nul = text.find('\0');
  const json scene_json = json::parse(text.substr(0, nul), nullptr, false);
  if (scene_json.is_discarded()) return 0;
  auto check_error = [](const UserError& e) {
    fuzz::require(fuzz::valid_utf8(e.what()), "error message is not UTF-8", e.what());
    fuzz::require(fuzz::valid_utf8(e.field()), "error field is not UTF-8", e.field());
  };
  auto round_trip = [](const protocol::Scene& s) {
    const json j = protocol::to_json(s);
    const std::string dumped = j.dump();
    fuzz::require(protocol::parse_scene(json::parse(dumped)) == s,
                  "to_json does not parse back to the same scene", dumped);
  };
  protocol::Scene scene;
  try {
    scene = protocol::parse_scene(scene_json);
  } catch (const UserError& e) {
    check_error(e);
    scene = protocol::default_scene();
  }
  round_trip(scene);
  if (nul == std::string_view::npos) return 0;
  const json patch = json::parse(text.substr(nul + 1), nullptr, false);
  if (patch.is_discarded()) return 0;
  try {
    round_trip(protocol::merge_scene(scene, patch));
  } catch (const UserError& e) {
    check_error(e);
  }
  return 0;
}
