// Chain parsing and validation: one schema per operator, every error names its field.
// Depends on: nlohmann-json, renderer/core (errors).
#include "renderer/filters/chain.h"

#include <cmath>
#include <set>

#include "renderer/core/errors.h"

namespace ivie::filters {

using nlohmann::json;

namespace {

std::string fmt(double x) {
  json j = x;
  if (x == std::floor(x) && std::abs(x) < 1e15) j = static_cast<long long>(x);
  return j.dump();
}

// Reads one stage object: checks each parameter's presence, type and range, and writes the
// normalised value into `out`. Unknown keys are rejected by finish().
class StageReader {
 public:
  StageReader(const json& j, std::string path) : j_(j), path_(std::move(path)) {}

  std::string field(const std::string& key) const { return path_ + "." + key; }
  bool has(const std::string& key) const { return j_.contains(key); }

  const json& need(const std::string& key) {
    seen_.insert(key);
    if (!j_.contains(key)) throw field_error(field(key), "is required");
    return j_.at(key);
  }

  double number(const std::string& key, double lo, double hi, bool open_lo = false) {
    const json& v = need(key);
    return checked_number(v, field(key), lo, hi, open_lo);
  }

  static double checked_number(const json& v, const std::string& f, double lo, double hi, bool open_lo) {
    if (!v.is_number()) throw field_error(f, "must be a number");
    const double x = v.get<double>();
    if (!std::isfinite(x) || x < lo || x > hi || (open_lo && x == lo))
      throw field_error(f, "must be in " + std::string(open_lo ? "(" : "[") + fmt(lo) + ", " + fmt(hi) + "]");
    return x;
  }

  int integer(const std::string& key, int lo, int hi) {
    const json& v = need(key);
    if (!v.is_number() || std::floor(v.get<double>()) != v.get<double>())
      throw field_error(field(key), "must be an integer");
    const double x = v.get<double>();
    if (x < lo || x > hi) throw field_error(field(key), "must be in [" + fmt(lo) + ", " + fmt(hi) + "]");
    return static_cast<int>(x);
  }

  // An odd window width in [lo, hi].
  int size(int lo, int hi) {
    const int s = integer("size", lo, hi);
    if (s % 2 == 0) throw field_error(field("size"), "must be odd");
    return s;
  }

  // sigma: a number or [sx, sy, sz], each in [0, 32] voxels (or physical units), not all zero.
  json sigma(const std::string& key) {
    const json& v = need(key);
    json out = json::array();
    if (v.is_number()) {
      const double s = checked_number(v, field(key), 0, 32, false);
      out = {s, s, s};
    } else if (v.is_array() && v.size() == 3) {
      for (std::size_t a = 0; a < 3; ++a)
        out.push_back(checked_number(v[a], field(key) + "[" + std::to_string(a) + "]", 0, 32, false));
    } else {
      throw field_error(field(key), "must be a number or an array of 3 numbers");
    }
    if (out[0].get<double>() == 0 && out[1].get<double>() == 0 && out[2].get<double>() == 0)
      throw field_error(field(key), "must not be zero on every axis");
    return out;
  }

  std::string units() {
    seen_.insert("units");
    if (!j_.contains("units")) return "voxels";
    const json& v = j_.at("units");
    if (!v.is_string() || (v != "voxels" && v != "physical"))
      throw field_error(field("units"), "must be \"voxels\" or \"physical\"");
    return v.get<std::string>();
  }

  void finish() const {
    for (auto it = j_.begin(); it != j_.end(); ++it)
      if (it.key() != "op" && it.key() != "enabled" && !seen_.count(it.key()))
        throw field_error(field(it.key()), "unknown parameter");
  }

