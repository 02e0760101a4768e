// The server's parts without HTTP: the pool's fair, latest-wins scheduling, the cost model's
// fit and choice, the frame cache's bound, the Prometheus text, the flags.
#include <gtest/gtest.h>

#include <chrono>
#include <thread>

#include "renderer/core/errors.h"
#include "server/adaptive/adaptive.h"
#include "server/frames/frames.h"
#include "server/http/app.h"
#include "server/metrics/metrics.h"
#include "server/pool/pool.h"

using namespace ivie;

namespace {
class NoWorkspace : public pool::Workspace {
 public:
  Renderer& renderer(const std::string&) override { throw UserError("unsupported", "", "none"); }
  std::string device() const override { return "none"; }
};
}  // namespace

TEST(Pool, RoundRobinAcrossSessionsNotFifoByFrame) {
  pool::RenderPool p(1, [] { return std::make_unique<NoWorkspace>(); });
  std::mutex m;
  std::vector<std::string> order;
  auto job = [&](std::string name, int ms) {
    return [&, name, ms](pool::Workspace&) {
      std::this_thread::sleep_for(std::chrono::milliseconds(ms));
      const std::lock_guard lock(m);
      order.push_back(name);
      return pool::Result{};
    };
  };
  auto a1 = p.submit("a", job("a1", 80));
  std::this_thread::sleep_for(std::chrono::milliseconds(20));  // a1 is running
  auto a2 = p.submit("a", job("a2", 1));                       // a's next frame waits for a1
  auto b1 = p.submit("b", job("b1", 1));                       // b has waited less, but its turn is first
  auto c1 = p.submit("c", job("c1", 1));
  a2.wait();
  b1.wait();
  c1.wait();
  EXPECT_EQ(order, (std::vector<std::string>{"a1", "b1", "c1", "a2"}));
}

TEST(Pool, ANewerJobReplacesAWaitingOneAndBothGetItsResult) {
  pool::RenderPool p(1, [] { return std::make_unique<NoWorkspace>(); });
  std::atomic<int> ran{0};
  auto make = [&](std::uint64_t v, int ms) {
    return [&, v, ms](pool::Workspace&) {
      std::this_thread::sleep_for(std::chrono::milliseconds(ms));
      ++ran;
      return pool::Result{nullptr, v};
    };
  };
  auto first = p.submit("s", make(1, 60));
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  auto older = p.submit("s", make(2, 1));
  auto newer = p.submit("s", make(3, 1));
  EXPECT_EQ(first.get().version, 1u);
  EXPECT_EQ(older.get().version, 3u);  // superseded: answered with the newer job's result
  EXPECT_EQ(newer.get().version, 3u);
  EXPECT_EQ(ran, 2);
  EXPECT_EQ(p.stats().superseded, 1u);
}

TEST(Pool, AJobsExceptionReachesItsCaller) {
  pool::RenderPool p(2, [] { return std::make_unique<NoWorkspace>(); });
  auto f = p.submit("x", [](pool::Workspace& ws) {
    ws.renderer("anything");
    return pool::Result{};
  });
  EXPECT_THROW(f.get(), UserError);
}

TEST(CostModel, RecoversALinearCostExactly) {
  // Noise-free t = 3 + 40 x: the weighted least squares fit is exact (to rounding).
  adaptive::CostModel m;
  for (int s : {64, 16, 32, 8}) m.observe(s, 0.25, 3 + 40 * s * 0.25);
  const auto c = m.coefficients();
  ASSERT_TRUE(c);
  EXPECT_NEAR(c->first, 3.0, 1e-6);
  EXPECT_NEAR(c->second, 40.0, 1e-6);
}

