// What App's files share besides answers.h: route patterns, who sent this thread's request,
// credentials, a volume's default channels. Depends on: server/{auth,session}, protocol, volume.
#pragma once
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "protocol/scene.h"
#include "renderer/volume/volume.h"
#include "server/auth/auth.h"
#include "server/http/app.h"
#include "server/session/session.h"

namespace ivie::http::detail {

// A route's handler arguments (httplib::Server::Handler), short for the route tables.
using Req = const httplib::Request&;
using Res = httplib::Response&;

constexpr const char* kSessionPath = R"(/api/v1/sessions/([^/]+))";
// Anything after the prefix, slashes included: a name that is a path is refused with a reason
// (server/upload) rather than answered "no such route".
constexpr const char* kUploadPath = R"(/api/v1/volumes/uploads/(.+))";
constexpr const char* kUploadPrefix = "/api/v1/volumes/uploads/";

// Who sent this thread's current request (set before routing; none outside /api/).
extern thread_local std::optional<auth::Identity> t_who;

// The owner a session route acts for: the request's identity.
session::SessionTable::Owner owner();

// The credentials a server accepts: its flags and --token-file; a fresh editor token in
// `generated` when there are none and it listens beyond loopback without --no-auth.
std::vector<auth::Credential> credentials(const Options& o, std::string& generated);

// A multi-channel volume opened with neither `channels`, `transfer` nor `volume.channel`: every
// channel in its own colour with automatic contrast (renderer/display), as microscopy viewers
// open a stack.
protocol::Scene with_default_channels(const nlohmann::json& doc, const Volume& v,
                                      protocol::Scene scene);

}  // namespace ivie::http::detail
