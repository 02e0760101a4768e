// ivie-server's command-line flags. Depends on: renderer/core (errors).
#include <algorithm>
#include <cmath>
#include <functional>
#include <map>

#include "renderer/core/errors.h"
#include "renderer/core/text.h"
#include "server/http/app.h"

namespace ivie::http {

namespace {
double number_flag(const std::string& flag, const std::string& v, double lo, double hi) {
  const auto x = parse_number(v);
  if (!x || *x < lo || *x > hi)
    throw UserError("invalid_field", flag,
                    flag + ": '" + v + "' is not a number in the allowed range");
  return *x;
}

// "512M", "2G", "1048576": bytes.
std::size_t bytes_flag(const std::string& flag, std::string v) {
  double unit = 1;
  if (!v.empty()) {
    const char u = static_cast<char>(std::toupper(static_cast<unsigned char>(v.back())));
    const std::map<char, double> units = {{'K', 1024.0}, {'M', 1048576.0}, {'G', 1073741824.0}};
    if (auto it = units.find(u); it != units.end()) {
      unit = it->second;
      v.pop_back();
    }
  }
  return static_cast<std::size_t>(number_flag(flag, v, 0, 1e15) * unit);
}
}  // namespace

MemoryPlan plan_memory(const Options& o) {
  MemoryPlan p;
  p.frames = std::min(o.frame_cache_bytes, o.memory_budget / 8);
  p.scratch = o.memory_budget / 16;  // the filters' recycled buffers (renderer/filters/scratch.h)
  p.chain = o.memory_budget / 4 - p.scratch;
  p.gl = o.memory_budget / 8;
  p.volumes = o.memory_budget - p.frames - p.chain - p.scratch - p.gl;
  return p;
}

std::string usage() {
  return R"(ivie-server: the IVIE remote volume-rendering server
  --host ADDR            address to listen on (127.0.0.1)
  --port N               port (8080; 0 = any free port)
  --data-root DIR        folder of volumes; names resolve inside it (none: only "demo")
  --web-root DIR         folder served at / (default: web_client next to the binary or in the source tree)
  --render-threads N     render threads, one GL context each (1); with 2 or more a heavy still,
                         such as a 4096² frame, never holds up the small frames of other sessions
  --memory-budget SIZE   bytes of data held in all, e.g. 512M, 2G (2G): volumes, chain
                         outputs (3/16) and the filters' idle buffers (1/16), GL textures (1/8),
                         encoded frames (--frame-cache, <= 1/8)
  --session-ttl SECONDS  idle time after which a session ends (1800)
  --max-sessions N       open sessions at most; beyond: 503 (64)
  --max-body SIZE        largest request body (1M); uploads are bounded by the quota instead
  --upload-quota SIZE    bytes that uploaded volumes (DATA-ROOT/uploads) may take in all (1G; 0 = no uploads)
  --frame-cache SIZE     bytes of encoded frames kept (64M; at most 1/8 of the memory budget)
  --http-threads N       request threads (256)
  --max-connections N    open connections at most (768)
  --max-connections-per-client N   open connections from one address at most (256)
  --request-timeout S    seconds a client has to send a whole request (30)
  --max-frame-ms MS      a frame that renders longer is stopped: 503 (10000)
  --max-frame-samples N  a frame of more samples (pixels x samples per ray) is refused: 422
                         (1.7e10, a 4096² image through 1024 samples a ray; 0 = no limit)
  --token T              a viewer token: /api/ calls need it (Authorization: Bearer T, or the
                         cookie a browser gets from /?token=T); viewers render and explore
  --upload-token T       an editor token: also uploads volumes
  --token-file FILE      tokens one a line: "TOKEN", "viewer TOKEN" or "editor TOKEN"
  --upload-quota-per-token SIZE   bytes each editor token's uploads may take (0 = only --upload-quota)
  --no-auth              listen beyond loopback without a token (by default such a server makes
                         one and prints its link; loopback stays open unless a token is given)
  --behind-tls           a TLS proxy is in front: session cookies are Secure
  --cookie-ttl SECONDS   how long a browser's session cookie lasts (43200)
  --cors-origin ORIGIN   answer CORS requests from ORIGIN (off; credentials for an exact origin only)
  --instance-id NAME     names this server in X-Ivie-Server on every answer (<hostname>-<pid>)
  --behind-balancer      one of several servers behind a session-affine balancer: an unknown
                         session made by another process is 503 session_lost, not 404
  --quiet                no per-request log lines
)";
}

