// A transfer-function chain as data: stages {"op": NAME, ...parameters, "enabled": bool}.
// Depends on: nlohmann-json, renderer/core (errors).
#pragma once
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace ivie::filters {

struct Stage {
  std::string op;
  bool enabled = true;
  nlohmann::json params = nlohmann::json::object();  // the stage's object without "op"/"enabled"
  bool operator==(const Stage&) const = default;
};

using Chain = std::vector<Stage>;

// Parses and validates a chain; errors name the field, e.g. "transfer.chain[2].sigma".
// `field` is the chain's own path in the document.
Chain parse_chain(const nlohmann::json& j, const std::string& field = "transfer.chain");
nlohmann::json to_json(const Chain& chain);

}  // namespace ivie::filters
