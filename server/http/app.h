// The ivie-server application: options, the services it is built from (real modules in the
// server, stand-ins in tests), and the HTTP server that routes the API (CONTRACT.md "HTTP API"
// plus docs/api.md) onto sessions, the volume store and the render pool.
// Depends on: cpp-httplib, server/{store,session,pool,pipeline,metrics,auth,http/errors}, protocol.
#pragma once
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <filesystem>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "renderer/autoselect/autoselect.h"
#include "server/affinity/affinity.h"
#include "server/auth/auth.h"
#include "server/http/errors.h"
#include "server/pipeline/pipeline.h"
#include "server/pool/pool.h"
#include "server/progressive/progressive.h"
#include "server/store/store.h"

namespace httplib {
class Server;
struct Request;
struct Response;
}  // namespace httplib

namespace ivie::http {

struct Options {
  std::string host = "127.0.0.1";
  int port = 8080;                  // 0: any free port (see App::bind)
  std::filesystem::path data_root;  // empty: only the demo volume
  std::filesystem::path web_root;   // empty: no static files
  // Who may use /api/ (docs/security.md). No token on loopback: open; no token elsewhere: a
  // generated editor token (App::generated_token) unless no_auth.
  std::string token;                // a viewer token: render and explore
  std::string upload_token;         // an editor token: also upload volumes
  std::filesystem::path token_file;  // more tokens, one a line ("[viewer|editor] TOKEN")
  bool no_auth = false;              // listen beyond loopback without any token (logged)
  bool behind_tls = false;           // a TLS proxy in front: cookies are Secure
  std::chrono::seconds cookie_ttl{12 * 3600};  // a browser's session cookie lasts this long
  std::string cors_origin;  // non-empty: CORS answers for this origin ("*" allowed; credentials
                            // only for an exact origin)
  // Heavy stills use at most all but one (pool::RenderPool::submit). One by default: each more
  // llvmpipe context kept ~75 MB that no part accounts (its shaders' code; issue 23's soak).
  int render_threads = 1;
  std::size_t memory_budget = std::size_t{2} << 30;  // bytes of data in all (see MemoryPlan)
  std::chrono::milliseconds session_ttl{30 * 60 * 1000};
  std::size_t max_sessions = 64;
  std::size_t max_body_bytes = std::size_t{1} << 20;
  std::size_t upload_quota = std::size_t{1} << 30;  // bytes of uploads/ in all (0: uploads off)
  std::size_t upload_quota_per_token = 0;  // bytes of uploads/ per editor token (0: no own limit)
  std::size_t frame_cache_bytes = std::size_t{64} << 20;
  int http_threads = 256;             // request threads: slow clients each hold one until cut off
  std::size_t max_connections = 768;  // open connections at most (all clients)
  std::size_t max_connections_per_client = 256;      // from one client address
  std::chrono::milliseconds request_timeout{30000};  // to send a whole request (headers + body)
  std::chrono::milliseconds max_frame_ms{10000};     // a frame's render time at most (then 503)
  double max_frame_samples = 0x1p34;  // a frame's pixels x samples per ray at most (then 422)
  bool log_requests = true;                          // one line per request on stderr
  std::string instance_id;  // X-Ivie-Server of every answer; empty: <hostname>-<pid>
  // Behind a balancer with peers (docs/deploy.md): an unknown session another process made is
  // 503 session_lost (its server is gone); alone, it is 404 like any unknown id.
  bool behind_balancer = false;
};

// How --memory-budget is shared out, so that everything the server holds for its clients is
// counted inside it: encoded frames (--frame-cache, at most an eighth), chain outputs and their
// gradients with the filters' idle buffers (a quarter: three sixteenths and one), GL textures
// (an eighth, estimated from what the renderers upload; with Mesa's llvmpipe they live in this
// process's memory) and resident volumes, loads in progress included (the rest).
struct MemoryPlan {
  std::size_t volumes = 0, chain = 0, scratch = 0, gl = 0, frames = 0;
};
MemoryPlan plan_memory(const Options& o);

// ivie-server's flags (without the program name) as Options; UserError names a bad flag.
// "--help" yields `help` = true.
Options parse_options(const std::vector<std::string>& args, bool* help = nullptr);
// The flags' help text.
std::string usage();

// The parts of other modules the server is built from.
struct Services {
  store::VolumeSource volumes;
  pool::WorkspaceFactory workspace;  // called once on each render thread
  pipeline::ChainRunner chain;
  // render.method "auto"'s calibration, the one `workspace` resolves auto with (frames of auto are
  // cached under its state; /healthz reports it). None: auto frames are keyed as provisional.
  std::shared_ptr<const autoselect::BackgroundCalibration> calibration;
};

class App {
 public:
  App(Options options, Services services);
  ~App();
  App(const App&) = delete;
  App& operator=(const App&) = delete;

