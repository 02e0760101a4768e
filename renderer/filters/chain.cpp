// Chain parsing and validation. Depends on: nlohmann-json, renderer/core.
#include "renderer/filters/chain.h"

#include "renderer/core/errors.h"

namespace ivie::filters {

Chain parse_chain(const nlohmann::json& j, const std::string& field) {
  if (!j.is_array()) throw field_error(field, "must be an array of stages");
  Chain chain;
  for (std::size_t i = 0; i < j.size(); ++i) {
    const std::string f = field + "[" + std::to_string(i) + "]";
    const auto& s = j[i];
    if (!s.is_object()) throw field_error(f, "must be an object");
    if (!s.contains("op") || !s["op"].is_string()) throw field_error(f + ".op", "must be a string");
    Stage st;
    st.op = s["op"].get<std::string>();
    for (auto it = s.begin(); it != s.end(); ++it) {
      if (it.key() == "op") continue;
      if (it.key() == "enabled") {
        if (!it->is_boolean()) throw field_error(f + ".enabled", "must be true or false");
        st.enabled = it->get<bool>();
        continue;
      }
      st.params[it.key()] = *it;
    }
    chain.push_back(std::move(st));
  }
  return chain;
}

nlohmann::json to_json(const Chain& chain) {
  nlohmann::json out = nlohmann::json::array();
  for (const auto& s : chain) {
    nlohmann::json o = s.params;
    o["op"] = s.op;
    o["enabled"] = s.enabled;
    out.push_back(std::move(o));
  }
  return out;
}

}  // namespace ivie::filters
