// ivie-load's library: flags, the users (one thread and one keep-alive connection each, as a
// browser tab has), a monitor of /healthz and /metrics, and the report.
// Depends on: cpp-httplib, nlohmann-json, renderer/core (errors, numbers).
#include "tools/load/load.h"

#include <httplib.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <mutex>
#include <numeric>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include "renderer/core/errors.h"
#include "renderer/core/text.h"

namespace ivie::load {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

// A hard bound on the requests one user may send each second, whatever the server answers
// (an error answered in microseconds must not turn the tool into a flood).
constexpr double kMaxRequestsPerUserSecond = 500;
// A chain edit every this many seconds of a user's time ("now and then").
constexpr double kChainEditPeriodS = 5;
// drag-rest: a drag of this long, then a still frame and a rest until the cycle ends.
constexpr double kDragS = 2, kCycleS = 3;
// Orbit speed: degrees of azimuth per second (a quarter turn, a brisk drag).
constexpr double kDegreesPerSecond = 90;

UserError flag_error(const std::string& flag, const std::string& message) {
  return UserError("usage", flag, flag + ": " + message + " (see --help)");
}

double number_flag(const std::string& flag, const std::string& v, double lo, double hi) {
  const auto x = parse_number(v);
  if (!x || *x < lo || *x > hi)
    throw flag_error(flag, "'" + v + "' is not a number in [" + std::to_string(lo) + ", " +
                               std::to_string(hi) + "]");
  return *x;
}

bool ipv4_loopback(const std::string& h) {
  int parts[4], n = 0;
  if (std::sscanf(h.c_str(), "%d.%d.%d.%d%n", &parts[0], &parts[1], &parts[2], &parts[3], &n) !=
          4 ||
      static_cast<std::size_t>(n) != h.size())
    return false;
  for (int p : parts)
    if (p < 0 || p > 255) return false;
  return parts[0] == 127;
}

double seconds_since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

double header_number(const httplib::Response& r, const char* name) {
  const auto v = parse_number(r.get_header_value(name));
  return v ? *v : 0.0;
}

// The "error.code" of a JSON error answer ("" when the body is not one).
std::string error_code(const std::string& body) {
  const json j = json::parse(body, nullptr, false);
  if (j.is_object() && j.contains("error") && j["error"].is_object() &&
      j["error"].contains("code") && j["error"]["code"].is_string())
    return j["error"]["code"].get<std::string>();
  return "";
}

// What the users share: the target, the request budget, the colour map found in setup.
struct Shared {
  const Config& config;
  Target target;
  json colormap;
  std::atomic<long> requests_left{0};
  // A random start azimuth of this run: views never repeat those of an earlier run against the
  // same server, whose frame cache would answer them.
  double phase_deg = (std::random_device{}() % 36000) / 100.0;
};

httplib::Client make_client(const Shared& s) {
  httplib::Client c(s.target.host, s.target.port);
  c.set_keep_alive(true);
  c.set_tcp_nodelay(true);  // a PATCH is headers then body: no 40 ms Nagle/delayed-ACK stall
  c.set_connection_timeout(5, 0);
  c.set_read_timeout(30, 0);  // a frame of a loaded server, with room; never a hang
  c.set_write_timeout(10, 0);
  if (!s.config.token.empty()) c.set_bearer_token_auth(s.config.token.c_str());
  return c;
}

// One user: a session (or, for the script pattern, a batch script of stateless renders).
class User {
 public:
  User(Shared& shared, int index)
      : s_(shared),
        index_(index),
        client_(make_client(shared)),
        az0_(360.0 * index / std::max(1, shared.config.sessions) + shared.phase_deg) {
    const Config& c = s_.config;
    scene_ = {
        {"volume", {{"path", c.volume}}},
        {"camera", camera(0)},
        {"transfer", {{"chain", json::array()}, {"colormap", s_.colormap}}},
        {"image", {{"width", c.width}, {"height", c.height}, {"format", "jpeg"}, {"quality", 85}}}};
  }

  // Makes the session and draws one frame (texture uploads, the cost model's first points) so
  // the measured window holds frames only. An empty answer means success.
  std::string setup() {
    if (s_.config.pattern != Pattern::script) {
      // A few tries: a server's listen backlog may reset some of many simultaneous creates.
      for (int attempt = 0; attempt < 3 && id_.empty(); ++attempt) create();
      if (id_.empty()) return "user " + std::to_string(index_) + ": could not create a session";
    }
    step(false, Clock::time_point::max());
    ready_ = true;
    return "";
  }

