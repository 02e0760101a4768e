// The HTTP server itself: construction, bind/serve/stop, the janitor, the hooks every request
// passes (limits, CORS, auth, errors, log) and the route table. Depends on: cpp-httplib, server.
#include "server/http/app.h"

#include <httplib.h>
#include <sys/socket.h>

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <map>
#include <set>

#include "renderer/filters/scratch.h"
#include "server/http/answers.h"
#include "server/http/detail.h"
#include "server/http/errors.h"
#include "server/http/query.h"
#include "server/memory/memory.h"
#include "server/net/connections.h"
#include "server/upload/upload.h"

namespace ivie::http {

using namespace detail;
using Clock = std::chrono::steady_clock;

namespace {

// When this request-handling thread started on its current request (set before routing).
thread_local Clock::time_point t_request_start{};

}  // namespace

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

  struct Route {
    std::string method, pattern;
    httplib::Server::Handler handler;
  };
  std::vector<Route> table;
  const AddRoute add = [&](std::string method, std::string pattern, Handler h) {
    // The request has arrived whole: its read deadline stops (server/net).
    auto arrived = [h = std::move(h)](Req req, Res res) {
      net::handling(req.remote_addr, req.remote_port);
      h(req, res);
    };
    table.push_back({std::move(method), std::move(pattern), std::move(arrived)});
  };
  // The route families, each in its own file (routes_*.cpp).
  routes_service(add);
  routes_volumes(add);
  routes_frames(add);
  routes_sessions(add);
  routes_explore(add);

  // Register the table, then answer 405 (with Allow) for the other methods of each path.
  std::map<std::string, std::set<std::string>> methods_of;
  for (auto& r : table) {
    methods_of[r.pattern].insert(r.method);
    if (r.method == "GET") svr.Get(r.pattern, r.handler);
    if (r.method == "POST") svr.Post(r.pattern, r.handler);
    if (r.method == "PATCH") svr.Patch(r.pattern, r.handler);
    if (r.method == "DELETE") svr.Delete(r.pattern, r.handler);
  }
  // The upload route streams its body: routes_volumes registers it apart from the table.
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
