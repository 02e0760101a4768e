// The routes answered with an image (POST /api/v1/render, .../frame) and how a frame is found:
// cache, refined still, progressive, render. Depends on: server/{pool,pipeline,progressive}.
#include <httplib.h>

#include <atomic>

#include "server/http/answers.h"
#include "server/http/app.h"
#include "server/http/detail.h"

namespace ivie::http {

using namespace detail;
using nlohmann::json;

namespace {

// What a still cost its session: the render (with its checks), the chain and the encode.
double still_ms(const frames::Frame& f) { return f.render_ms + f.chain_ms + f.encode_ms; }

}  // namespace

void App::routes_frames(const AddRoute& add) {
  add("POST", "/api/v1/render", [this](Req req, Res res) {
    const Query q = query(req, kFrameParams);
    json doc = body_object(req);
    if (doc.contains("session")) throw field_error("session", "unknown key (sessions only)");
    session::Snapshot snap;
    snap.scene = protocol::parse_scene(doc);
    snap.volume =
        store_.acquire(snap.scene.volume.path, snap.scene.volume.time, snap.scene.volume.spacing);
    snap.scene = with_default_channels(doc, *snap.volume, std::move(snap.scene));
    pipeline::check_scene(snap);
    const pipeline::FrameOptions opt = frame_options(q, snap.scene, req, options_);
    pipeline::check_cost(snap, opt);
    static std::atomic<std::uint64_t> counter{0};
    auto future = pool_.submit(
        "render:" + std::to_string(counter++),
        [this, snap, opt](pool::Workspace& ws) {
          return pool::Result{frames_.render(ws, snap, opt), snap.version};
        },
        pipeline::heavy_frame(snap, opt));
    send_frame(res, future.get(), "render");
  });
  add("GET", std::string(kSessionPath) + "/frame",
      [this](Req req, Res res) { serve_frame(req, res, sessions_.get(req.matches[1], owner())); });
  // One round trip per motion frame: the scene patch in the body, the frame in the answer.
  add("POST", std::string(kSessionPath) + "/frame", [this](Req req, Res res) {
    query(req, kFrameParams);  // checked before the patch is applied
    const std::string id = req.matches[1];
    serve_frame(req, res,
                req.body.empty() ? sessions_.get(id, owner())
                                 : patch_session(id, body_object(req), patch_seq(req)));
  });
}

void App::serve_frame(const httplib::Request& req, httplib::Response& res,
                      const session::Snapshot& snap) {
  const std::string id = snap.id;
  const Query q = query(req, kFrameParams);
  pipeline::FrameOptions opt = frame_options(q, snap.scene, req, options_);
  const bool progressive = int_param(q, "progressive", 0, 0, 1) == 1;
  if (opt.motion) opt.budget_share = pool_.share(id);
  const std::string key = frames_.key(snap, opt);
  const std::string etag = frames::etag_for(key);
  if (req.get_header_value("If-None-Match") == etag) {
    res.status = 304;
    res.set_header("ETag", etag);
    res.set_header("X-Ivie-Scene-Version", std::to_string(snap.version));
    return;
  }
  if (auto hit = frames_.cached(key)) return send_frame(res, {hit, snap.version}, "cache");
  // A refined still under way (asked for progressively before): joined, not started again. One
  // stopped because the session's scene moved on meanwhile (a PATCH, even of equal values) is
  // drawn by this request.
  if (!opt.motion)
    if (auto refined = refinements_.pending(key)) {
      try {
        return send_frame(res, refined->get(), "refined");
      } catch (const UserError& e) {
        if (e.code() != "cancelled") throw;
      }
    }
  pipeline::check_cost(snap, opt);
  if (!opt.motion && progressive && serve_progressive(res, snap, opt, key))
    return;
  auto future = submit_newest(id, opt, pipeline::heavy_frame(snap, opt));
  const pool::Result& r = future.get();
  if (!r.frame->motion) refinements_.observe(id, still_ms(*r.frame));
  send_frame(res, r, "render");
}

std::shared_future<pool::Result> App::submit_newest(const std::string& id,
                                                    const pipeline::FrameOptions& opt, bool heavy) {
  // The job reads the session when it starts, so it shows the newest scene even when PATCHes
  // arrived while it waited.
  return pool_.submit(
      id,
      [this, id, opt](pool::Workspace& ws) {
        const auto now = sessions_.get(id);
        return pool::Result{frames_.render(ws, now, opt), now.version};
      },
      heavy);
}

bool App::serve_progressive(httplib::Response& res, const session::Snapshot& snap,
                            const pipeline::FrameOptions& opt, const std::string& key) {
  const std::string id = snap.id;
  // About a frame: twice the session's motion budget. A session's first still is taken to be
  // slow (the first still of a scene class climbs the error target's rungs).
  const auto expected = refinements_.expected_ms(id);
  if (expected && *expected <= 2 * snap.settings.motion_budget_ms) return false;
  // First the fast frame, so that one render thread draws it before the still.
  pipeline::FrameOptions fast = opt;
  fast.motion = true;
  fast.upscale = true;
  fast.budget_share = pool_.share(id);
  auto quick = submit_newest(id, fast, false);
  // The still of this scene (its key), stopped once the session's scene moves on: nobody will
  // ask for it then. Its own pool key, so that neither it nor the session's frames replace the
  // other while they wait.
  pipeline::FrameOptions still = opt;
  const std::uint64_t version = snap.version;
  still.abandoned = [this, id, version] { return sessions_.version(id) != version; };
  refinements_.refine(key, [&] {
    return pool_.submit(
        id + "|still|" + frames::etag_for(key),
        [this, snap, still, key](pool::Workspace& ws) {
          // Forgotten once cached (a request then finds it there) or failed (one renders anew).
          try {
            pool::Result r{frames_.render(ws, snap, still), snap.version};
            refinements_.done(key);
            refinements_.observe(snap.id, still_ms(*r.frame));
            return r;
          } catch (...) {
            refinements_.done(key);
            throw;
          }
        },
        pipeline::heavy_frame(snap, opt));
  });
  const pool::Result& r = quick.get();
  // A waiting motion request may have been answered by the still already (latest wins).
  if (r.frame->motion && r.version == version) res.set_header("X-Ivie-Refining", "1");
  send_frame(res, r, "progressive");
  return true;
}

}  // namespace ivie::http
