// The HTTP layer: routes, CORS, logging, metrics, static files, graceful shutdown (auth: gate.cpp,
// request and answer helpers: answers.cpp). Depends on: cpp-httplib, server modules, protocol.
#include "server/http/app.h"

#include <httplib.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <map>
#include <optional>
#include <regex>
#include <set>

#include "renderer/core/text.h"
#include "protocol/display/defaults.h"
#include "renderer/filters/scratch.h"
#include "server/apidoc/apidoc.h"
#include "server/http/answers.h"
#include "server/http/detail.h"
#include "server/http/errors.h"
#include "server/http/query.h"
#include "server/memory/memory.h"
#include "server/net/connections.h"
#include "server/upload/upload.h"

namespace ivie::http {

using namespace detail;
using nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

// When this request-handling thread started on its current request (set before routing).
thread_local Clock::time_point t_request_start{};

// What a still cost its session: the render (with its checks), the chain and the encode.
double still_ms(const frames::Frame& f) { return f.render_ms + f.chain_ms + f.encode_ms; }

// malloc's own figures: where resident memory that no part accounts for may sit.
json allocator_json(const memory::ProcessMemory& m) {
  return {{"in_use", m.in_use}, {"free", m.free}, {"heap", m.heap}, {"mapped", m.mapped}};
}

json volume_json(const VolumeInfo& v) {
  json levels = json::array();
  for (const LevelInfo& l : v.levels_or_one())
    levels.push_back({{"dims", l.dims}, {"spacing", l.spacing}});
  return {{"name", v.name},
          {"dims", v.dims},
          {"spacing", v.spacing},
          {"type", to_string(v.type)},
          {"channels", v.channels},
          {"unit", v.unit},
          {"format", v.format},
          {"file_type", v.file_type},
          {"notes", v.notes},
          {"bytes", v.bytes()},
          {"times", v.times},
          {"levels", levels},
          {"channel_colors", display::channel_colors(v.channel_colors, v.channels)}};
}

}  // namespace

namespace detail {

// A multi-channel volume opened with neither `channels`, `transfer` nor `volume.channel`: every
// channel in its own colour with automatic contrast (renderer/display), as microscopy viewers
// open a stack.
protocol::Scene with_default_channels(const json& doc, const Volume& v, protocol::Scene scene) {
  if (!display::wants_default_channels(doc, v)) return scene;
  return protocol::merge_scene(scene, {{"channels", display::default_channels(v)}});
}

}  // namespace detail

App::App(Options options, Services services)
    : options_(std::move(options)),
      services_(std::move(services)),
      store_(options_.data_root, plan_memory(options_).volumes, services_.volumes, upload::kFolder),
      sessions_(options_.max_sessions, options_.session_ttl),
      frames_(services_.chain, plan_memory(options_).frames, metrics_,
              services_.calibration
                  ? std::function<bool()>([c = services_.calibration] { return c->ready(); })
                  : std::function<bool()>(),
              [this](const session::Snapshot& s, const LevelRegion& r) {
                return store_.acquire_region(s.scene.volume.path, s.scene.volume.time, r);
              }),
      pool_(options_.render_threads, services_.workspace),
      http_(std::make_unique<httplib::Server>()) {
  // The filters' idle buffers are the process's, held within this server's share for them.
  filters::set_pool_capacity(plan_memory(options_).scratch);
  metrics_.counter("ivie_http_requests_total", "HTTP requests answered, by method and status");
  metrics_.histogram("ivie_http_request_seconds", "Time to answer an HTTP request",
                     {0.001, 0.005, 0.01, 0.033, 0.1, 0.2, 0.5, 1, 5});
  metrics_.counter("ivie_frames_superseded_total",
                   "Frame requests answered with a newer frame (latest wins)");
  metrics_.counter("ivie_frame_cache_hits_total", "Frames served from the frame cache");
  metrics_.counter("ivie_frame_cache_misses_total", "Frame cache look-ups that missed");
  metrics_.counter("ivie_sessions_expired_total", "Sessions ended by the idle timeout");
  metrics_.gauge("ivie_sessions", "Open sessions");
  metrics_.gauge("ivie_volumes_loaded", "Volumes resident in memory");
  metrics_.gauge("ivie_volume_bytes", "Bytes of resident volumes");
  metrics_.gauge("ivie_memory_budget_bytes", "The volume memory budget (--memory-budget)");
  metrics_.gauge("ivie_frame_cache_bytes", "Bytes held by the frame cache");
  metrics_.gauge("ivie_render_queue", "Sessions waiting for a render thread");
  metrics_.gauge("ivie_render_busy", "Render threads rendering now");
  metrics_.gauge("ivie_process_resident_bytes", "Resident set size of the server process");
  metrics_.gauge("ivie_allocator_bytes",
                 "malloc's figures: in_use, free (kept in its arenas), heap (its arenas), mapped "
                 "(large blocks)");
  metrics_.gauge("ivie_memory_bytes",
                 "Bytes held, by part of the memory budget (volumes, chain, gl, frames, sessions)");
  metrics_.gauge("ivie_memory_part_budget_bytes", "The memory budget's share of each part");
  metrics_.counter("ivie_auth_refused_total",
                   "API requests refused for their credential, by status (401 none or unknown, "
                   "403 role)");
  gate_ = std::make_unique<auth::Gate>(credentials(options_, generated_token_), options_.cookie_ttl);
  routes();
  janitor_ = std::thread(&App::janitor, this);
}