  // Drives the pattern from `start` until `end`.
  void drive(Clock::time_point start, Clock::time_point end) {
    const Config& c = s_.config;
    const double period = 1.0 / c.motion_rate_hz;
    double next_edit = kChainEditPeriodS * (0.5 + 0.5 * index_ / std::max(1, c.sessions));
    auto tick_at = start;
    while (ready_ && Clock::now() < end && s_.requests_left > 0) {
      const double t = std::chrono::duration<double>(Clock::now() - start).count();
      if (c.pattern == Pattern::script) {
        step(false, end);
        continue;
      }
      if (t >= next_edit) {
        edit_chain();
        next_edit += kChainEditPeriodS;
      }
      const double in_cycle = std::fmod(t, kCycleS);
      if (c.pattern == Pattern::drag_rest && in_cycle >= kDragS) {
        step(false, end);  // the user let go: one still frame, then a rest
        const auto rest_end = start + std::chrono::duration_cast<Clock::duration>(
                                          std::chrono::duration<double>(t - in_cycle + kCycleS));
        std::this_thread::sleep_until(std::min(rest_end, end));
        tick_at = Clock::now();
        continue;
      }
      step(true, end);
      // Pace to the target rate; a late frame moves the schedule instead of bursting after it.
      tick_at += std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(period));
      const auto now = Clock::now();
      if (tick_at > now)
        std::this_thread::sleep_until(std::min(tick_at, end));
      else
        tick_at = now;
    }
  }

  // Ends the session.
  void finish() {
    if (!id_.empty()) client_.Delete(path());
  }

  SessionReport report;

 private:
  json camera(long k) const {
    // A drag: the azimuth advances at kDegreesPerSecond at the target rate, the elevation
    // wanders; irrational steps, so no view repeats and the frame cache cannot answer.
    const double az = az0_ + static_cast<double>(k) * kDegreesPerSecond / s_.config.motion_rate_hz;
    const double el = 20 + 15 * std::sin(0.0537 * static_cast<double>(k) + index_);
    return {{"azimuth_deg", std::fmod(az, 360.0)}, {"elevation_deg", el}, {"zoom", 1.0}};
  }

  std::string path() const { return "/api/v1/sessions/" + id_; }

  bool spend() { return s_.requests_left.fetch_sub(1) > 0; }

  void count_error(int status) {
    report.errors[status == 0 ? "connection" : std::to_string(status)] += 1;
  }

  // POSTs the scene this user holds; on success the session id is the new one.
  bool create() {
    if (!spend()) return false;
    auto r = client_.Post("/api/v1/sessions", scene_.dump(), "application/json");
    if (!r || r->status != 201) {
      count_error(r ? r->status : 0);
      if (r && r->status == 503) std::this_thread::sleep_for(std::chrono::milliseconds(500));
      return false;
    }
    const json j = json::parse(r->body, nullptr, false);
    if (!j.is_object() || !j.contains("id") || !j["id"].is_string()) {
      count_error(r->status);
      return false;
    }
    id_ = j["id"].get<std::string>();
    report.ids.push_back(id_);
    return true;
  }

  // A session answer that means the session is gone: its server died (the balancer's 502/503
  // session_lost), restarted, or forgot it (404). The user makes it again from its scene.
  bool lost(const httplib::Result& r) const {
    if (!r) return false;
    if (r->status == 502) return true;
    const std::string code = error_code(r->body);
    return (r->status == 503 && code == "session_lost") ||
           (r->status == 404 && (code == "not_found" || code == "session_lost"));
  }

