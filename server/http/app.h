// The ivie-server application: options, the services it is built from (real modules in the
// server, stand-ins in tests), and the HTTP server that routes the API (CONTRACT.md "HTTP API"
// plus docs/api.md) onto sessions, the volume store and the render pool.
// Depends on: cpp-httplib, server/{store,session,pool,pipeline,metrics,http/errors}, protocol.
#pragma once
#include <chrono>
#include <condition_variable>
#include <cstddef>
#include <filesystem>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "server/pipeline/pipeline.h"
#include "server/pool/pool.h"
#include "server/store/store.h"

namespace httplib {
class Server;
}

namespace ivie::http {

struct Options {
  std::string host = "127.0.0.1";
  int port = 8080;                  // 0: any free port (see App::bind)
  std::filesystem::path data_root;  // empty: only the demo volume
  std::filesystem::path web_root;   // empty: no static files
  std::string token;                // non-empty: /api/ calls need "Authorization: Bearer <token>"
  std::string cors_origin;          // non-empty: CORS answers for this origin ("*" allowed)
  int render_threads = 1;
  std::size_t memory_budget = std::size_t{2} << 30;  // bytes of resident volumes
  std::chrono::milliseconds session_ttl{30 * 60 * 1000};
  std::size_t max_sessions = 64;
  std::size_t max_body_bytes = std::size_t{1} << 20;
  std::size_t upload_quota = std::size_t{1} << 30;  // bytes of uploads/ in all (0: uploads off)
  std::size_t frame_cache_bytes = std::size_t{64} << 20;
  bool log_requests = true;  // one line per request on stderr
};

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

 private:
  void routes();
  void janitor();
  std::string metrics_text();

  Options options_;
  Services services_;
  prometheus::Registry metrics_;
  store::VolumeStore store_;
  session::SessionTable sessions_;
  pipeline::FrameService frames_;
  pool::RenderPool pool_;
  std::unique_ptr<httplib::Server> http_;
  std::mutex janitor_mutex_;
  std::condition_variable janitor_wake_;
  bool stopping_ = false;
  std::thread janitor_;
};

}  // namespace ivie::http
