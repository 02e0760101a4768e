// A session's scene as routes: create, read, patch (merged; numbered by X-Ivie-Seq) and delete.
// Depends on: cpp-httplib, server/{session,store,pipeline,affinity}, protocol (display).
#include <httplib.h>

#include "protocol/display/defaults.h"
#include "server/affinity/affinity.h"
#include "server/http/answers.h"
#include "server/http/app.h"
#include "server/http/detail.h"

namespace ivie::http {

using nlohmann::json;

namespace detail {

protocol::Scene with_default_channels(const json& doc, const Volume& v, protocol::Scene scene) {
  if (!display::wants_default_channels(doc, v)) return scene;
  return protocol::merge_scene(scene, {{"channels", display::default_channels(v)}});
}

}  // namespace detail

using namespace detail;

void App::routes_sessions(const AddRoute& add) {
  add("POST", "/api/v1/sessions", [this](Req req, Res res) {
    query(req, {});
    json doc = body_object(req);
    const json settings = take_settings(doc);
    protocol::Scene scene = protocol::parse_scene(doc);
    const session::Settings s = session::merge_settings({}, settings);
    auto volume = store_.acquire(scene.volume.path, scene.volume.time, scene.volume.spacing);
    scene = with_default_channels(doc, *volume, std::move(scene));
    session::Snapshot probe{"", scene, 1, s, volume, "", {}};
    pipeline::check_scene(probe);
    const auto snap = sessions_.create(
        std::move(scene), s, std::move(volume),
        affinity::new_session_id(session_tag_, req.get_header_value(affinity::kKeyHeader)),
        *owner());
    res.set_header("Location", "/api/v1/sessions/" + snap.id);
    send_json(res, {{"id", snap.id}, {"version", snap.version}}, 201);
  });
  add("GET", kSessionPath, [this](Req req, Res res) {
    query(req, {});
    const auto snap = sessions_.get(req.matches[1], owner());
    json j = protocol::to_json(snap.scene);
    j["session"] = session::to_json(snap.settings);
    res.set_header("X-Ivie-Scene-Version", std::to_string(snap.version));
    send_json(res, j);
  });
  add("PATCH", kSessionPath, [this](Req req, Res res) {
    query(req, {});
    const auto snap = patch_session(req.matches[1], body_object(req), patch_seq(req));
    send_json(res, {{"id", snap.id}, {"version", snap.version}});
  });
  add("DELETE", kSessionPath, [this](Req req, Res res) {
    query(req, {});
    sessions_.erase(req.matches[1], owner());
    res.status = 204;
  });
}

session::Snapshot App::patch_session(const std::string& id, json doc,
                                     std::optional<std::uint64_t> seq) {
  return sessions_.update(id, [&](session::Snapshot& s) {
    // Sections a newer numbered patch has set stay as it set them (one that overtook this one).
    if (seq) session::keep_newer_sections(doc, s.section_seq, *seq);
    const json settings = take_settings(doc);
    const protocol::VolumeSpec old = s.scene.volume;
    s.scene = protocol::merge_scene(s.scene, doc);
    s.settings = session::merge_settings(s.settings, settings);
    const bool other_file = s.scene.volume.path != old.path;
    if (other_file || s.scene.volume.time != old.time || s.scene.volume.spacing != old.spacing)
      s.volume = store_.acquire(s.scene.volume.path, s.scene.volume.time, s.scene.volume.spacing);
    // Another volume opens as a new session would (the old one's channels mean nothing); another
    // time point of the same file keeps its channels, colour maps and chains.
    if (other_file) s.scene = with_default_channels(doc, *s.volume, std::move(s.scene));
    pipeline::check_scene(s);
  }, owner());
}

}  // namespace ivie::http