  void recover() {
    id_.clear();
    if (create()) {
      ++report.recreated;
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(200));  // nobody answers yet
    }
  }

  // Keeps the scene a lost session is recreated from up to date.
  void remember(const json& part) {
    for (auto it = part.begin(); it != part.end(); ++it) scene_[it.key()] = *it;
  }

  void patch(const json& part) {
    remember(part);
    if (id_.empty() || !spend()) return;
    const auto t0 = Clock::now();
    auto r = client_.Patch(path(), part.dump(), "application/json");
    if (r && r->status == 200) {
      report.patch_ms.push_back(seconds_since(t0) * 1e3);
    } else {
      count_error(r ? r->status : 0);
      if (lost(r)) recover();
    }
  }

  void edit_chain() {
    // A Gaussian whose width the user tweaks: each edit a new chain output to compute.
    ++edits_;
    const double sigma = 0.5 + 0.25 * (edits_ % 4);
    patch({{"transfer",
            {{"chain", json::array({{{"op", "gaussian"}, {"sigma", {sigma, sigma, sigma}}}})},
             {"colormap", s_.colormap}}}});
  }

  // One frame: a motion frame of a new view (the web client's one round trip: POST .../frame with
  // the camera as the body), a still frame of the current view, or a script's render of a new
  // view; counted when it completes before `end`.
  void step(bool motion, Clock::time_point end) {
    if (s_.config.pattern == Pattern::script) {
      if (!spend()) return;
      scene_["camera"] = camera(ticks_++);
      const auto t0 = Clock::now();
      take(client_.Post("/api/v1/render", scene_.dump(), "application/json"), motion, t0, end);
    } else {
      if (id_.empty()) return recover();
      if (!spend()) return;
      const auto t0 = Clock::now();
      if (motion) {
        const json part = {{"camera", camera(ticks_++)}};
        remember(part);
        take(client_.Post(path() + "/frame?motion=1", part.dump(), "application/json"), true, t0,
             end);
      } else {
        take(client_.Get(path() + "/frame?motion=0"), false, t0, end);
      }
    }
  }

  // Records a frame answer sent at `t0`.
  void take(const httplib::Result& r, bool motion, Clock::time_point t0, Clock::time_point end) {
    const double ms = seconds_since(t0) * 1e3;
    if (!r || r->status != 200) {
      count_error(r ? r->status : 0);
      if (lost(r)) recover();
      if (!r) std::this_thread::sleep_for(std::chrono::milliseconds(100));
      return;
    }
    if (Clock::now() > end) return;
    Frame f;
    f.motion = motion;
    f.ms = ms;
    f.bytes = static_cast<double>(r->body.size());
    f.scale = header_number(*r, "X-Ivie-Scale");
    f.slices = header_number(*r, "X-Ivie-Slices");
    f.render_ms = header_number(*r, "X-Ivie-Render-Ms");
    f.cached = r->get_header_value("X-Ivie-Frame-Source") == "cache";
    report.frames.push_back(f);
    const std::string server = r->get_header_value("X-Ivie-Server");
    if (!server.empty() &&
        std::find(report.servers.begin(), report.servers.end(), server) == report.servers.end())
      report.servers.push_back(server);
  }

  Shared& s_;
  int index_;
  httplib::Client client_;
  double az0_;
  json scene_;
  std::string id_;
  long ticks_ = 0;
  int edits_ = 0;
  bool ready_ = false;  // setup() succeeded
};

// The colour map of the run: a ramp over the volume's range, found from a probe session's
// histogram (so any volume gets a sensible image). Throws UserError when the volume is unusable.
json probe_colormap(Shared& s) {
  httplib::Client c = make_client(s);
  const json scene = {{"volume", {{"path", s.config.volume}}}};
  auto r = c.Post("/api/v1/sessions", scene.dump(), "application/json");
  if (!r)
    throw UserError(
        "unavailable", "--url",
        "--url: no answer from " + s.config.url + " (" + httplib::to_string(r.error()) + ")");
  if (r->status != 201)
    throw UserError("bad_request", "--volume",
                    "the server refused a session of --volume " + s.config.volume + ": " +
                        std::to_string(r->status) + " " + r->body);
  const std::string id = json::parse(r->body).at("id").get<std::string>();
  auto h = c.Get("/api/v1/sessions/" + id + "/histogram?bins=16");
  c.Delete("/api/v1/sessions/" + id);
  if (!h || h->status != 200)
    throw UserError("bad_request", "--volume", "no histogram of --volume " + s.config.volume);
  const json j = json::parse(h->body);
  const double lo = j.at("lo").get<double>(), hi = std::max(j.at("hi").get<double>(), lo + 1);
  // The shape of bench_server's embryo map (20, 80, 197 of 0..255), over [lo, hi].
  auto at = [&](double f) { return lo + f * (hi - lo); };
  return json::array(
      {{at(0.08), 0, 0, 0, 0}, {at(0.31), 0.9, 0.6, 0.4, 0.05}, {at(0.77), 1, 1, 1, 0.5}});
}

