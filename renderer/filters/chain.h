// A transfer-function chain as data: stages {"op": NAME, ...parameters, "enabled": bool}, their
// validation (every error names "transfer.chain[i].field") and their classification.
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
// `field` is the chain's own path in the document. Parameters are stored normalised (a scalar
// sigma becomes [s, s, s], optional parameters get their defaults), so parse(to_json(c)) == c.
Chain parse_chain(const nlohmann::json& j, const std::string& field = "transfer.chain");
nlohmann::json to_json(const Chain& chain);

// How a stage's output at a voxel depends on its input.
enum class OpKind {
  point,          // on the voxel's own value (intensity tables): foldable into a PointMap
  neighbourhood,  // on a window around the voxel
  global,         // on statistics of the whole input along z (bleach correction)
};
OpKind op_kind(const std::string& op);
// True for point operations whose table depends on statistics of their input (gamma: its range,
// equalize: its histogram).
bool needs_input_statistics(const std::string& op);
// The names of all operators, in the contract's order.
const std::vector<std::string>& known_ops();

}  // namespace ivie::filters
