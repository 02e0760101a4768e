// ivie-load's library: N concurrent users of an ivie-server (sessions that orbit or drag with
// motion frames, rest for still frames and edit the chain, or batch scripts of stateless renders),
// bounded in count and time, and the report of what they saw (frames/s, latency percentiles,
// bytes, render scale and slices, errors, fairness, the server's own figures).
// Depends on: cpp-httplib, nlohmann-json, renderer/core (errors, numbers).
#pragma once
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace ivie::load {

enum class Pattern { orbit, drag_rest, script };

// Where the load goes: an http:// URL's host and port.
struct Target {
  std::string host;
  int port = 80;
  bool loopback = false;  // 127.0.0.0/8, ::1 or localhost
};

struct Config {
  std::string url = "http://127.0.0.1:8080";
  int sessions = 1;
  double duration_s = 10;
  int width = 512, height = 512;
  std::string volume = "demo";
  Pattern pattern = Pattern::orbit;
  double motion_rate_hz = 30;  // motion frames a session asks for each second, at most
  std::string token;           // sent as "Authorization: Bearer <token>" when not empty
  bool allow_remote = false;   // without it only loopback targets are accepted
  std::string json_out;        // where --json writes the report (empty: nowhere)
};

// "http://host:port" (a trailing "/" allowed) as a Target; UserError naming "--url" otherwise.
Target parse_url(const std::string& url);
// ivie-load's flags (without the program name); UserError names a bad flag. "--help" sets *help.
Config parse_args(const std::vector<std::string>& args, bool* help = nullptr);
// The flags' help text.
std::string usage();

// The p-th percentile (0..100, nearest rank) of `v`; 0 for an empty list.
double percentile(std::vector<double> v, double p);
// Prometheus text as metric name -> the sum of its samples over all label sets (no histograms'
// _bucket lines).
std::map<std::string, double> parse_metrics(const std::string& text);

// One frame a user received.
struct Frame {
  bool motion = false;
  double ms = 0;         // client-side: request sent to last byte received
  double bytes = 0;      // body size
  double scale = 1;      // X-Ivie-Scale
  double slices = 0;     // X-Ivie-Slices
  double render_ms = 0;  // X-Ivie-Render-Ms
  bool cached = false;   // X-Ivie-Frame-Source: cache
};

// What one user saw.
struct SessionReport {
  std::vector<std::string> ids;       // the session ids it used (more than one after a recreate)
  std::vector<std::string> servers;   // the X-Ivie-Server values that answered its frames
  std::vector<Frame> frames;          // those completed inside the measured window
  std::vector<double> patch_ms;       // PATCH latencies
  std::map<std::string, int> errors;  // status ("connection": no answer) -> count
  int recreated = 0;                  // sessions re-made from the held scene after a loss
};

// The whole run.
struct Report {
  Config config;
  double elapsed_s = 0;  // the measured window
  std::vector<SessionReport> sessions;
  std::vector<double> healthz_ms;  // one /healthz probe a second during the run
  int healthz_failures = 0;
  double render_queue_max = 0;                  // largest ivie_render_queue seen in /metrics
  std::map<std::string, double> metrics_delta;  // counters after minus before
  std::vector<std::string> setup_errors;        // what failed before the clock started
};

// Runs the load described by `c` (refuses non-loopback targets unless allow_remote) and reports.
// Throws UserError when the target cannot be used at all (no server, no volume, remote).
Report run(const Config& c);
// The report as JSON: {"sessions": [{"fps", "p50_ms", "p95_ms", "errors", ...}], "fps_min",
// "fps_max", "fairness", ...} (docs/bench/load.txt describes every key).
nlohmann::json to_json(const Report& r);
// The report as a table for a terminal.
std::string table(const Report& r);

}  // namespace ivie::load