// The server's /metrics and its X-Ivie-Server ("" when absent).
std::pair<std::map<std::string, double>, std::string> scrape(httplib::Client& c) {
  auto r = c.Get("/metrics");
  if (!r || r->status != 200) return {};
  return {parse_metrics(r->body), r->get_header_value("X-Ivie-Server")};
}

json latency_json(std::vector<double> ms) {
  return {{"frames", ms.size()},
          {"p50_ms", percentile(ms, 50)},
          {"p95_ms", percentile(ms, 95)},
          {"p99_ms", percentile(ms, 99)}};
}

std::vector<double> frame_ms(const std::vector<Frame>& frames, int motion) {
  std::vector<double> v;
  for (const auto& f : frames)
    if (motion < 0 || f.motion == (motion == 1)) v.push_back(f.ms);
  return v;
}

double mean(const std::vector<double>& v) {
  return v.empty() ? 0.0 : std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
}

const char* pattern_name(Pattern p) {
  return p == Pattern::orbit ? "orbit" : p == Pattern::drag_rest ? "drag-rest" : "script";
}

// A frame's server figures come from motion frames when the pattern has any.
std::vector<Frame> figure_frames(const std::vector<Frame>& frames) {
  std::vector<Frame> motion;
  for (const auto& f : frames)
    if (f.motion) motion.push_back(f);
  return motion.empty() ? frames : motion;
}

json session_json(const SessionReport& s, double elapsed) {
  const auto figures = figure_frames(s.frames);
  std::vector<double> scale, slices, render, bytes;
  int cached = 0;
  for (const auto& f : figures) {
    scale.push_back(f.scale);
    slices.push_back(f.slices);
    render.push_back(f.render_ms);
  }
  for (const auto& f : s.frames) {
    bytes.push_back(f.bytes);
    cached += f.cached ? 1 : 0;
  }
  int errors = 0;
  for (const auto& [status, n] : s.errors) errors += n;
  const auto all = frame_ms(s.frames, -1);
  return {
      {"ids", s.ids},
      {"servers", s.servers},
      {"frames", s.frames.size()},
      {"fps", elapsed > 0 ? static_cast<double>(s.frames.size()) / elapsed : 0.0},
      {"p50_ms", percentile(all, 50)},
      {"p95_ms", percentile(all, 95)},
      {"p99_ms", percentile(all, 99)},
      {"motion", latency_json(frame_ms(s.frames, 1))},
      {"still", latency_json(frame_ms(s.frames, 0))},
      {"patch_p50_ms", percentile(s.patch_ms, 50)},
      {"bytes_per_frame", mean(bytes)},
      {"scale", mean(scale)},
      {"slices", percentile(slices, 50)},
      {"render_ms_p50", percentile(render, 50)},
      {"cache_fraction", s.frames.empty() ? 0.0 : cached / static_cast<double>(s.frames.size())},
      {"errors", errors},
      {"errors_by_status", s.errors},
      {"recreated", s.recreated}};
}

}  // namespace

Target parse_url(const std::string& url) {
  const std::string scheme = "http://";
  if (url.rfind(scheme, 0) != 0)
    throw flag_error("--url", "'" + url + "' must start with http:// (https is not supported)");
  std::string rest = url.substr(scheme.size());
  if (!rest.empty() && rest.back() == '/') rest.pop_back();
  if (rest.find('/') != std::string::npos)
    throw flag_error("--url", "'" + url + "': give the server's root, http://host:port");
  Target t;
  std::string port;
  if (!rest.empty() && rest.front() == '[') {  // [::1]:8080
    const auto close = rest.find(']');
    if (close == std::string::npos) throw flag_error("--url", "'" + url + "': unclosed [");
    t.host = rest.substr(1, close - 1);
    if (close + 1 < rest.size()) {
      if (rest[close + 1] != ':') throw flag_error("--url", "'" + url + "': bad port");
      port = rest.substr(close + 2);
    }
  } else {
    const auto colon = rest.find(':');
    t.host = rest.substr(0, colon);
    if (colon != std::string::npos) port = rest.substr(colon + 1);
  }
  if (t.host.empty()) throw flag_error("--url", "'" + url + "' names no host");
  if (!port.empty()) t.port = static_cast<int>(number_flag("--url", port, 1, 65535));
  t.loopback = t.host == "localhost" || t.host == "::1" || ipv4_loopback(t.host);
  return t;
}