Options parse_options(const std::vector<std::string>& args, bool* help) {
  Options o;
  using Setter = std::function<void(const std::string&, const std::string&)>;
  const std::map<std::string, Setter> flags = {
      {"--host", [&](auto&, auto& v) { o.host = v; }},
      {"--port", [&](auto& f, auto& v) { o.port = static_cast<int>(number_flag(f, v, 0, 65535)); }},
      {"--data-root", [&](auto&, auto& v) { o.data_root = v; }},
      {"--web-root", [&](auto&, auto& v) { o.web_root = v; }},
      {"--render-threads",
       [&](auto& f, auto& v) { o.render_threads = static_cast<int>(number_flag(f, v, 1, 64)); }},
      {"--memory-budget", [&](auto& f, auto& v) { o.memory_budget = bytes_flag(f, v); }},
      {"--session-ttl",
       [&](auto& f, auto& v) {
         o.session_ttl =
             std::chrono::milliseconds(std::llround(number_flag(f, v, 0.001, 1e7) * 1000));
       }},
      {"--max-sessions",
       [&](auto& f, auto& v) {
         o.max_sessions = static_cast<std::size_t>(number_flag(f, v, 1, 1e6));
       }},
      {"--max-body", [&](auto& f, auto& v) { o.max_body_bytes = bytes_flag(f, v); }},
      {"--upload-quota", [&](auto& f, auto& v) { o.upload_quota = bytes_flag(f, v); }},
      {"--frame-cache", [&](auto& f, auto& v) { o.frame_cache_bytes = bytes_flag(f, v); }},
      {"--http-threads",
       [&](auto& f, auto& v) { o.http_threads = static_cast<int>(number_flag(f, v, 4, 1000)); }},
      {"--max-connections",
       [&](auto& f, auto& v) {
         // The library waits on sockets with select(): descriptors stay below 1024.
         o.max_connections = static_cast<std::size_t>(number_flag(f, v, 1, 900));
       }},
      {"--max-connections-per-client",
       [&](auto& f, auto& v) {
         o.max_connections_per_client = static_cast<std::size_t>(number_flag(f, v, 1, 900));
       }},
      {"--request-timeout",
       [&](auto& f, auto& v) {
         o.request_timeout =
             std::chrono::milliseconds(std::llround(number_flag(f, v, 0.1, 86400) * 1000));
       }},
      {"--max-frame-ms",
       [&](auto& f, auto& v) {
         o.max_frame_ms = std::chrono::milliseconds(std::llround(number_flag(f, v, 10, 3.6e6)));
       }},
      {"--max-frame-samples",
       [&](auto& f, auto& v) { o.max_frame_samples = number_flag(f, v, 0, 1e18); }},
      {"--token", [&](auto&, auto& v) { o.token = v; }},
      {"--upload-token", [&](auto&, auto& v) { o.upload_token = v; }},
      {"--token-file", [&](auto&, auto& v) { o.token_file = v; }},
      {"--upload-quota-per-token",
       [&](auto& f, auto& v) { o.upload_quota_per_token = bytes_flag(f, v); }},
      {"--cookie-ttl",
       [&](auto& f, auto& v) {
         o.cookie_ttl = std::chrono::seconds(std::llround(number_flag(f, v, 1, 3.2e7)));
       }},
      {"--cors-origin", [&](auto&, auto& v) { o.cors_origin = v; }},
      {"--instance-id", [&](auto&, auto& v) { o.instance_id = v; }},
  };
  // Switches: no value follows.
  const std::map<std::string, bool*> switches = {{"--no-auth", &o.no_auth},
                                                 {"--behind-tls", &o.behind_tls},
                                                 {"--behind-balancer", &o.behind_balancer}};
  for (std::size_t i = 0; i < args.size(); ++i) {
    std::string flag = args[i], value;
    if (flag == "--help" || flag == "-h") {
      if (help) *help = true;
      continue;
    }
    if (flag == "--quiet") {
      o.log_requests = false;
      continue;
    }
    if (const auto sw = switches.find(flag); sw != switches.end()) {
      *sw->second = true;
      continue;
    }
    if (const auto eq = flag.find('='); eq != std::string::npos) {
      value = flag.substr(eq + 1);
      flag = flag.substr(0, eq);
    } else if (i + 1 < args.size()) {
      value = args[++i];
    } else if (flags.count(flag)) {
      throw UserError("invalid_field", flag, flag + ": needs a value");
    }
    const auto it = flags.find(flag);
    if (it == flags.end())
      throw UserError("invalid_field", flag, flag + ": unknown flag (see --help)");
    it->second(flag, value);
  }
  return o;
}

}  // namespace ivie::http