App::~App() {
  stop();
  {
    const std::lock_guard lock(janitor_mutex_);
    stopping_ = true;
  }
  janitor_wake_.notify_all();
  janitor_.join();
  pool_.stop();
}

int App::bind() {
  int port = options_.port;
  if (port == 0) {
    port = http_->bind_to_any_port(options_.host);
  } else if (!http_->bind_to_port(options_.host, port)) {
    port = -1;
  }
  if (port < 0)
    throw UserError("unavailable", "--port",
                    "cannot listen on " + options_.host + ":" + std::to_string(options_.port));
  if (!net::raise_backlog(port, 1024))
    std::cerr << "ivie-server: could not raise the listen backlog (bursts may be reset)\n";
  return port;
}

void App::serve() {
  http_->listen_after_bind();  // returns once stop() is called and running requests finished
  pool_.stop();
}

void App::stop() { http_->stop(); }

bool App::serving() const { return http_->is_running(); }

void App::janitor() {
  // Expiry granularity: a quarter of the TTL, at most one second.
  const auto period = std::clamp(options_.session_ttl / 4, std::chrono::milliseconds(10),
                                 std::chrono::milliseconds(1000));
  std::unique_lock lock(janitor_mutex_);
  auto trimmed = Clock::now();
  while (!janitor_wake_.wait_for(lock, period, [&] { return stopping_; })) {
    const auto gone = sessions_.expire();
    if (!gone.empty())
      metrics_.add("ivie_sessions_expired_total", {}, static_cast<double>(gone.size()));
    // Memory freed by ended sessions, evicted frames and chain outputs goes back to the system:
    // glibc keeps freed pages of its arenas otherwise, and resident memory only grows. With no
    // session open, what was kept for their next frames goes too: the chain runner's state
    // beside its cache, and the filters' idle buffers (held for no one).
    if (Clock::now() - trimmed > std::chrono::seconds(5)) {
      const bool idle = sessions_.size() == 0;
      if (idle) frames_.release_chain_state();
      memory::give_back(idle);
      trimmed = Clock::now();
    }
  }
}