std::string usage() {
  return R"(ivie-load: many concurrent users of an ivie-server, and what they saw
  --url URL             the server (or balancer), http://host:port (http://127.0.0.1:8080)
  --sessions N          concurrent users, 1..256 (1)
  --duration S          seconds of measured load, 0.5..3600 (10)
  --size WxH            frame size (512x512)
  --volume NAME         volume of every session, as the server names it (demo)
  --pattern P           orbit: motion frames at --motion-rate, a chain edit every 5 s;
                        drag-rest: 2 s drags, then a still frame and a rest (3 s cycles);
                        script: back-to-back POST /api/v1/render stills, as batch scripts do
                        (orbit)
  --motion-rate HZ      motion frames a session asks for each second, at most (30)
  --token T             send "Authorization: Bearer T"
  --json OUT.json       write the report as JSON too
  --allow-remote        allow a target that is not a loopback address
A lost session (502, 503 session_lost, 404) is made again from the scene the user holds.
)";
}

Config parse_args(const std::vector<std::string>& args, bool* help) {
  Config c;
  using Setter = std::function<void(const std::string&, const std::string&)>;
  const std::map<std::string, Setter> flags = {
      {"--url", [&](auto&, auto& v) { c.url = v; }},
      {"--sessions",
       [&](auto& f, auto& v) {
         const double n = number_flag(f, v, 1, 256);
         if (n != std::floor(n)) throw flag_error(f, "must be a whole number");
         c.sessions = static_cast<int>(n);
       }},
      {"--duration", [&](auto& f, auto& v) { c.duration_s = number_flag(f, v, 0.5, 3600); }},
      {"--size",
       [&](auto& f, auto& v) {
         const auto x = v.find('x');
         if (x == std::string::npos) throw flag_error(f, "'" + v + "' is not WxH");
         c.width = static_cast<int>(number_flag(f, v.substr(0, x), 16, 4096));
         c.height = static_cast<int>(number_flag(f, v.substr(x + 1), 16, 4096));
       }},
      {"--volume", [&](auto&, auto& v) { c.volume = v; }},
      {"--pattern",
       [&](auto& f, auto& v) {
         if (v == "orbit")
           c.pattern = Pattern::orbit;
         else if (v == "drag-rest")
           c.pattern = Pattern::drag_rest;
         else if (v == "script")
           c.pattern = Pattern::script;
         else
           throw flag_error(f, "'" + v + "' is not orbit, drag-rest or script");
       }},
      {"--motion-rate", [&](auto& f, auto& v) { c.motion_rate_hz = number_flag(f, v, 0.1, 240); }},
      {"--token", [&](auto&, auto& v) { c.token = v; }},
      {"--json", [&](auto&, auto& v) { c.json_out = v; }},
  };
  for (std::size_t i = 0; i < args.size(); ++i) {
    std::string flag = args[i], value;
    if (flag == "--help" || flag == "-h") {
      if (help) *help = true;
      continue;
    }
    if (flag == "--allow-remote") {
      c.allow_remote = true;
      continue;
    }
    if (const auto eq = flag.find('='); eq != std::string::npos) {
      value = flag.substr(eq + 1);
      flag = flag.substr(0, eq);
    } else if (flags.count(flag)) {
      if (i + 1 >= args.size()) throw flag_error(flag, "needs a value");
      value = args[++i];
    }
    const auto it = flags.find(flag);
    if (it == flags.end()) throw flag_error(flag, "unknown flag");
    it->second(flag, value);
  }
  parse_url(c.url);  // a bad URL is a usage error before anything runs
  return c;
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  // Nearest rank: the smallest value with at least p% of the values at or below it.
  const auto rank = static_cast<std::size_t>(std::ceil(p / 100.0 * static_cast<double>(v.size())));
  return v[std::clamp<std::size_t>(rank, 1, v.size()) - 1];
}

std::map<std::string, double> parse_metrics(const std::string& text) {
  std::map<std::string, double> out;
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    if (line.empty() || line[0] == '#') continue;
    const auto name_end = line.find_first_of("{ ");
    const auto value_at = line.rfind(' ');
    if (name_end == std::string::npos || value_at == std::string::npos) continue;
    const std::string name = line.substr(0, name_end);
    if (name.size() > 7 && name.compare(name.size() - 7, 7, "_bucket") == 0) continue;
    if (const auto v = parse_number(line.substr(value_at + 1))) out[name] += *v;
  }
  return out;
}

