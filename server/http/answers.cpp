// How a route reads its request and writes its answer (declared in answers.h, which says why).
// Depends on: cpp-httplib, server/{net,affinity,http}, renderer/core (text), nlohmann-json.
#include "server/http/answers.h"

#include <httplib.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <regex>

#include "renderer/core/text.h"
#include "server/affinity/affinity.h"
#include "server/http/detail.h"
#include "server/net/connections.h"

namespace ivie::http::detail {

using nlohmann::json;

namespace {

double number_param(const std::string& name, const std::string& v) {
  const auto x = parse_number(v);
  if (!x) throw bad_query(name, "must be a number");
  return *x;
}

std::string fixed(double v, int digits) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

}  // namespace

void send_json(httplib::Response& res, const json& j, int status) {
  res.status = status;
  res.set_content(j.dump(-1, ' ', false, json::error_handler_t::replace), "application/json");
}

void send_error(httplib::Response& res, const HttpError& e) {
  res.status = e.status;
  if (e.code == "too_many_sessions" || e.code == "unavailable") res.set_header("Retry-After", "5");
  if (e.code == "unauthorized") res.set_header("WWW-Authenticate", "Bearer");
  res.set_content(error_body(e), "application/json");
}

json body_object(const httplib::Request& req) {
  std::string type = req.get_header_value("Content-Type");
  type = type.substr(0, type.find(';'));
  type.erase(std::remove(type.begin(), type.end(), ' '), type.end());
  std::transform(type.begin(), type.end(), type.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (!type.empty() && type != "application/json" && !type.ends_with("+json") &&
      type != "application/x-www-form-urlencoded")
    throw UserError("unsupported_media_type", "Content-Type",
                    "Content-Type: a scene is JSON: send application/json (not " + type + ")");
  return parse_json_body(req.body);
}

std::optional<std::uint64_t> patch_seq(const httplib::Request& req) {
  if (!req.has_header("X-Ivie-Seq")) return std::nullopt;
  const std::string v = req.get_header_value("X-Ivie-Seq");
  const bool digits = !v.empty() && v.size() <= 16 &&
                      std::all_of(v.begin(), v.end(), [](char c) { return c >= '0' && c <= '9'; });
  const std::uint64_t n = digits ? std::stoull(v) : 0;
  if (n < 1 || n > (std::uint64_t{1} << 53))
    throw UserError("bad_request", "X-Ivie-Seq",
                    "X-Ivie-Seq: must be a whole number from 1 to 2^53 (the patch's number)");
  return n;
}

json take_settings(json& doc) {
  json settings = json::object();
  if (auto it = doc.find("session"); it != doc.end()) {
    settings = *it;
    doc.erase(it);
  }
  return settings;
}

Query query(const httplib::Request& req, std::initializer_list<const char*> allowed) {
  return parse_query(req.target, allowed);
}

int int_param(const Query& q, const std::string& name, int fallback, int lo, int hi) {
  const auto it = q.find(name);
  if (it == q.end()) return fallback;
  const auto x = parse_number(it->second);
  if (!x || *x != std::floor(*x) || *x < lo || *x > hi)
    throw bad_query(
        name, "must be an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]");
  return static_cast<int>(*x);
}

std::pair<filters::BoundaryOptions, std::vector<double>> boundary_query(const Query& q) {
  json j = json::object();
  for (const auto& [key, v] : q) {
    if (key == "scales" || key == "channel") continue;
    const std::string name = key == "sigma" ? "presmooth" : key;
    if (name == "percentile" || name == "thin") {
      if (v != "true" && v != "false" && v != "1" && v != "0")
        throw bad_query(key, "must be true or false");
      j[name] = v == "true" || v == "1";
    } else {
      j[name] = number_param(key, v);
    }
  }
  if (q.count("sigma") && q.count("presmooth"))
    throw bad_query("sigma", "sigma and presmooth are the same");
  filters::BoundaryOptions o;
  try {
    o = filters::parse_boundary_options(j, "query");
  } catch (const UserError& e) {
    // "query.presmooth" -> the parameter as the client spelled it.
    std::string name = e.field().substr(std::min<std::size_t>(6, e.field().size()));
    if (name == "presmooth" && q.count("sigma")) name = "sigma";
    std::string message = e.what();
    if (const auto colon = message.find(": "); colon != std::string::npos)
      message = message.substr(colon + 2);
    throw bad_query(name, message);
  }
  std::vector<double> sigmas;
  if (auto it = q.find("scales"); it != q.end()) {
    std::size_t pos = 0;
    const std::string& v = it->second;
    while (pos <= v.size()) {
      const std::size_t end = std::min(v.find(',', pos), v.size());
      const double s = number_param("scales", v.substr(pos, end - pos));
      if (s < 0 || s > 32) throw bad_query("scales", "each sigma must be in [0, 32]");
      sigmas.push_back(s);
      pos = end + 1;
    }
    if (sigmas.size() > 8) throw bad_query("scales", "at most 8 sigmas");
  }
  return {o, sigmas};
}

pipeline::FrameOptions frame_options(const Query& q, const protocol::Scene& scene,
                                     const httplib::Request& req, const Options& server) {
  pipeline::FrameOptions o;
  o.max_render = server.max_frame_ms;
  o.max_samples = server.max_frame_samples;
  o.abandoned = [address = req.remote_addr, port = req.remote_port] {
    return !net::connected(address, port);
  };
  o.motion = int_param(q, "motion", 0, 0, 1) == 1;
  o.upscale = int_param(q, "upscale", 1, 0, 1) == 1;
  o.image = scene.image;
  if (auto it = q.find("format"); it != q.end()) {
    const std::string& f = it->second;
    if (f != "jpeg" && f != "png") throw bad_query("format", "must be jpeg or png");
    o.image.format = f == "png" ? protocol::ImageFormat::png : protocol::ImageFormat::jpeg;
  }
  o.image.quality = int_param(q, "quality", o.image.quality, 1, 100);
  if (auto it = q.find("subsampling"); it != q.end()) {
    const std::string& s = it->second;
    if (s != "444" && s != "422" && s != "420" && s != "gray")
      throw bad_query("subsampling", "must be one of 444, 422, 420, gray");
    o.image.subsampling = s;
  }
  return o;
}

void send_frame(httplib::Response& res, const pool::Result& r, const char* source) {
  const frames::Frame& f = *r.frame;
  res.status = 200;
  res.set_header("ETag", f.etag);
  res.set_header("Cache-Control", "no-cache");
  res.set_header("X-Ivie-Scene-Version", std::to_string(r.version));
  res.set_header("X-Ivie-Slices", std::to_string(f.slices));
  res.set_header("X-Ivie-Scale", fixed(f.scale, 3));
  res.set_header("X-Ivie-Render-Ms", fixed(f.render_ms, 2));
  res.set_header("X-Ivie-Readback-Ms", fixed(f.readback_ms, 2));
  res.set_header("X-Ivie-Encode-Ms", fixed(f.encode_ms, 2));
  res.set_header("X-Ivie-Chain-Ms", fixed(f.chain_ms, 2));
  res.set_header("X-Ivie-Partial", f.partial ? "1" : "0");
  res.set_header("X-Ivie-Method", f.method);
  res.set_header("X-Ivie-Motion", f.motion ? "1" : "0");
  if (f.estimated_db) res.set_header("X-Ivie-Estimated-Db", fixed(*f.estimated_db, 1));
  if (f.level) res.set_header("X-Ivie-Level", std::to_string(*f.level));
  res.set_header("X-Ivie-Frame-Source", source);
  // One copy into the response: httplib's content providers stop mid-body once stop() is
  // called, which would cut the frames a graceful shutdown promises to finish.
  res.set_content(reinterpret_cast<const char*>(f.bytes.data()), f.bytes.size(),
                  f.content_type.c_str());
}

void ignore_ranges(const httplib::Request& req) {
  const_cast<httplib::Request&>(req).ranges.clear();
}

std::string session_of(const std::string& path) {
  static const std::regex re(std::string(kSessionPath) + ".*");
  std::smatch m;
  return std::regex_match(path, m, re) ? m[1].str() : "-";
}

HttpError affinity_error(HttpError e, const std::string& path, const std::string& tag, bool peers) {
  const std::string id = session_of(path);
  if (peers && e.code == "not_found" && e.field == "id" && affinity::made_elsewhere(id, tag))
    return {503, "session_lost",
            "id: session " + id +
                " was made by another server process, which is gone; create it "
                "again from its scene",
            "id"};
  if (e.code == "session_exists") e.status = 409;
  return e;
}

}  // namespace ivie::http::detail