std::string App::metrics_text() {
  const auto cache = frames_.cache().bytes();
  const auto pool = pool_.stats();
  metrics_.set("ivie_frame_cache_hits_total", {}, static_cast<double>(frames_.cache().hits()));
  metrics_.set("ivie_frame_cache_misses_total", {}, static_cast<double>(frames_.cache().misses()));
  metrics_.set("ivie_frames_superseded_total", {}, static_cast<double>(pool.superseded));
  metrics_.set("ivie_sessions", {}, static_cast<double>(sessions_.size()));
  metrics_.set("ivie_volumes_loaded", {}, static_cast<double>(store_.resident_count()));
  metrics_.set("ivie_volume_bytes", {}, static_cast<double>(store_.resident_bytes()));
  metrics_.set("ivie_memory_budget_bytes", {}, static_cast<double>(store_.memory_budget()));
  metrics_.set("ivie_frame_cache_bytes", {}, static_cast<double>(cache));
  metrics_.set("ivie_render_queue", {}, static_cast<double>(pool.queued));
  metrics_.set("ivie_render_busy", {}, static_cast<double>(pool.busy));
  const memory::ProcessMemory process = memory::process_memory();
  metrics_.set("ivie_process_resident_bytes", {}, static_cast<double>(process.resident));
  const json allocator = allocator_json(process);
  for (const auto& [kind, bytes] : allocator.items())
    metrics_.set("ivie_allocator_bytes", {{"kind", kind}}, bytes.get<double>());
  const json parts = memory_parts();
  for (const auto& [part, bytes] : parts.items()) {
    metrics_.set("ivie_memory_bytes", {{"part", part}}, bytes["bytes"].get<double>());
    if (bytes.contains("budget"))
      metrics_.set("ivie_memory_part_budget_bytes", {{"part", part}},
                   bytes["budget"].get<double>());
  }
  return metrics_.text();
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

json App::memory_parts() {
  const MemoryPlan plan = plan_memory(options_);
  const auto part = [](std::size_t bytes, std::size_t budget) {
    return json{{"bytes", bytes}, {"budget", budget}};
  };
  return {{"volumes", part(store_.resident_bytes() + store_.loading_bytes(), plan.volumes)},
          {"chain", part(frames_.chain_bytes(), plan.chain)},
          {"scratch", part(filters::pooled_bytes(), plan.scratch)},
          {"gl", part(pool_.stats().resident_bytes, plan.gl)},
          {"frames", part(frames_.cache().bytes(), plan.frames)},
          {"sessions", {{"bytes", sessions_.bytes()}}}};
}

void App::routes() {
  httplib::Server& svr = *http_;
  // Frame requests wait for a render thread: enough request threads that waiting sessions do
  // not block quick calls (healthz, PATCH) of others.
  // Slow clients each hold a request thread until the request deadline cuts them off (see
  // server/net): enough threads that they cannot starve quick calls (healthz, PATCH).
  svr.new_task_queue = [n = options_.http_threads] {
    return new httplib::ThreadPool(static_cast<std::size_t>(n));
  };
  net::configure(
      {options_.max_connections_per_client, options_.max_connections, options_.request_timeout});
  // Uploads may be as large as their quota; the pre-routing handler keeps other bodies within
  // --max-body.
  svr.set_payload_max_length(std::max(options_.max_body_bytes, options_.upload_quota));
  svr.set_tcp_nodelay(true);
  // SO_REUSEADDR only: the library's default also sets SO_REUSEPORT, with which a second server
  // started on a port in use silently shares its connections instead of failing to bind.
  svr.set_socket_options([](int sock) {
    int yes = 1;
    setsockopt(sock, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  });
  svr.set_keep_alive_max_count(1000);

  if (options_.instance_id.empty()) options_.instance_id = affinity::default_instance_id();
  httplib::Headers defaults;
  if (!options_.cors_origin.empty()) {
    defaults.emplace("Access-Control-Allow-Origin", options_.cors_origin);
    // Credentials (the Authorization header, the cookie) for one exact origin only: browsers
    // refuse them with "*" anyway, and a wildcard must never carry a lab's token.
    if (options_.cors_origin != "*") defaults.emplace("Access-Control-Allow-Credentials", "true");
    defaults.emplace("Vary", "Origin");
    defaults.emplace(
        "Access-Control-Expose-Headers",
        "ETag, X-Ivie-Slices, X-Ivie-Estimated-Db, X-Ivie-Render-Ms, X-Ivie-Scene-Version, X-Ivie-Scale, "
        "X-Ivie-Readback-Ms, X-Ivie-Encode-Ms, X-Ivie-Chain-Ms, X-Ivie-Partial, X-Ivie-Method, "
        "X-Ivie-Motion, X-Ivie-Frame-Source, X-Ivie-Refining, X-Ivie-Level");
  }
  defaults.emplace(affinity::kServerHeader, options_.instance_id);
  svr.set_default_headers(defaults);

  if (!options_.web_root.empty() && !svr.set_mount_point("/", options_.web_root.string()))
    throw UserError("bad_file", "--web-root",
                    "--web-root " + options_.web_root.string() + ": not a folder");

  svr.set_pre_routing_handler([this](const httplib::Request& req, httplib::Response& res) {
    t_request_start = Clock::now();
    t_who.reset();
    ignore_ranges(req);
    // Outside /api/ a path names a static file: the library opened "/index.html%00.js" up to the
    // NUL (index.html) and typed it by what follows (text/javascript). No file name the client
    // can mean holds a control byte.
    if (req.path.rfind("/api/", 0) != 0 &&
        std::any_of(req.path.begin(), req.path.end(),
                    [](char c) { return static_cast<unsigned char>(c) < 0x20 || c == 0x7f; })) {
      if (req.get_header_value<std::uint64_t>("Content-Length") > 0)
        res.set_header("Connection", "close");  // the body is left unread
      send_error(res, {400, "bad_request",
                       "path: a NUL or control character cannot be part of a file name", "path"});
      return httplib::Server::HandlerResponse::Handled;
    }
    // The library reads a chunked body without --max-body: refused before it is read, and the
    // connection ends after the answer (its body is not read).
    if (req.get_header_value("Transfer-Encoding").find("chunked") != std::string::npos) {
      net::close_after(req.remote_addr, req.remote_port, options_.max_body_bytes);
      send_error(res, {411, "length_required",
                       "chunked request bodies are not accepted: send Content-Length",
                       "Transfer-Encoding"});
      return httplib::Server::HandlerResponse::Handled;
    }
    if (!options_.cors_origin.empty() && req.method == "OPTIONS") {
      res.status = 204;
      res.set_header("Access-Control-Allow-Methods", "GET, POST, PATCH, DELETE, OPTIONS");
      res.set_header("Access-Control-Allow-Headers", "Authorization, Content-Type, If-None-Match");
      res.set_header("Access-Control-Max-Age", "600");
      return httplib::Server::HandlerResponse::Handled;
    }
    if (req.method == "GET" && req.path == "/" && req.target.find('?') != std::string::npos &&
        req.has_param("token")) {
      exchange_token(req, res);
      return httplib::Server::HandlerResponse::Handled;
    }
    if (req.path.rfind("/api/", 0) == 0) {
      if (auto refused = authenticate(req)) {
        metrics_.add("ivie_auth_refused_total", {{"status", std::to_string(refused->status)}});
        if (refused->field == "Cookie")
          res.set_header("Set-Cookie", auth::set_cookie(auth::kCookie, "", options_.cookie_ttl,
                                                        options_.behind_tls));
        // The body (a scene, an upload) is left unread: its bytes would be read as the next
        // request on this connection, so the connection ends with this answer.
        if (req.get_header_value<std::uint64_t>("Content-Length") > 0)
          res.set_header("Connection", "close");
        send_error(res, *refused);
        return httplib::Server::HandlerResponse::Handled;
      }
    }
    if (req.get_header_value<std::uint64_t>("Content-Length") > options_.max_body_bytes &&
        !(req.method == "POST" && req.path == "/api/v1/volumes")) {
      send_error(res, library_error(413, req.path));
      res.set_header("Connection", "close");  // the body is left unread
      return httplib::Server::HandlerResponse::Handled;
    }
    return httplib::Server::HandlerResponse::Unhandled;
  });

  // The one place a handler's exception becomes an answer; nothing escapes it (a server bug
  // is a logged 500, never an exit).
  svr.set_exception_handler(
      [this](const httplib::Request& req, httplib::Response& res, std::exception_ptr ep) {
        try {
          const HttpError e =
              affinity_error(to_http_error(ep), req.path, session_tag_, options_.behind_balancer);
          if (e.status >= 500)
            std::cerr << "ivie-server: " << utf8_safe(req.method) << " " << utf8_safe(req.path)
                      << ": " << utf8_safe(e.message) << "\n";
          send_error(res, e);
        } catch (...) {
          res.status = 500;
          res.set_content(error_body({500, "internal", "internal error", "server"}),
                          "application/json");
        }
      });
  svr.set_error_handler(
      httplib::Server::HandlerWithResponse([](const httplib::Request& req, httplib::Response& res) {
        // Answers httplib made itself (no route, body too large, bad request line) have no body
        // yet.
        ignore_ranges(req);  // the library would cut this error's body to a Range
        if (!res.body.empty()) return httplib::Server::HandlerResponse::Unhandled;
        send_error(res, library_error(res.status, utf8_safe(req.path)));
        return httplib::Server::HandlerResponse::Handled;
      }));
  svr.set_logger([this](const httplib::Request& req, const httplib::Response& res) {
    net::answered(req.remote_addr, req.remote_port,
                  res.get_header_value("Connection") == "close" &&
                      req.get_header_value("Connection") != "close");
    const double ms =
        t_request_start == Clock::time_point{}
            ? 0.0
            : std::chrono::duration<double, std::milli>(Clock::now() - t_request_start).count();
    t_request_start = {};
    metrics_.add("ivie_http_requests_total",
                 {{"method", req.method}, {"status", std::to_string(res.status)}});
    metrics_.observe("ivie_http_request_seconds", {}, ms * 1e-3);
    if (!options_.log_requests) return;
    static std::mutex log_mutex;
    const std::lock_guard lock(log_mutex);
    // Client bytes in a log line: no control characters (no forged lines), valid UTF-8.
    // The identity ("viewer#1"), never the token; the path has no query (where /?token= is).
    std::fprintf(stderr, "%s %s %d %.1fms %s %s\n", utf8_safe(req.method).c_str(),
                 utf8_safe(req.path).c_str(), res.status, ms,
                 utf8_safe(session_of(req.path)).c_str(), t_who ? t_who->name.c_str() : "-");
  });

  using Req = const httplib::Request&;
  using Res = httplib::Response&;
  struct Route {
    std::string method, pattern;
    httplib::Server::Handler handler;
  };
  std::vector<Route> table;
  auto add = [&](std::string method, std::string pattern, httplib::Server::Handler h) {
    // The request has arrived whole: its read deadline stops (server/net).
    auto arrived = [h = std::move(h)](Req req, Res res) {
      net::handling(req.remote_addr, req.remote_port);
      h(req, res);
    };
    table.push_back({std::move(method), std::move(pattern), std::move(arrived)});
  };

  add("GET", "/healthz", [this](Req, Res res) {
    const memory::ProcessMemory process = memory::process_memory();
    json health = {{"status", "ok"},
                   {"instance", options_.instance_id},
                   {"gl_renderer", pool_.device()},
                   {"render_threads", pool_.threads()},
                   {"methods", protocol::known_methods()},
                   {"sessions", sessions_.size()},
                   {"memory",
                    {{"budget", options_.memory_budget},
                     {"process_resident", process.resident},
                     {"allocator", allocator_json(process)},
                     {"parts", memory_parts()}}}};
    if (services_.calibration) health["auto"] = services_.calibration->status();
    send_json(res, health);
  });
  add("GET", "/metrics",
      [this](Req, Res res) { res.set_content(metrics_text(), "text/plain; version=0.0.4"); });
  add("GET", "/api/v1/openapi.yaml", [](Req req, Res res) {
    query(req, {});
    res.set_content(std::string(apidoc::openapi_yaml()), "application/yaml");
  });
  add("GET", "/api/v1/volumes", [this](Req req, Res res) {
    query(req, {});
    json list = json::array();
    for (const auto& v : store_.list()) list.push_back(volume_json(v));
    send_json(res, {{"volumes", list}});
  });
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
  add("GET", std::string(kSessionPath) + "/histogram", [this](Req req, Res res) {
    const Query q = query(req, {"bins", "channel"});
    const int bins = int_param(q, "bins", 256, 1, 65536);
    const auto snap = sessions_.get(req.matches[1], owner());
    // ?channel=N: entry N of the scene's `channels` (its own chain's output).
    const auto f = frames_.filtered(snap, int_param(q, "channel", 0, 0, 1023));
    // The range and counts of what the colour map sees: point stages (window / level, ...)
    // are folded into the classification, not applied to the field.
    const auto [lo, hi] = pipeline::mapped_range(*f.field, f.point_map);
    json stage_ms = json::array();
    for (const auto& t : f.stage_ms) stage_ms.push_back(t ? json(*t) : json(nullptr));
    send_json(res, {{"bins", bins},
                    {"lo", lo},
                    {"hi", hi},
                    {"range", {lo, hi}},
                    {"counts", frames_.histogram(*f.field, bins, f.point_map)},
                    // Float samples outside every bin (lo and hi are the finite range).
                    {"nonfinite",
                     {{"nan", f.field->nonfinite.nan},
                      {"pos_inf", f.field->nonfinite.pos_inf},
                      {"neg_inf", f.field->nonfinite.neg_inf}}},
                    {"stage_ms", stage_ms},
                    {"chain_ms", f.ms},
                    {"version", snap.version}});
  });
  add("GET", std::string(kSessionPath) + "/boundary-histogram", [this](Req req, Res res) {
    const Query q =
        query(req, {"threshold", "percentile", "bins", "smoothing", "sigma", "presmooth",
                    "min_prominence", "relative", "thin", "scales", "channel"});
    const auto [options, sigmas] = boundary_query(q);
    const auto snap = sessions_.get(req.matches[1], owner());
    const auto f = frames_.filtered(snap, int_param(q, "channel", 0, 0, 1023));
    json j = frames_.boundary_histogram(*f.field, options, sigmas);
    j["version"] = snap.version;
    send_json(res, j);
  });
  add("GET", std::string(kSessionPath) + "/slice", [this](Req req, Res res) {
    const Query q = query(req, {"axis", "index", "format", "width", "height"});
    const auto axis = q.find("axis");
    if (axis == q.end() || (axis->second != "x" && axis->second != "y" && axis->second != "z"))
      throw bad_query("axis", "must be x, y or z");
    if (!q.count("index")) throw bad_query("index", "is required (a voxel plane number)");
    const int index = int_param(q, "index", 0, 0, 1 << 30);
    const auto format = q.count("format") ? q.at("format") : "png";
    if (format != "png" && format != "jpeg") throw bad_query("format", "must be png or jpeg");
    const auto snap = sessions_.get(req.matches[1], owner());
    const auto slice =
        frames_.slice(snap, axis->second[0] - 'x', index, int_param(q, "width", 0, 1, 4096),
                      int_param(q, "height", 0, 1, 4096),
                      format == "png" ? protocol::ImageFormat::png : protocol::ImageFormat::jpeg);
    res.set_header("X-Ivie-Scene-Version", std::to_string(snap.version));
    res.set_content(reinterpret_cast<const char*>(slice.bytes.data()), slice.bytes.size(),
                    slice.content_type.c_str());
  });

  // Uploads stream to disk (a content-reader route, dispatched before the table's) and are
  // checked by loading them like any other volume.
  auto uploads = std::make_shared<upload::Uploads>(
      options_.data_root, options_.upload_quota,
      [this](const std::string& name) {
        store_.acquire(name);
        VolumeInfo info = services_.volumes.probe(store_.resolve(name));
        info.name = name;
        return volume_json(info);
      },
      options_.upload_quota_per_token);
  add("DELETE", kUploadPath, [this, uploads](Req req, Res res) {
    query(req, {});
    // The file goes first: forgetting first would let an acquire in between load it again and
    // keep that copy after the file is gone.
    store_.forget(uploads->remove(req.matches[1]));
    res.status = 204;
  });

  // Register the table, then answer 405 (with Allow) for the other methods of each path.
  std::map<std::string, std::set<std::string>> methods_of;
  for (auto& r : table) {
    methods_of[r.pattern].insert(r.method);
    if (r.method == "GET") svr.Get(r.pattern, r.handler);
    if (r.method == "POST") svr.Post(r.pattern, r.handler);
    if (r.method == "PATCH") svr.Patch(r.pattern, r.handler);
    if (r.method == "DELETE") svr.Delete(r.pattern, r.handler);
  }
  svr.Post("/api/v1/volumes", [uploads](Req req, Res res, const httplib::ContentReader& body) {
    uploads->handle(req, res, body, *owner());
  });
  methods_of["/api/v1/volumes"].insert("POST");
  for (const auto& [pattern, methods] : methods_of) {
    std::string allow;
    for (const auto& m : methods) allow += (allow.empty() ? "" : ", ") + m;
    auto refuse = [allow](Req req, Res res) {
      res.set_header("Allow", allow);
      throw UserError("method_not_allowed", "method",
                      req.method + " is not allowed here; use " + allow);
    };
    if (!methods.count("GET")) svr.Get(pattern, refuse);
    if (!methods.count("POST")) svr.Post(pattern, refuse);
    if (!methods.count("PATCH")) svr.Patch(pattern, refuse);
    if (!methods.count("DELETE")) svr.Delete(pattern, refuse);
    svr.Put(pattern, refuse);
    if (options_.cors_origin.empty()) svr.Options(pattern, refuse);
  }
}

}  // namespace ivie::http