Report run(const Config& c) {
  Shared s{c, parse_url(c.url), json(), {}};
  if (!s.target.loopback && !c.allow_remote)
    throw UserError("usage", "--url",
                    "--url: " + s.target.host +
                        " is not a loopback address; give --allow-remote to load another machine");
  s.requests_left = static_cast<long>(c.sessions * (c.duration_s + 10) * kMaxRequestsPerUserSecond);
  s.colormap = probe_colormap(s);

  Report report;
  report.config = c;
  std::vector<std::unique_ptr<User>> users;
  for (int i = 0; i < c.sessions; ++i) users.push_back(std::make_unique<User>(s, i));
  // Setup in parallel, as many users arriving at once do.
  std::vector<std::string> setup(users.size());
  {
    std::vector<std::thread> threads;
    for (std::size_t i = 0; i < users.size(); ++i)
      threads.emplace_back([&, i] { setup[i] = users[i]->setup(); });
    for (auto& t : threads) t.join();
  }
  for (const auto& e : setup)
    if (!e.empty()) report.setup_errors.push_back(e);
  for (auto& u : users) u->report = {u->report.ids, {}, {}, {}, {}, 0};  // warm-up not counted

  httplib::Client monitor = make_client(s);
  monitor.set_read_timeout(10, 0);
  const auto before = scrape(monitor);
  const auto start = Clock::now();
  const auto end = start + std::chrono::duration_cast<Clock::duration>(
                               std::chrono::duration<double>(c.duration_s));
  std::vector<std::thread> threads;
  for (auto& u : users) threads.emplace_back([&, p = u.get()] { p->drive(start, end); });
  // The monitor: /healthz latency and the render queue once a second, as a load balancer's
  // health check and a Prometheus scrape would see them.
  for (auto next = start + std::chrono::seconds(1); next < end; next += std::chrono::seconds(1)) {
    std::this_thread::sleep_until(next);
    const auto t0 = Clock::now();
    auto h = monitor.Get("/healthz");
    if (h && h->status == 200)
      report.healthz_ms.push_back(seconds_since(t0) * 1e3);
    else
      ++report.healthz_failures;
    const auto m = scrape(monitor).first;
    if (auto it = m.find("ivie_render_queue"); it != m.end())
      report.render_queue_max = std::max(report.render_queue_max, it->second);
  }
  for (auto& t : threads) t.join();
  report.elapsed_s = c.duration_s;
  const auto after = scrape(monitor);
  // Counters of one server: only when the same instance answered both scrapes.
  if (after.second == before.second)
    for (const auto& [name, v] : after.first)
      if (name.size() > 6 && name.compare(name.size() - 6, 6, "_total") == 0)
        report.metrics_delta[name] = v - (before.first.count(name) ? before.first.at(name) : 0.0);
  for (auto& u : users) {
    u->finish();
    report.sessions.push_back(std::move(u->report));
  }
  return report;
}

json to_json(const Report& r) {
  const Config& c = r.config;
  json sessions = json::array();
  std::vector<double> fps, motion, still, bytes;
  std::map<std::string, int> errors;
  int recreated = 0, error_count = 0;
  for (const auto& s : r.sessions) {
    sessions.push_back(session_json(s, r.elapsed_s));
    fps.push_back(sessions.back()["fps"].get<double>());
    for (const auto& f : s.frames) {
      (f.motion ? motion : still).push_back(f.ms);
      bytes.push_back(f.bytes);
    }
    for (const auto& [status, n] : s.errors) {
      errors[status] += n;
      error_count += n;
    }
    recreated += s.recreated;
  }
  const double fps_min = fps.empty() ? 0 : *std::min_element(fps.begin(), fps.end());
  const double fps_max = fps.empty() ? 0 : *std::max_element(fps.begin(), fps.end());
  return {{"config",
           {{"url", c.url},
            {"sessions", c.sessions},
            {"duration_s", c.duration_s},
            {"size", std::to_string(c.width) + "x" + std::to_string(c.height)},
            {"volume", c.volume},
            {"pattern", pattern_name(c.pattern)},
            {"motion_rate_hz", c.motion_rate_hz}}},
          {"sessions", sessions},
          {"fps_total", std::accumulate(fps.begin(), fps.end(), 0.0)},
          {"fps_mean", mean(fps)},
          {"fps_min", fps_min},
          {"fps_max", fps_max},
          {"fairness", fps_max > 0 ? fps_min / fps_max : 0.0},
          {"motion", latency_json(motion)},
          {"still", latency_json(still)},
          {"bytes_per_frame", mean(bytes)},
          {"errors", error_count},
          {"errors_by_status", errors},
          {"recreated", recreated},
          {"healthz",
           {{"probes", r.healthz_ms.size() + static_cast<std::size_t>(r.healthz_failures)},
            {"p50_ms", percentile(r.healthz_ms, 50)},
            {"max_ms", percentile(r.healthz_ms, 100)},
            {"failures", r.healthz_failures}}},
          {"render_queue_max", r.render_queue_max},
          {"server_metrics", r.metrics_delta},
          {"setup_errors", r.setup_errors}};
}