 private:
  const json& j_;
  std::string path_;
  std::set<std::string> seen_;
};

json read_points(StageReader& r) {
  const json& v = r.need("points");
  const std::string f = r.field("points");
  if (!v.is_array() || v.size() < 2 || v.size() > 4096)
    throw field_error(f, "must be an array of 2 to 4096 [in, out] pairs");
  json out = json::array();
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::string fi = f + "[" + std::to_string(i) + "]";
    if (!v[i].is_array() || v[i].size() != 2) throw field_error(fi, "must be [in, out]");
    const double in = StageReader::checked_number(v[i][0], fi + "[0]", -1e30, 1e30, false);
    const double o = StageReader::checked_number(v[i][1], fi + "[1]", -1e30, 1e30, false);
    if (i > 0 && in <= out.back()[0].get<double>()) throw field_error(fi + "[0]", "inputs must increase");
    out.push_back({in, o});
  }
  return out;
}

json read_mask(StageReader& r, int size) {
  const json& v = r.need("mask");
  const std::size_t n = static_cast<std::size_t>(size) * static_cast<std::size_t>(size) * static_cast<std::size_t>(size);
  if (!v.is_array() || v.size() != n)
    throw field_error(r.field("mask"), "must be an array of size^3 = " + std::to_string(n) + " numbers");
  for (std::size_t i = 0; i < n; ++i)
    StageReader::checked_number(v[i], r.field("mask") + "[" + std::to_string(i) + "]", -1e30, 1e30, false);
  return v;
}

// Validates the parameters of `op` and returns them normalised.
json read_params(const std::string& op, StageReader& r) {
  json p = json::object();
  if (op == "intensity_table") {
    p["points"] = read_points(r);
  } else if (op == "window") {
    p["center"] = r.number("center", -1e30, 1e30);
    p["width"] = r.number("width", 0, 1e30, true);
  } else if (op == "gamma") {
    p["gamma"] = r.number("gamma", 0, 100, true);
  } else if (op == "equalize") {
    p["bins"] = r.has("bins") ? r.integer("bins", 2, 65536) : 256;
  } else if (op == "convolve") {
    const int s = r.size(1, 15);
    p["size"] = s;
    p["mask"] = read_mask(r, s);
  } else if (op == "mean" || op == "dilate" || op == "erode") {
    p["size"] = r.size(1, 15);
  } else if (op == "gaussian") {
    p["sigma"] = r.sigma("sigma");
    p["units"] = r.units();
  } else if (op == "median") {
    p["size"] = r.size(3, 7);
  } else if (op == "unsharp") {
    p["gamma"] = r.number("gamma", 0, 100);
    p["sigma"] = r.sigma("sigma");
    p["units"] = r.units();
  } else if (op == "gradient_threshold") {
    p["threshold"] = r.number("threshold", 0, 1e30);
  } else if (op == "diffusion") {
    p["kappa"] = r.number("kappa", 0, 1e30, true);
    p["iterations"] = r.integer("iterations", 1, 200);
    p["step"] = r.number("step", 0, 1.0 / 6.0, true);
  }
  // laplacian, sharpen, gradient_magnitude, bleach_correction take no parameters.
  r.finish();
  return p;
}

}  // namespace

const std::vector<std::string>& known_ops() {
  static const std::vector<std::string> ops = {
      "intensity_table", "window",  "gamma",      "equalize",  "convolve",           "mean",
      "gaussian",        "median",  "laplacian",  "sharpen",   "unsharp",            "gradient_magnitude",
      "gradient_threshold", "dilate", "erode",    "diffusion", "bleach_correction"};
  return ops;
}

OpKind op_kind(const std::string& op) {
  if (op == "intensity_table" || op == "window" || op == "gamma" || op == "equalize") return OpKind::point;
  if (op == "bleach_correction") return OpKind::global;
  return OpKind::neighbourhood;
}

bool needs_input_statistics(const std::string& op) { return op == "gamma" || op == "equalize"; }

Chain parse_chain(const json& j, const std::string& field) {
  if (!j.is_array()) throw field_error(field, "must be an array of stages");
  if (j.size() > 64) throw field_error(field, "must have at most 64 stages");
  Chain chain;
  for (std::size_t i = 0; i < j.size(); ++i) {
    const std::string f = field + "[" + std::to_string(i) + "]";
    const auto& s = j[i];
    if (!s.is_object()) throw field_error(f, "must be an object");
    if (!s.contains("op") || !s["op"].is_string()) throw field_error(f + ".op", "must be a string");
    Stage st;
    st.op = s["op"].get<std::string>();
    const auto& ops = known_ops();
    if (std::find(ops.begin(), ops.end(), st.op) == ops.end()) {
      std::string names;
      for (const auto& o : ops) names += (names.empty() ? "" : ", ") + o;
      throw field_error(f + ".op", "unknown operator \"" + st.op + "\"; known: " + names);
    }
    if (s.contains("enabled")) {
      if (!s["enabled"].is_boolean()) throw field_error(f + ".enabled", "must be true or false");
      st.enabled = s["enabled"].get<bool>();
    }
    StageReader r(s, f);
    st.params = read_params(st.op, r);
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