TEST(CostModel, ChoosesTheMostSlicesThatFitThenLowersTheResolution) {
  adaptive::CostModel m;
  for (int s : {64, 16}) m.observe(s, 0.25, 3 + 40 * s * 0.25);  // 512x512 ~ 0.262 MP
  // Budget 30 ms at 500x500 (0.25 MP): (30 - 3) / (40 * 0.25) = 2.7 slices: below the floor of
  // 16, so the resolution drops: scale 0.5 gives 10.8 slices, still too few; scale 0.354 gives
  // 27 / (40 * 0.25 * 0.354^2) = 21.5, the first step at or above 16.
  auto q = adaptive::choose(m, 30, 128, 500, 500);
  EXPECT_EQ(q.scale, 0.354);
  EXPECT_EQ(q.slices, 21);
  // A generous budget: every slice at full resolution, never more than full quality.
  q = adaptive::choose(m, 1e6, 128, 500, 500);
  EXPECT_EQ(q.scale, 1.0);
  EXPECT_EQ(q.slices, 128);
  // 163 ms: (160)/(10) = 16 slices at full resolution, exactly the floor.
  q = adaptive::choose(m, 163, 128, 500, 500);
  EXPECT_EQ(q.scale, 1.0);
  EXPECT_EQ(q.slices, 16);
}

TEST(FrameCache, StaysWithinItsBoundLeastRecentlyUsedFirst) {
  frames::FrameCache cache(3000);
  auto frame = [](std::size_t n) {
    auto f = std::make_shared<frames::Frame>();
    f->bytes.resize(n);
    return f;
  };
  cache.insert("a", frame(999));
  cache.insert("b", frame(999));
  ASSERT_TRUE(cache.find("a"));  // a is now more recent than b
  cache.insert("c", frame(999));  // 3 x (999 + 1) = 3000 fits exactly
  EXPECT_EQ(cache.count(), 3u);
  cache.insert("d", frame(999));  // evicts b, the least recently used
  EXPECT_FALSE(cache.find("b"));
  EXPECT_TRUE(cache.find("a"));
  EXPECT_LE(cache.bytes(), 3000u);
  cache.insert("huge", frame(5000));  // larger than the bound: not stored, nothing evicted
  EXPECT_FALSE(cache.find("huge"));
  EXPECT_EQ(cache.count(), 3u);
  EXPECT_NE(frames::etag_for("a"), frames::etag_for("b"));
  EXPECT_EQ(frames::etag_for("a").front(), '"');
}

TEST(Prometheus, TextFormat) {
  prometheus::Registry r;
  r.counter("x_total", "Things");
  r.histogram("t_seconds", "Times", {0.1, 1});
  r.add("x_total", {{"k", "v\"q"}}, 2);
  for (double v : {0.05, 0.5, 5.0}) r.observe("t_seconds", {{"m", "a"}}, v);
  const std::string t = r.text();
  EXPECT_NE(t.find("# TYPE x_total counter\nx_total{k=\"v\\\"q\"} 2\n"), std::string::npos) << t;
  EXPECT_NE(t.find("t_seconds_bucket{m=\"a\",le=\"0.1\"} 1\n"), std::string::npos) << t;
  EXPECT_NE(t.find("t_seconds_bucket{m=\"a\",le=\"1\"} 2\n"), std::string::npos) << t;
  EXPECT_NE(t.find("t_seconds_bucket{m=\"a\",le=\"+Inf\"} 3\n"), std::string::npos) << t;
  EXPECT_NE(t.find("t_seconds_sum{m=\"a\"} 5.55\n"), std::string::npos) << t;
}

TEST(Flags, ParseAndReject) {
  const auto o = http::parse_options({"--port", "0", "--memory-budget=512M", "--session-ttl", "2.5", "--token", "t",
                                      "--render-threads", "2", "--quiet"});
  EXPECT_EQ(o.port, 0);
  EXPECT_EQ(o.memory_budget, std::size_t{512} << 20);
  EXPECT_EQ(o.session_ttl, std::chrono::milliseconds(2500));
  EXPECT_EQ(o.token, "t");
  EXPECT_EQ(o.render_threads, 2);
  EXPECT_FALSE(o.log_requests);
  auto field = [](std::vector<std::string> args) {
    try {
      http::parse_options(args);
    } catch (const UserError& e) {
      return e.field();
    }
    return std::string("(accepted)");
  };
  EXPECT_EQ(field({"--port", "70000"}), "--port");
  EXPECT_EQ(field({"--render-threads", "0"}), "--render-threads");
  EXPECT_EQ(field({"--memory-budget", "lots"}), "--memory-budget");
  EXPECT_EQ(field({"--colour"}), "--colour");
  EXPECT_EQ(field({"--token"}), "--token");
}