std::string table(const Report& r) {
  const json j = to_json(r);
  std::ostringstream o;
  char line[512];
  std::snprintf(line, sizeof line,
                "ivie-load: %d sessions x %.1f s, %s, %s, volume %s, motion rate %.1f Hz\n",
                r.config.sessions, r.elapsed_s, j["config"]["size"].get<std::string>().c_str(),
                pattern_name(r.config.pattern), r.config.volume.c_str(), r.config.motion_rate_hz);
  o << line;
  std::snprintf(line, sizeof line, "%4s %-10s %6s %6s %23s %23s %7s %6s %6s %6s %4s\n", "#",
                "server", "frames", "fps", "motion p50/p95/p99 ms", "still p50/p95/p99 ms", "KB",
                "scale", "slices", "cache", "err");
  o << line;
  for (std::size_t i = 0; i < j["sessions"].size(); ++i) {
    const json& s = j["sessions"][i];
    const std::string server = s["servers"].empty() ? "-" : s["servers"].back().get<std::string>();
    auto lat = [](const json& l) {
      char b[64];
      std::snprintf(b, sizeof b, "%.0f/%.0f/%.0f", l["p50_ms"].get<double>(),
                    l["p95_ms"].get<double>(), l["p99_ms"].get<double>());
      return std::string(b);
    };
    std::snprintf(
        line, sizeof line, "%4zu %-10.10s %6d %6.1f %23s %23s %7.1f %6.3f %6.0f %6.2f %4d\n", i,
        server.c_str(), s["frames"].get<int>(), s["fps"].get<double>(), lat(s["motion"]).c_str(),
        lat(s["still"]).c_str(), s["bytes_per_frame"].get<double>() / 1024,
        s["scale"].get<double>(), s["slices"].get<double>(), s["cache_fraction"].get<double>(),
        s["errors"].get<int>());
    o << line;
  }
  std::snprintf(line, sizeof line,
                "frames/s: total %.1f, per session mean %.2f, min %.2f, max %.2f, fairness "
                "(min/max) %.2f\n",
                j["fps_total"].get<double>(), j["fps_mean"].get<double>(),
                j["fps_min"].get<double>(), j["fps_max"].get<double>(),
                j["fairness"].get<double>());
  o << line;
  std::snprintf(line, sizeof line,
                "latency: motion p50 %.0f p95 %.0f p99 %.0f ms (%d frames), still p50 %.0f p95 "
                "%.0f p99 %.0f ms (%d frames); %.1f KB a frame\n",
                j["motion"]["p50_ms"].get<double>(), j["motion"]["p95_ms"].get<double>(),
                j["motion"]["p99_ms"].get<double>(), j["motion"]["frames"].get<int>(),
                j["still"]["p50_ms"].get<double>(), j["still"]["p95_ms"].get<double>(),
                j["still"]["p99_ms"].get<double>(), j["still"]["frames"].get<int>(),
                j["bytes_per_frame"].get<double>() / 1024);
  o << line;
  std::snprintf(line, sizeof line,
                "server: /healthz p50 %.0f ms, max %.0f ms, %d failed; render queue max %.0f; "
                "errors %d %s; sessions recreated %d\n",
                j["healthz"]["p50_ms"].get<double>(), j["healthz"]["max_ms"].get<double>(),
                j["healthz"]["failures"].get<int>(), j["render_queue_max"].get<double>(),
                j["errors"].get<int>(), j["errors_by_status"].dump().c_str(),
                j["recreated"].get<int>());
  o << line;
  for (const auto& e : r.setup_errors) o << "setup: " << e << "\n";
  return o.str();
}

}  // namespace ivie::load
