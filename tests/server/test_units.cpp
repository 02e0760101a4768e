// The server's parts without HTTP: the pool's fair, latest-wins scheduling, the cost model's
// fit and choice, the frame cache's bound, the Prometheus text, the flags, the store's respaced
// copies.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <future>
#include <thread>

#include "renderer/core/errors.h"
#include "server/adaptive/adaptive.h"
#include "server/frames/frames.h"
#include "server/http/app.h"
#include "server/metrics/metrics.h"
#include "server/pool/pool.h"
#include "server/store/store.h"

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
  auto b1 = p.submit("b", job("b1", 1));  // b has waited less, but its turn is first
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

TEST(Pool, AJobsShareIsTheThreadsOverTheSessionsWithWork) {
  pool::RenderPool p(1, [] { return std::make_unique<NoWorkspace>(); });
  EXPECT_EQ(p.share("a"), 1.0);  // nobody else waits
  std::promise<void> release;
  std::shared_future<void> gate = release.get_future().share();
  auto hold = [gate](pool::Workspace&) {
    gate.wait();
    return pool::Result{};
  };
  auto a = p.submit("a", hold);  // runs
  auto b = p.submit("b", hold);  // waits
  while (p.stats().busy == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  EXPECT_DOUBLE_EQ(p.share("a"), 0.5);      // a's next frame shares the thread with b
  EXPECT_DOUBLE_EQ(p.share("c"), 1.0 / 3);  // a new session comes after both
  release.set_value();
  a.wait();
  b.wait();
  while (p.stats().busy > 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  EXPECT_EQ(p.share("c"), 1.0);
}

// Issue 23 item 1: two heavy frames (4096² stills) in flight held every render thread, and
// another session's 128² frame waited 51.7 s. A heavy job runs only while another thread stays
// free of heavy jobs: with two threads the second heavy one waits, a light one behind it in the
// ring does not, and the waiting heavy one starts when the first ends.
TEST(Pool, HeavyJobsLeaveAThreadForLightOnes) {
  pool::RenderPool p(2, [] { return std::make_unique<NoWorkspace>(); });
  std::promise<void> release;
  std::shared_future<void> gate = release.get_future().share();
  std::atomic<int> heavy_started{0};
  auto heavy = [&, gate](pool::Workspace&) {
    ++heavy_started;
    gate.wait();
    return pool::Result{};
  };
  auto h1 = p.submit("big1", heavy, true);
  while (heavy_started == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  auto h2 = p.submit("big2", heavy, true);  // first in the ring, but may not take the last thread
  auto light = p.submit("small", [](pool::Workspace&) { return pool::Result{nullptr, 7}; });
  // The light job ends while both heavy ones are held (it would wait forever behind them if it
  // could not run: the gate opens only after it answered).
  EXPECT_EQ(light.get().version, 7u);
  EXPECT_EQ(heavy_started, 1) << "the second heavy job started on the thread kept for light ones";
  EXPECT_EQ(p.stats().heavy, 1u);
  release.set_value();
  h1.wait();
  h2.wait();
  EXPECT_EQ(heavy_started, 2) << "the waiting heavy job ran once the first ended";
}

// With one thread there is nothing to keep free: a heavy job runs.
TEST(Pool, OneThreadRunsHeavyJobs) {
  pool::RenderPool p(1, [] { return std::make_unique<NoWorkspace>(); });
  auto h = p.submit(
      "big",
      [](pool::Workspace&) {
        return pool::Result{nullptr, 3};
      },
      true);
  EXPECT_EQ(h.get().version, 3u);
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
  adaptive::FrameCost cost;
  for (int s : {64, 16}) cost.draw.observe(s, 0.25, 3 + 40 * s * 0.25);
  cost.megapixels = 0.25;
  // Budget 30 ms: (30 - 3) / (40 * 0.25 * scale^2) slices fit: 2.7 at scale 1, below the floor
  // of 16, so the resolution drops: 10.8 at 0.5, still too few; 21.5 at 0.354, the first step
  // at or above 16.
  auto q = adaptive::choose(cost, 30, 128);
  EXPECT_EQ(q.scale, 0.354);
  EXPECT_EQ(q.slices, 21);
  // A generous budget: every slice at full resolution, never more than full quality.
  q = adaptive::choose(cost, 1e6, 128);
  EXPECT_EQ(q.scale, 1.0);
  EXPECT_EQ(q.slices, 128);
  // 163 ms: 160 / 10 = 16 slices at full resolution, exactly the floor.
  q = adaptive::choose(cost, 163, 128);
  EXPECT_EQ(q.scale, 1.0);
  EXPECT_EQ(q.slices, 16);
  // Readback, encode and scale-up count: 3 ms encode + 8 ms readback at 0.25 MP leave 152 ms
  // at scale 1 (15 slices: too few); at 0.707 (0.125 MP): 163 - 3 - 4 - 1 - 3 = 152 ms over
  // 5 ms per slice = 30.4 slices.
  cost.encode_ms = 3, cost.readback_per_mp = 32, cost.upscale_ms = 1;
  q = adaptive::choose(cost, 163, 128);
  EXPECT_EQ(q.scale, 0.707);
  EXPECT_EQ(q.slices, 30);
  // 90 ms, scaled up: at 0.707, (90 - 3 - 4 - 3 - 1) / 5 = 15.8 slices, too few; at 0.5
  // (90 - 3 - 2 - 3 - 1) / 2.5 = 32.4. Sent at the render size (upscaled = false), the encode is
  // that size's (3 x 0.5 at 0.707) and nothing is scaled up: (90 - 3 - 4 - 1.5) / 5 = 16.3 fit at
  // 0.707.
  q = adaptive::choose(cost, 90, 128);
  EXPECT_EQ(q.scale, 0.5);
  EXPECT_EQ(q.slices, 32);
  cost.upscaled = false;
  q = adaptive::choose(cost, 90, 128);
  EXPECT_EQ(q.scale, 0.707);
  EXPECT_EQ(q.slices, 16);
}

TEST(CostModel, ConvergesToTheBestSettingWithinBudgetAfterASlowFirstFrame) {
  // A stand-in renderer of known cost at 512^2: draw 1 + 30 ms per slice-megapixel, readback
  // 2 ms per megapixel, encode 3 ms, scale-up 1.5 ms. Its first frame also uploads textures
  // (400 ms more): the model must not keep that frame's slope.
  const int w = 512, h = 512, full = 256;
  const double mp = w * h * 1e-6, budget = 33;
  auto draw = [&](int slices, double s) { return 1 + 30 * slices * mp * s * s; };
  auto total = [&](int slices, double s) {
    return draw(slices, s) + 2 * mp * s * s + 3 + (s < 1 ? 1.5 : 0);
  };
  adaptive::CostModels models;
  adaptive::Quality q;
  for (int frame = 0; frame < 30; ++frame) {
    q = models.choose("m", "jpeg", budget, full, w, h);
    const double s = q.scale;
    const int rw = static_cast<int>(std::lround(w * s)), rh = static_cast<int>(std::lround(h * s));
    const double rmp = rw * rh * 1e-6;
    const double d = 1 + 30 * q.slices * rmp + (frame == 0 ? 400 : 0);
    models.observe("m", "jpeg", {q.slices, rmp, mp, d, 2 * rmp, s < 1 ? 1.5 : 0, 3});
  }
  // Brute force over every setting within 90% of the budget (10% is kept for HTTP): the highest
  // scale that takes min_slices, and the most slices there. The render size is rounded to
  // pixels, so allow one slice.
  int best_slices = 0;
  double best_scale = 0;
  for (const double s : adaptive::kScales) {
    for (int n = adaptive::min_slices(full); n <= full; ++n)
      if (total(n, s) <= 0.9 * budget) best_slices = n, best_scale = s;
    if (best_slices > 0) break;
  }
  ASSERT_GT(best_slices, 0);
  EXPECT_NEAR(q.slices, best_slices, 1);
  EXPECT_EQ(q.scale, best_scale);
  EXPECT_LE(total(q.slices, q.scale), budget);
}

TEST(CostModel, FullSliceCountIsWhatTheRendererReported) {
  adaptive::CostModels models;
  EXPECT_EQ(models.full_slices("m", 2, 64), 64);  // nothing reported yet: the estimate
  models.observe_full("m", 2, 48);
  EXPECT_EQ(models.full_slices("m", 2, 64), 48);
  EXPECT_EQ(models.full_slices("m", 0, 200), 200);  // another axis
}

TEST(Pipeline, SliceIndicesSpreadEvenlyOverTheLayers) {
  // A partial motion frame's layers: k (n-1)/(slices-1) rounded; first and last layers included.
  EXPECT_EQ(pipeline::slice_indices(48, 16).front(), 0);
  EXPECT_EQ(pipeline::slice_indices(48, 16).back(), 47);
  EXPECT_EQ(pipeline::slice_indices(9, 5), (std::vector<std::int64_t>{0, 2, 4, 6, 8}));
  EXPECT_EQ(pipeline::slice_indices(256, 4), (std::vector<std::int64_t>{0, 85, 170, 255}));
}

TEST(FrameCache, StaysWithinItsBoundLeastRecentlyUsedFirst) {
  auto frame = [](std::size_t n) {
    auto f = std::make_shared<frames::Frame>();
    f->bytes.resize(n);
    f->bytes.shrink_to_fit();
    return f;
  };
  const std::size_t one = frames::footprint(*frame(999), "a");
  frames::FrameCache cache(3 * one);
  cache.insert("a", frame(999));
  cache.insert("b", frame(999));
  ASSERT_TRUE(cache.find("a"));   // a is now more recent than b
  cache.insert("c", frame(999));  // three fit exactly
  EXPECT_EQ(cache.count(), 3u);
  EXPECT_EQ(cache.bytes(), 3 * one);
  cache.insert("d", frame(999));  // evicts b, the least recently used
  EXPECT_FALSE(cache.find("b"));
  EXPECT_TRUE(cache.find("a"));
  EXPECT_LE(cache.bytes(), 3 * one);
  cache.insert("huge", frame(5000));  // larger than the bound: not stored, nothing evicted
  EXPECT_FALSE(cache.find("huge"));
  EXPECT_EQ(cache.count(), 3u);
  // The bound counts what a frame holds, not what it uses: a worst-case JPEG buffer trimmed to
  // its size would be ~6x smaller (the soak's growth came from counting size()).
  auto oversized = frame(999);
  oversized->bytes.reserve(4 * one);
  EXPECT_GT(frames::footprint(*oversized, "e"), 4 * one);
  cache.insert("e", oversized);  // larger than the bound in memory: not stored
  EXPECT_FALSE(cache.find("e"));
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

// Issue 9: the hand-written registry wrote a label value's newline as is, which ends the sample
// line and breaks every scraper's parse of the rest. The text format (0.0.4) escapes a label
// value's backslash, double quote and newline as \\, \" and \n.
TEST(Prometheus, LabelValuesWithNewlinesAreEscaped) {
  prometheus::Registry r;
  r.counter("x_total", "Things");
  r.add("x_total", {{"path", "line1\nline2\\end"}}, 3);
  const std::string t = r.text();
  EXPECT_NE(t.find("x_total{path=\"line1\\nline2\\\\end\"} 3\n"), std::string::npos) << t;
  EXPECT_EQ(t.find("line1\nline2"), std::string::npos) << "a raw newline inside a label:\n" << t;
  // Every line is a comment or a whole sample: name{labels} value.
  std::size_t pos = 0;
  for (std::size_t end; (end = t.find('\n', pos)) != std::string::npos; pos = end + 1) {
    const std::string line = t.substr(pos, end - pos);
    EXPECT_TRUE(line.rfind("# ", 0) == 0 || line.rfind("x_total", 0) == 0) << line;
  }
}

TEST(Flags, ParseAndReject) {
  const auto o = http::parse_options({"--port", "0", "--memory-budget=512M", "--session-ttl", "2.5",
                                      "--token", "t", "--render-threads", "2", "--quiet"});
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

// volume.spacing: the store's copy with another spacing has the same samples under fresh field
// ids, is made once per spacing, counts against the budget and is refused beyond it.
TEST(Store, ARespacedCopyIsSharedCountedAndRefusedBeyondTheBudget) {
  Volume demo;
  {
    Field f = make_field({4, 3, 2}, {1, 1, 1}, SampleType::uint8);
    f.samples_mut<std::uint8_t>()[5] = 7;
    finish_field(f);
    demo.channels.push_back(std::make_shared<const Field>(std::move(f)));
  }
  store::VolumeSource src;
  src.demo = [demo] { return demo; };
  store::VolumeStore st("", 3 * 24, src);  // room for the volume and two copies (24 bytes each)
  const auto file = st.acquire("demo", 0, std::nullopt);
  EXPECT_EQ(st.acquire("demo", 0, Spacing{1, 1, 1}), file) << "the file's own spacing: the file";
  const auto tall = st.acquire("demo", 0, Spacing{1, 1, 3});
  ASSERT_NE(tall, file);
  EXPECT_EQ(tall->spacing(), (Spacing{1, 1, 3}));
  EXPECT_EQ(tall->channel(0).bytes, file->channel(0).bytes);
  EXPECT_NE(tall->channel(0).id, file->channel(0).id) << "filter results of the file do not apply";
  EXPECT_EQ(st.acquire("demo", 0, Spacing{1, 1, 3}), tall) << "made once";
  EXPECT_EQ(st.resident_bytes(), 2u * 24);
  const auto wide = st.acquire("demo", 0, Spacing{2, 1, 1});
  EXPECT_EQ(st.resident_bytes(), 3u * 24);
  try {
    st.acquire("demo", 0, Spacing{5, 1, 1});  // all three are in use: no room
    ADD_FAILURE() << "a fourth copy fitted a budget of three";
  } catch (const UserError& e) {
    EXPECT_EQ(e.field(), "volume.spacing");
  }
}
