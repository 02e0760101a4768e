// Tests of ivie-load: its library (URLs, percentiles, metrics text) and the real program run for a
// few seconds against a real ivie::http::App on loopback (the server harness's stand-in renderer,
// so a frame's cost is known and the test does not depend on GL), checking the JSON report.
// Depends on: tools/load, ivie-load, server/http, tests/server/harness.h.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "tests/server/harness.h"
#include "tools/load/load.h"

using nlohmann::json;
namespace fs = std::filesystem;
using namespace ivie;

namespace {

struct Outcome {
  int code = -1;
  std::string out, err;
  json report;
};

std::string slurp(const fs::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

class IvieLoad : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("ivie_load_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Runs ivie-load with `args`; the report is read when --json was given.
  Outcome run(const std::string& args) const {
    const fs::path out = dir_ / "stdout", err = dir_ / "stderr", report = dir_ / "report.json";
    const std::string cmd =
        std::string(IVIE_LOAD_EXE) + " " + args + " >" + out.string() + " 2>" + err.string();
    const int status = std::system(cmd.c_str());
    Outcome r;
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = slurp(out);
    r.err = slurp(err);
    if (fs::exists(report)) r.report = json::parse(slurp(report));
    return r;
  }
  std::string json_flag() const { return "--json " + (dir_ / "report.json").string(); }

  fs::path dir_;
};

std::string url(int port) { return "http://127.0.0.1:" + std::to_string(port); }

int open_sessions(const test::Running& server) {
  auto r = server.client().Get("/healthz");
  return r ? json::parse(r->body)["sessions"].get<int>() : -1;
}

TEST(LoadLibrary, UrlsAndLoopback) {
  using load::parse_url;
  EXPECT_TRUE(parse_url("http://127.0.0.1:8080").loopback);
  EXPECT_EQ(parse_url("http://127.0.0.1:8080/").port, 8080);
  EXPECT_TRUE(parse_url("http://127.3.2.1").loopback);
  EXPECT_EQ(parse_url("http://127.3.2.1").port, 80);
  EXPECT_TRUE(parse_url("http://localhost:9").loopback);
  EXPECT_EQ(parse_url("http://[::1]:8081").host, "::1");
  EXPECT_TRUE(parse_url("http://[::1]:8081").loopback);
  // Names that merely start like loopback ones are not.
  EXPECT_FALSE(parse_url("http://128.0.0.1:80").loopback);
  EXPECT_FALSE(parse_url("http://127.0.0.1.example:80").loopback);
  EXPECT_FALSE(parse_url("http://localhost.example:80").loopback);
  EXPECT_FALSE(parse_url("http://127.0.0.256:80").loopback);
  for (const char* bad : {"127.0.0.1:80", "https://127.0.0.1", "http://:80", "http://h:0",
                          "http://h:x", "http://h/api"})
    EXPECT_THROW(parse_url(bad), UserError) << bad;
}

TEST(LoadLibrary, NearestRankPercentiles) {
  std::vector<double> v;
  for (int i = 10; i >= 1; --i) v.push_back(i);
  EXPECT_EQ(load::percentile(v, 50), 5);
  EXPECT_EQ(load::percentile(v, 95), 10);
  EXPECT_EQ(load::percentile(v, 10), 1);
  EXPECT_EQ(load::percentile(v, 100), 10);
  EXPECT_EQ(load::percentile({}, 50), 0);
}

TEST(LoadLibrary, MetricsSumLabelSetsAndSkipBuckets) {
  const auto m = load::parse_metrics(
      "# HELP ivie_frames_total Frames\n# TYPE ivie_frames_total counter\n"
      "ivie_frames_total{method=\"slices2d\",mode=\"composite\"} 3\n"
      "ivie_frames_total{method=\"raycast\",mode=\"mip\"} 4\n"
      "ivie_render_queue 2\n"
      "ivie_frame_render_seconds_bucket{le=\"0.1\"} 9\n"
      "ivie_frame_render_seconds_count 7\n");
  EXPECT_EQ(m.at("ivie_frames_total"), 7);
  EXPECT_EQ(m.at("ivie_render_queue"), 2);
  EXPECT_EQ(m.at("ivie_frame_render_seconds_count"), 7);
  EXPECT_FALSE(m.count("ivie_frame_render_seconds_bucket"));
}

TEST(LoadLibrary, FlagsNameTheirErrors) {
  for (const auto& [args, field] : std::vector<std::pair<std::vector<std::string>, std::string>>{
           {{"--sessions", "0"}, "--sessions"},
           {{"--sessions", "1.5"}, "--sessions"},
           {{"--sessions", "257"}, "--sessions"},
           {{"--duration", "0.1"}, "--duration"},
           {{"--size", "512"}, "--size"},
           {{"--pattern", "spin"}, "--pattern"},
           {{"--motion-rate"}, "--motion-rate"},
           {{"--bogus", "1"}, "--bogus"},
           {{"--url", "ftp://x"}, "--url"}}) {
    try {
      load::parse_args(args);
      ADD_FAILURE() << "accepted " << args[0];
    } catch (const UserError& e) {
      EXPECT_EQ(e.field(), field);
    }
  }
  const auto c = load::parse_args({"--sessions=4", "--size", "64x32", "--pattern", "drag-rest"});
  EXPECT_EQ(c.sessions, 4);
  EXPECT_EQ(c.width, 64);
  EXPECT_EQ(c.height, 32);
  EXPECT_EQ(c.pattern, load::Pattern::drag_rest);
}

// 3 sessions orbiting at 10 Hz for 3 s: every session gets frames, none errs, the pacing holds,
// the JSON has the keys the issue names and fairness is min/max, and the sessions end.
TEST_F(IvieLoad, OrbitReportsEverySession) {
  test::FakeStats stats;
  // 1 + 2 ms per slice-megapixel: a 128x128 frame of the 64-slice demo costs ~3 ms.
  test::Running server({}, test::fake_services(stats, 2.0));
  const Outcome r =
      run("--url " + url(server.port()) +
          " --sessions 3 --duration 3 --size 128x128 --motion-rate 10 " + json_flag());
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_NE(r.out.find("fairness"), std::string::npos) << r.out;
  const json& j = r.report;
  ASSERT_EQ(j["sessions"].size(), 3u) << j.dump(2);
  double lo = 1e9, hi = 0;
  for (const json& s : j["sessions"]) {
    const double fps = s["fps"].get<double>();
    // At most the 10 Hz asked for (+1 frame of rounding over 3 s); at least a quarter of it,
    // which a 3 ms frame meets even on a loaded 2-core machine.
    EXPECT_LE(fps, 10.0 + 1.0 / 3) << s.dump();
    EXPECT_GE(fps, 2.5) << s.dump();
    EXPECT_EQ(s["errors"], 0) << s.dump();
    EXPECT_GT(s["p50_ms"].get<double>(), 0);
    EXPECT_GE(s["p95_ms"].get<double>(), s["p50_ms"].get<double>());
    EXPECT_EQ(s["motion"]["frames"], s["frames"]);  // orbit: motion frames only
    EXPECT_GT(s["bytes_per_frame"].get<double>(), 0);
    EXPECT_GT(s["slices"].get<double>(), 0);
    EXPECT_EQ(s["ids"].size(), 1u);
    lo = std::min(lo, fps);
    hi = std::max(hi, fps);
  }
  EXPECT_DOUBLE_EQ(j["fps_min"].get<double>(), lo);
  EXPECT_DOUBLE_EQ(j["fps_max"].get<double>(), hi);
  EXPECT_DOUBLE_EQ(j["fairness"].get<double>(), lo / hi);
  EXPECT_GE(j["healthz"]["probes"].get<int>(), 1);
  EXPECT_EQ(j["healthz"]["failures"], 0);
  EXPECT_GT(j["server_metrics"]["ivie_http_requests_total"].get<double>(), 0);
  EXPECT_EQ(open_sessions(server), 0);  // each user deleted its session
}

// The script pattern sends stateless renders: still frames only, no session left behind.
TEST_F(IvieLoad, ScriptRendersStills) {
  test::FakeStats stats;
  test::Running server({}, test::fake_services(stats, 2.0));
  const Outcome r = run("--url " + url(server.port()) +
                        " --sessions 2 --duration 1 --size 64x64 --pattern script " + json_flag());
  ASSERT_EQ(r.code, 0) << r.err;
  for (const json& s : r.report["sessions"]) {
    EXPECT_GT(s["still"]["frames"].get<int>(), 0) << s.dump();
    EXPECT_EQ(s["motion"]["frames"], 0);
    EXPECT_EQ(s["errors"], 0);
  }
  EXPECT_EQ(open_sessions(server), 0);
}

// The server behind the port restarts mid-run: its sessions are gone (404), and each user makes
// its session again from the scene it holds and carries on.
TEST_F(IvieLoad, RecreatesSessionsAServerLost) {
  test::FakeStats stats;
  http::Options o;
  o.log_requests = false;
  o.port = 0;
  auto first = std::make_unique<http::App>(o, test::fake_services(stats, 2.0));
  o.port = first->bind();
  auto serving = std::thread([&] { first->serve(); });
  std::thread runner([&, port = o.port] {
    const Outcome r =
        run("--url " + url(port) + " --sessions 2 --duration 5 --size 64x64 --motion-rate 20 " +
            json_flag());
    EXPECT_EQ(r.code, 0) << r.err;
  });
  // Once both sessions exist (polled, 30 s at most) and 1 s more: the setup (a probe, two
  // creates, two frames) is over and measured frames flow.
  httplib::Client probe("127.0.0.1", o.port);
  for (int i = 0; i < 300; ++i) {
    auto h = probe.Get("/healthz");
    if (h && json::parse(h->body)["sessions"] == 2) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  std::this_thread::sleep_for(std::chrono::seconds(1));
  first->stop();
  serving.join();
  first.reset();
  http::App second(o, test::fake_services(stats, 2.0));
  ASSERT_EQ(second.bind(), o.port);
  std::thread serving2([&] { second.serve(); });
  runner.join();
  second.stop();
  serving2.join();
  const json j = json::parse(slurp(dir_ / "report.json"));
  for (const json& s : j["sessions"]) {
    EXPECT_GE(s["recreated"].get<int>(), 1) << s.dump();
    EXPECT_EQ(s["ids"].size(), static_cast<std::size_t>(1 + s["recreated"].get<int>()));
    EXPECT_GT(s["frames"].get<int>(), 0);
  }
}

// A target off this machine is refused before anything is sent (192.0.2.1 is TEST-NET-1).
TEST_F(IvieLoad, RefusesRemoteTargets) {
  const Outcome r = run("--url http://192.0.2.1:8080 --duration 1");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("--allow-remote"), std::string::npos) << r.err;
  const Outcome h = run("--help");
  EXPECT_EQ(h.code, 0);
  EXPECT_NE(h.out.find("--pattern"), std::string::npos);
}

// No server on the port: a clear message and exit code 2, quickly.
TEST_F(IvieLoad, SaysWhenNoServerAnswers) {
  int port = 0;
  {
    test::FakeStats stats;
    test::Running server({}, test::fake_services(stats));
    port = server.port();
    // Served once before it stops: httplib's stop() is lost if it comes before the listen
    // loop has started (the join would then wait for ever).
    ASSERT_TRUE(server.client().Get("/healthz"));
  }
  const Outcome r = run("--url " + url(port) + " --duration 1");
  EXPECT_EQ(r.code, 2);
  EXPECT_NE(r.err.find("no answer"), std::string::npos) << r.err;
}

}  // namespace
