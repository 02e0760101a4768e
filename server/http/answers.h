// How a route reads its request (body, query, frame options) and writes its answer (JSON,
// error, frame). Depends on: cpp-httplib, server/{pipeline,pool,http}, renderer/filters.
#pragma once
#include <cstdint>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "renderer/filters/boundary.h"
#include "server/http/app.h"
#include "server/http/errors.h"
#include "server/http/query.h"
#include "server/pipeline/pipeline.h"
#include "server/pool/pool.h"

namespace ivie::http::detail {

// Text in answers can come from files and clients (volume names, notes): never invalid UTF-8.
void send_json(httplib::Response& res, const nlohmann::json& j, int status = 200);
void send_error(httplib::Response& res, const HttpError& e);
// A frame answer with the X-Ivie-* headers that say how it was made.
void send_frame(httplib::Response& res, const pool::Result& r, const char* source);

// The request body as a JSON object (UserError otherwise). A body declared as another type
// (text/plain: what a cross-site form or a mistaken script sends) is refused with 415; no type,
// and curl -d's default form type (the README's examples), are read as JSON.
nlohmann::json body_object(const httplib::Request& req);
// A patch's X-Ivie-Seq (docs/api.md): nothing when absent, else a whole number 1..2^53.
std::optional<std::uint64_t> patch_seq(const httplib::Request& req);
// Splits the server's own "session" key off a scene document.
nlohmann::json take_settings(nlohmann::json& doc);

// The URL's query parameters (httplib's Request::params also holds the fields of a
// form-encoded body, which is not a query: curl -d sends scenes that way).
Query query(const httplib::Request& req, std::initializer_list<const char*> allowed);
int int_param(const Query& q, const std::string& name, int fallback, int lo, int hi);
// The boundary histogram's options from the query (the filters module's keys; `sigma` is
// `presmooth`) and `scales`, a comma-separated list of pre-smoothing sigmas (multiscale).
std::pair<filters::BoundaryOptions, std::vector<double>> boundary_query(const Query& q);

// The query parameters of a frame (POST /api/v1/render and .../frame).
constexpr std::initializer_list<const char*> kFrameParams = {
    "motion", "format", "quality", "subsampling", "t", "upscale", "progressive"};

// A frame's options: the query's, the render limit, and how to tell that its client has left.
pipeline::FrameOptions frame_options(const Query& q, const protocol::Scene& scene,
                                     const httplib::Request& req, const Options& server);

// Range requests are answered whole (RFC 9110 lets a server ignore Range): httplib 0.11.4 would
// cut any answer, errors included, to the requested bytes under a 200 or 206 status of the
// handler's choosing. The request object is the library's own non-const one.
void ignore_ranges(const httplib::Request& req);

// The session id a request path names, or "-" (for the log line and affinity_error).
std::string session_of(const std::string& path);
// Affinity (server/affinity, docs/deploy.md): behind a balancer (`peers`), an unknown session
// whose id another process made was lost with that process (503 session_lost: make it again);
// a server alone has no peer that could have made it, so it is unknown (404), a typo more likely
// than a fault. A create whose routing key is taken is a conflict.
HttpError affinity_error(HttpError e, const std::string& path, const std::string& tag, bool peers);

}  // namespace ivie::http::detail