  // Binds the listening socket; returns the port (the chosen one when Options::port is 0).
  // Throws UserError when it cannot.
  int bind();
  // Serves until stop(); then lets frames in flight finish. Call bind() first.
  void serve();
  // Stops accepting connections (thread-safe; a signal thread may call it).
  void stop();

  const Options& options() const { return options_; }
  // The token made at start (off loopback without one), or "" when none was made.
  const std::string& generated_token() const { return generated_token_; }
  // The link that opens the web client with access: http://HOST:PORT/?token=... (HOST: the
  // machine's name when listening on every address).
  std::string access_url(int port) const;
  // True once serve() accepts connections (a stop() before that would be lost).
  bool serving() const;

 private:
  // Where each member is defined, by job: app.cpp (construction, serving, the janitor, the hooks
  // and the route table), gate.cpp (exchange_token, authenticate, access_url), routes_service.cpp
  // (metrics_text, memory_parts), routes_sessions.cpp (patch_session), routes_frames.cpp
  // (serve_frame, submit_newest, serve_progressive); answers.h and detail.h hold their helpers.
  void routes();
  // A route for routes()'s table: method, pattern (a regex of the path) and handler.
  using Handler = std::function<void(const httplib::Request&, httplib::Response&)>;
  using AddRoute = std::function<void(std::string method, std::string pattern, Handler)>;
  // The route families, each adding its routes with `add` (routes_*.cpp).
  void routes_service(const AddRoute& add);   // /healthz, /metrics, /api/v1/openapi.yaml
  void routes_volumes(const AddRoute& add);   // the volume list and uploads
  void routes_frames(const AddRoute& add);    // POST /api/v1/render, a session's frame
  void routes_sessions(const AddRoute& add);  // a session's scene: create, read, patch, delete
  void routes_explore(const AddRoute& add);   // a session's histograms and slices
  // GET /?token=T: a valid token becomes a session cookie and a redirect to / (the token leaves
  // the address bar); a wrong one is 401 (a browser is sent to the client's token page).
  void exchange_token(const httplib::Request& req, httplib::Response& res);
  // Sets the request's identity (Bearer token or cookie) for an /api/ call; the refusal (401
  // no or unknown credential, 403 a viewer's upload) when there is one.
  std::optional<HttpError> authenticate(const httplib::Request& req);
  void janitor();
  std::string metrics_text();
  // What each part of the memory budget holds now and may hold (MemoryPlan), as JSON.
  nlohmann::json memory_parts();
  // Merges a partial scene (and "session" settings) into a session: PATCH and POST .../frame.
  // Applies a scene patch to session `id`; `seq`: its X-Ivie-Seq, when numbered.
  session::Snapshot patch_session(const std::string& id, nlohmann::json doc,
                                  std::optional<std::uint64_t> seq = std::nullopt);
  // The frame of `snap`'s session now (304, cached or rendered): GET and POST .../frame.
  void serve_frame(const httplib::Request& req, httplib::Response& res,
                   const session::Snapshot& snap);
  // Queues the frame `opt` asks for of session `id`'s scene as it is when the job starts, on the
  // session's pool key (a job waiting there is replaced: latest wins).
  std::shared_future<pool::Result> submit_newest(const std::string& id,
                                                 const pipeline::FrameOptions& opt, bool heavy);
  // A still asked for progressively that will take longer than about a frame: a motion frame
  // of the view at full size now (X-Ivie-Refining: 1), the still itself in the background for
  // the next request of it to join. False where the still is not expected to be slow.
  bool serve_progressive(httplib::Response& res, const session::Snapshot& snap,
                         const pipeline::FrameOptions& opt, const std::string& key);

  Options options_;
  std::string generated_token_;
  std::unique_ptr<auth::Gate> gate_;
  Services services_;
  prometheus::Registry metrics_;
  store::VolumeStore store_;
  session::SessionTable sessions_;
  pipeline::FrameService frames_;
  // Before pool_: its jobs finish (and leave it) before it goes.
  progressive::Refinements refinements_;
  pool::RenderPool pool_;
  std::unique_ptr<httplib::Server> http_;
  std::mutex janitor_mutex_;
  std::condition_variable janitor_wake_;
  bool stopping_ = false;
  std::thread janitor_;
  // The first 8 hex digits of this process's session ids (server/affinity).
  const std::string session_tag_ = affinity::random_tag();
};

}  // namespace ivie::http
