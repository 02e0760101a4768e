// ivie-server: parses flags, builds the server from the real modules, serves until SIGTERM or
// SIGINT (then stops accepting and lets frames in flight finish). Depends on: server/http,
// server/methods, server/store, server/pipeline, renderer/filters.
#include <malloc.h>
#include <pthread.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <thread>

#include "renderer/core/errors.h"
#include "server/http/app.h"
#include "server/methods/methods.h"

namespace fs = std::filesystem;

namespace {
// web_client installed next to the binary, else the source tree's (a build-tree run).
fs::path default_web_root(const char* argv0) {
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  const fs::path dir = ec ? fs::path(argv0).parent_path() : exe.parent_path();
  for (const fs::path& p : {dir / "web_client", dir / "../share/ivie/web_client",
                            fs::path(IVIE_SOURCE_ROOT) / "web_client"})
    if (fs::is_regular_file(p / "index.html", ec)) return p;
  return {};
}
}  // namespace

int main(int argc, char** argv) {
  try {
    bool help = false;
    ivie::http::Options options = ivie::http::parse_options({argv + 1, argv + argc}, &help);
    if (help) {
      std::cout << ivie::http::usage();
      return 0;
    }
    if (options.web_root.empty()) options.web_root = default_web_root(argv[0]);
    // Hundreds of request threads would each get a malloc arena (8 per core): few arenas keep
    // freed memory reusable across threads, so resident memory follows what is really held.
    mallopt(M_ARENA_MAX, 4);

    // Signals go to one thread that asks the server to stop: every other thread blocks them.
    sigset_t signals;
    sigemptyset(&signals);
    sigaddset(&signals, SIGINT);
    sigaddset(&signals, SIGTERM);
    pthread_sigmask(SIG_BLOCK, &signals, nullptr);

    // "auto"'s calibration starts now, beside the server: frames never wait for it (until it is
    // ready, auto is provisional; /healthz says which).
    const auto calibration =
        std::make_shared<ivie::autoselect::BackgroundCalibration>(ivie::gl::Backend::automatic);
    calibration->start();
    ivie::http::Services services{
        ivie::store::default_source(),
        ivie::methods::workspace_factory(
            ivie::gl::Backend::automatic,
            ivie::http::plan_memory(options).gl / static_cast<std::size_t>(options.render_threads),
            calibration),
        ivie::pipeline::evaluator_runner(std::make_shared<ivie::filters::ChainEvaluator>(
            ivie::http::plan_memory(options).chain)),
        calibration};
    ivie::http::App app(options, std::move(services));
    const int port = app.bind();
    std::fprintf(stderr, "ivie-server: listening on http://%s:%d/ (data root: %s, web root: %s)\n",
                 options.host.c_str(), port,
                 options.data_root.empty() ? "none" : options.data_root.c_str(),
                 options.web_root.empty() ? "none" : options.web_root.c_str());
    // Who may use it (docs/security.md). The generated token goes to stdout only, as one line a
    // user can open; the log (stderr) never holds a token.
    if (!app.generated_token().empty()) {
      std::fprintf(stderr,
                   "ivie-server: listening beyond loopback, so a token is required: the link is on "
                   "standard output\n");
      std::printf("ivie-server: open %s\n", app.access_url(port).c_str());
      std::fflush(stdout);
    } else if (options.no_auth && !ivie::auth::loopback(options.host)) {
      std::fprintf(stderr,
                   "ivie-server: --no-auth: anyone who can reach %s:%d can use this server\n",
                   options.host.c_str(), port);
    } else if (options.token.empty() && options.upload_token.empty() &&
               options.token_file.empty()) {
      std::fprintf(stderr, "ivie-server: loopback only, no token: open to this machine's users\n");
    } else {
      std::fprintf(stderr, "ivie-server: a token is required (open %s?token=TOKEN)\n",
                   app.access_url(port).c_str());
    }
    std::thread waiter([&] {
      int sig = 0;
      sigwait(&signals, &sig);
      std::fprintf(stderr, "ivie-server: signal %d, finishing frames in flight\n", sig);
      app.stop();
    });
    app.serve();
    // serve() also returns if the listener fails: wake the waiter so it can be joined.
    pthread_kill(waiter.native_handle(), SIGTERM);
    waiter.join();
    std::fprintf(stderr, "ivie-server: stopped\n");
    return 0;
  } catch (const ivie::UserError& e) {
    std::fprintf(stderr, "ivie-server: %s\n", e.what());
    return 2;
  }
}
