// The server over real HTTP with stand-in renderers: every route, errors, sessions, frames,
// caching, latest-wins, TTL, limits, token, CORS and data-root escapes.
#include <cmath>
#include <nlohmann/json.hpp>
#include <utility>

#include "harness.h"
#include "raw_http.h"
#include "renderer/filters/boundary.h"
#include "renderer/imageio/imageio.h"

using namespace ivie;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

// A data root with two fake volumes, a non-volume, a folder, and escapes: a file outside the
// root, a symlink to it and a symlink inside.
struct DataRoot {
  fs::path base, root;
  DataRoot() {
    base = fs::temp_directory_path() / ("ivie-server-test-" + session::random_id());
    root = base / "root";
    fs::create_directories(root / "sub");
    std::ofstream(root / "a.vol") << "FAKE 16 16 16";
    std::ofstream(root / "sub" / "b.vol") << "FAKE 32 32 32";
    std::ofstream(root / "c.vol") << "FAKE 32 32 32";
    std::ofstream(root / "README") << "not a volume";
    std::ofstream(base / "outside.vol") << "FAKE 8 8 8";
    fs::create_symlink(base / "outside.vol", root / "link-out.vol");
    fs::create_symlink(root / "a.vol", root / "link-in.vol");
  }
  ~DataRoot() { fs::remove_all(base); }
};

json body(const httplib::Result& r) { return json::parse(r->body); }

// The error's field of a 4xx JSON answer (and checks it is one).
std::string error_field(const httplib::Result& r, int status) {
  EXPECT_TRUE(r) << "no answer";
  if (!r) return "(no answer)";
  EXPECT_EQ(r->status, status) << r->body;
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/json");
  const json j = json::parse(r->body);
  EXPECT_TRUE(j["error"]["message"].is_string() &&
              !j["error"]["message"].get<std::string>().empty());
  EXPECT_TRUE(j["error"]["code"].is_string());
  return j["error"]["field"];
}

std::string create(httplib::Client& c, const json& scene) {
  auto r = c.Post("/api/v1/sessions", scene.dump(), "application/json");
  EXPECT_TRUE(r);
  EXPECT_EQ(r->status, 201) << r->body;
  return body(r)["id"];
}

const json kSmall = {{"image", {{"width", 128}, {"height", 128}}}};

struct Http : ::testing::Test {
  test::FakeStats stats;
  DataRoot data;
  http::Options options() {
    http::Options o;
    o.data_root = data.root;
    return o;
  }
};

}  // namespace

TEST_F(Http, HealthzAndMetrics) {
  test::Running s(options(), test::fake_services(stats));
  auto c = s.client();
  auto h = c.Get("/healthz");
  ASSERT_TRUE(h);
  EXPECT_EQ(h->status, 200);
  EXPECT_EQ(body(h)["status"], "ok");
  EXPECT_EQ(body(h)["gl_renderer"], "fake device");
  const std::string id = create(c, kSmall);
  ASSERT_EQ(c.Get("/api/v1/sessions/" + id + "/frame")->status, 200);
  auto m = c.Get("/metrics");
  ASSERT_TRUE(m);
  EXPECT_EQ(m->status, 200);
  for (const char* line : {"ivie_frames_total{method=\"slices2d\",mode=\"still\"} 1",
                           "ivie_sessions 1", "# TYPE ivie_frame_render_seconds histogram",
                           "ivie_frame_encode_seconds_count{format=\"jpeg\"} 1",
                           "ivie_volumes_loaded 1", "ivie_memory_budget_bytes"})
    EXPECT_NE(m->body.find(line), std::string::npos) << line << "\n" << m->body;
}

TEST_F(Http, VolumesListsTheDataRootAndDemo) {
  test::Running s(options(), test::fake_services(stats));
  auto c = s.client();
  auto r = c.Get("/api/v1/volumes");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200);
  const json list = body(r)["volumes"];
  std::set<std::string> names;
  for (const auto& v : list) names.insert(v["name"].get<std::string>());
  // The symlink that stays inside is listed; the one that leaves is not, nor is the README.
  EXPECT_EQ(names, (std::set<std::string>{"demo", "a.vol", "c.vol", "link-in.vol", "sub/b.vol"}));
  for (const auto& v : list)
    if (v["name"] == "sub/b.vol") {
      EXPECT_EQ(v["dims"], json({32, 32, 32}));
    }
}

TEST_F(Http, SessionLifecycle) {
  test::Running s(options(), test::fake_services(stats));
  auto c = s.client();
  const std::string id =
      create(c, {{"volume", {{"path", "sub/b.vol"}}}, {"camera", {{"azimuth_deg", 10}}}});
  EXPECT_EQ(id.size(), 32u);
  EXPECT_NE(id, create(c, kSmall));  // ids are random, not counters
  auto g = c.Get("/api/v1/sessions/" + id);
  ASSERT_EQ(g->status, 200);
  EXPECT_EQ(body(g)["camera"]["azimuth_deg"], 10);
  EXPECT_EQ(body(g)["volume"]["path"], "sub/b.vol");
  EXPECT_EQ(g->get_header_value("X-Ivie-Scene-Version"), "1");
  auto p = c.Patch("/api/v1/sessions/" + id,
                   R"({"camera": {"azimuth_deg": 50}, "session": {"motion_budget_ms": 12}})",
                   "application/json");
  ASSERT_EQ(p->status, 200) << p->body;
  EXPECT_EQ(body(p)["version"], 2);
  g = c.Get("/api/v1/sessions/" + id);
  EXPECT_EQ(body(g)["camera"]["azimuth_deg"], 50);
  EXPECT_EQ(body(g)["session"]["motion_budget_ms"], 12);
  EXPECT_EQ(g->get_header_value("X-Ivie-Scene-Version"), "2");
  EXPECT_EQ(c.Delete("/api/v1/sessions/" + id)->status, 204);
  EXPECT_EQ(error_field(c.Get("/api/v1/sessions/" + id), 404), "id");
  EXPECT_EQ(error_field(c.Delete("/api/v1/sessions/" + id), 404), "id");
}

// Numbered patches (X-Ivie-Seq) that arrive out of order, as two frame requests in flight on two
// connections can: a section a newer patch has set is not undone by an older one, the older
// one's other sections still apply, and a bad number is 400 naming the header.
TEST_F(Http, AnOlderNumberedPatchDoesNotUndoANewerOne) {
  test::Running s(options(), test::fake_services(stats));
  auto c = s.client();
  const std::string id = create(c, {{"volume", {{"path", "sub/b.vol"}}}});
  const std::string path = "/api/v1/sessions/" + id;
  auto patch = [&](const std::string& seq, const std::string& doc) {
    return c.Patch(path, httplib::Headers{{"X-Ivie-Seq", seq}}, doc, "application/json");
  };
  ASSERT_EQ(patch("2", R"({"camera": {"azimuth_deg": 20}})")->status, 200);
  ASSERT_EQ(patch("1", R"({"camera": {"azimuth_deg": 10}, "render": {"slices": 7}})")->status, 200);
  auto g = c.Get(path);
  EXPECT_EQ(body(g)["camera"]["azimuth_deg"], 20) << "seq 1 overtaken by seq 2";
  EXPECT_EQ(body(g)["render"]["slices"], 7) << "a section seq 2 did not set";
  // The one-round-trip frame takes the number too.
  auto f = c.Post(path + "/frame?motion=1", httplib::Headers{{"X-Ivie-Seq", "3"}},
                  R"({"camera": {"azimuth_deg": 30}})", "application/json");
  ASSERT_EQ(f->status, 200) << f->body;
  ASSERT_EQ(patch("2", R"({"camera": {"azimuth_deg": 25}})")->status, 200);
  EXPECT_EQ(body(c.Get(path))["camera"]["azimuth_deg"], 30);
  // Unnumbered patches apply as they come.
  ASSERT_EQ(c.Patch(path, R"({"camera": {"azimuth_deg": 5}})", "application/json")->status, 200);
  EXPECT_EQ(body(c.Get(path))["camera"]["azimuth_deg"], 5);
  for (const std::string bad : {"0", "-1", "x", "1.5", "99999999999999999999"})
    EXPECT_EQ(error_field(patch(bad, R"({"camera": {"azimuth_deg": 1}})"), 400), "X-Ivie-Seq") << bad;
  EXPECT_EQ(body(c.Get(path))["camera"]["azimuth_deg"], 5) << "a refused patch changes nothing";
}

TEST_F(Http, FrameDecodesToTheRequestedSizeWithHeaders) {
  test::Running s(options(), test::fake_services(stats));
  auto c = s.client();
  const std::string id = create(c, {{"image", {{"width", 96}, {"height", 64}}}});
  auto r = c.Get("/api/v1/sessions/" + id + "/frame");
  ASSERT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "image/jpeg");
  const Image jpg = test::decode_frame(r);
  EXPECT_EQ(jpg.width, 96);
  EXPECT_EQ(jpg.height, 64);
  EXPECT_EQ(r->get_header_value("X-Ivie-Slices"), "64");  // the fake's full quality: nz
  EXPECT_EQ(r->get_header_value("X-Ivie-Scene-Version"), "1");
  EXPECT_EQ(r->get_header_value("X-Ivie-Scale"), "1.000");
  EXPECT_FALSE(r->get_header_value("X-Ivie-Render-Ms").empty());
  EXPECT_FALSE(r->get_header_value("ETag").empty());
  auto png = c.Get("/api/v1/sessions/" + id + "/frame?format=png");
  ASSERT_EQ(png->status, 200);
  EXPECT_EQ(png->get_header_value("Content-Type"), "image/png");
  const Image lossless = imageio::decode_png(
      {reinterpret_cast<const std::uint8_t*>(png->body.data()), png->body.size()});
  ASSERT_EQ(lossless.width, 96);
  EXPECT_EQ(lossless.pixel(5, 5)[0], 64);  // the fake paints slices mod 256, exactly (PNG)
  // The stateless endpoint renders the same scene to the same pixels.
  auto st = c.Post("/api/v1/render?format=png",
                   json{{"image", {{"width", 96}, {"height", 64}}}}.dump(), "application/json");
  ASSERT_EQ(st->status, 200) << st->body;
  EXPECT_EQ(imageio::decode_png(
                {reinterpret_cast<const std::uint8_t*>(st->body.data()), st->body.size()}),
            lossless);
}

TEST_F(Http, ETagGives304AndTheCacheSkipsRendering) {
  test::Running s(options(), test::fake_services(stats));
  auto c = s.client();
  const std::string id = create(c, kSmall);
  const std::string url = "/api/v1/sessions/" + id + "/frame";
  auto first = c.Get(url);
  ASSERT_EQ(first->status, 200);
  const std::string etag = first->get_header_value("ETag");
  const int renders = stats.renders;
  auto again = c.Get(url);
  EXPECT_EQ(again->status, 200);
  EXPECT_EQ(again->get_header_value("X-Ivie-Frame-Source"), "cache");
  EXPECT_EQ(again->body, first->body);
  auto not_modified = c.Get(url, {{"If-None-Match", etag}});
  EXPECT_EQ(not_modified->status, 304);
  EXPECT_TRUE(not_modified->body.empty());
  EXPECT_EQ(stats.renders, renders);  // neither the cached frame nor the 304 rendered
  // Another JPEG quality is another frame.
  auto q = c.Get(url + "?quality=50");
  EXPECT_NE(q->get_header_value("ETag"), etag);
  // A change of the scene changes the frame: the old ETag no longer matches.
  c.Patch("/api/v1/sessions/" + id, R"({"camera": {"azimuth_deg": 80}})", "application/json");
  auto changed = c.Get(url, {{"If-None-Match", etag}});
  EXPECT_EQ(changed->status, 200);
  EXPECT_EQ(changed->get_header_value("X-Ivie-Scene-Version"), "2");
}

// upscale=0: a motion frame comes at its render size (the client scales it up) and its cost
// model counts that size's encode; the full-size frame of the same view is another frame (ETag).
// Stills are at the requested size either way; a bad value is 400 naming the parameter.
TEST_F(Http, AMotionFrameAtItsRenderSizeIsThatSize) {
  test::Running s(options(), test::fake_services(stats, 200.0));
  auto c = s.client();
  const std::string id = create(
      c, {{"image", {{"width", 160}, {"height", 120}}}, {"session", {{"motion_budget_ms", 20}}}});
  const std::string url = "/api/v1/sessions/" + id + "/frame";
  const auto size = [](const httplib::Result& r) {
    const Image img = test::decode_frame(r);
    return std::pair{img.width, img.height};
  };
  ASSERT_EQ(c.Get(url)->status, 200);
  bool smaller = false;
  for (int i = 0; i < 5; ++i) {
    const std::string patch = json{{"camera", {{"azimuth_deg", 10 * i}}}}.dump();
    auto m = c.Post(url + "?motion=1&upscale=0", patch, "application/json");
    ASSERT_EQ(m->status, 200) << m->body;
    const double scale = std::stod(m->get_header_value("X-Ivie-Scale"));
    EXPECT_EQ(size(m), (std::pair{static_cast<int>(std::lround(160 * scale)),
                                  static_cast<int>(std::lround(120 * scale))}))
        << "scale " << scale;
    smaller = smaller || scale < 1;
    auto full = c.Get(url + "?motion=1");
    ASSERT_EQ(full->status, 200);
    EXPECT_EQ(size(full), (std::pair{160, 120}));
    if (full->get_header_value("X-Ivie-Scale") == m->get_header_value("X-Ivie-Scale") &&
        scale < 1) {
      EXPECT_NE(full->get_header_value("ETag"), m->get_header_value("ETag"));
    }
  }
  EXPECT_TRUE(smaller) << "the budget never lowered the scale: nothing was tested";
  EXPECT_EQ(size(c.Get(url + "?upscale=0")), (std::pair{160, 120}));
  EXPECT_EQ(error_field(c.Get(url + "?motion=1&upscale=2"), 400), "upscale");
}

TEST_F(Http, MotionFramesUseFewerSlicesAndLessTime) {
  // Fake cost 2000 ms per slice per MP: a still frame at 128^2 with 64 slices takes ~2.1 s... too
  // slow; 200 ms/(slice MP) gives 1 + 0.2*64*0.016*1000 = 211 ms still, and a 20 ms budget
  // leaves room for ~5 slices at full size: below the 16-slice floor, so the scale drops too.
  test::Running s(options(), test::fake_services(stats, 200.0));
  auto c = s.client();
  const std::string id = create(
      c, {{"image", {{"width", 128}, {"height", 128}}}, {"session", {{"motion_budget_ms", 20}}}});
  const std::string url = "/api/v1/sessions/" + id + "/frame";
  auto still = c.Get(url);
  ASSERT_EQ(still->status, 200);
  const int still_slices = std::stoi(still->get_header_value("X-Ivie-Slices"));
  const double still_ms = std::stod(still->get_header_value("X-Ivie-Render-Ms"));
  // Motion frames of changing views (each PATCH a new scene, so no cache): the model learns
  // from the first ones; from the third on every frame must meet the budget.
  for (int i = 0; i < 6; ++i) {
    c.Patch("/api/v1/sessions/" + id, json{{"camera", {{"azimuth_deg", 10 * i}}}}.dump(),
            "application/json");
    auto m = c.Get(url + "?motion=1");
    ASSERT_EQ(m->status, 200);
    const int slices = std::stoi(m->get_header_value("X-Ivie-Slices"));
    // The fake renderer reports its modelled cost (1 + 200 ms per slice-megapixel), not a
    // clock: these bounds test the model's choice, which a busy machine only makes cheaper (a
    // slower encode leaves less of the budget to draw).
    const double ms = std::stod(m->get_header_value("X-Ivie-Render-Ms"));
    const double scale = std::stod(m->get_header_value("X-Ivie-Scale"));
    EXPECT_LT(slices, still_slices);
    EXPECT_LT(ms, still_ms);
    const Image img = test::decode_frame(m);
    EXPECT_EQ(img.width, 128);  // scaled back up to the requested size
    if (i >= 2) {
      EXPECT_LE(ms, 20.0) << "frame " << i << " slices " << slices << " scale " << scale;
      EXPECT_LT(scale, 1.0);
    }
  }
}

TEST_F(Http, LatestWinsUnderABurstOfPatches) {
  // 400 ms per frame: while the first frame renders, a burst of PATCH + frame requests queues
  // up (60 ms was too short for the burst on a loaded 2-core machine: the test flaked).
  test::Running s(options(), test::fake_services(stats, 400.0 / (64 * 0.016384)));
  const std::string id = [&] {
    auto c = s.client();
    return create(c, kSmall);
  }();
  const std::string url = "/api/v1/sessions/" + id + "/frame";
  std::thread first([&] { s.client().Get(url); });
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  constexpr int kBurst = 8;
  std::vector<std::thread> gets;
  std::vector<std::string> versions(kBurst);
  auto c = s.client();
  for (int i = 0; i < kBurst; ++i) {
    ASSERT_EQ(c.Patch("/api/v1/sessions/" + id, json{{"camera", {{"azimuth_deg", i}}}}.dump(),
                      "application/json")
                  ->status,
              200);
    gets.emplace_back([&, i] {
      versions[static_cast<std::size_t>(i)] =
          s.client().Get(url)->get_header_value("X-Ivie-Scene-Version");
    });
  }
  first.join();
  for (auto& t : gets) t.join();
  // Every queued request got the frame of the final version; only it was rendered.
  for (const auto& v : versions) EXPECT_EQ(v, std::to_string(kBurst + 1));
  EXPECT_LE(stats.renders, 3);      // the first frame, the final one (and at most one in between)
  EXPECT_EQ(stats.max_running, 1);  // one session's frames never run at once
}

TEST_F(Http, IdleSessionsExpire) {
  auto o = options();
  o.session_ttl = std::chrono::milliseconds(150);
  test::Running s(o, test::fake_services(stats));
  auto c = s.client();
  const std::string id = create(c, kSmall);
  for (int i = 0; i < 4; ++i) {  // activity keeps it alive past the TTL
    std::this_thread::sleep_for(std::chrono::milliseconds(60));
    ASSERT_EQ(c.Get("/api/v1/sessions/" + id)->status, 200);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(400));
  EXPECT_EQ(error_field(c.Get("/api/v1/sessions/" + id), 404), "id");
}

TEST_F(Http, SessionLimitAnswers503WithRetryAfter) {
  auto o = options();
  o.max_sessions = 2;
  test::Running s(o, test::fake_services(stats));
  auto c = s.client();
  create(c, kSmall);
  const std::string second = create(c, kSmall);
  auto r = c.Post("/api/v1/sessions", kSmall.dump(), "application/json");
  error_field(r, 503);
  EXPECT_FALSE(r->get_header_value("Retry-After").empty());
  c.Delete("/api/v1/sessions/" + second);
  create(c, kSmall);
}

TEST_F(Http, TokenIsRequiredOnTheApi) {
  auto o = options();
  o.token = "s3cret";
  test::Running s(o, test::fake_services(stats));
  auto anon = s.client();
  EXPECT_EQ(error_field(anon.Get("/api/v1/volumes"), 401), "Authorization");
  EXPECT_EQ(error_field(s.client("wrong").Get("/api/v1/volumes"), 401), "Authorization");
  EXPECT_EQ(error_field(anon.Post("/api/v1/sessions", kSmall.dump(), "application/json"), 401),
            "Authorization");
  EXPECT_EQ(s.client("s3cret").Get("/api/v1/volumes")->status, 200);
  EXPECT_EQ(anon.Get("/healthz")->status, 200);
}

TEST_F(Http, CorsIsOffByDefaultAndConfigurable) {
  {
    test::Running s(options(), test::fake_services(stats));
    EXPECT_FALSE(s.client().Get("/healthz")->has_header("Access-Control-Allow-Origin"));
  }
  auto o = options();
  o.cors_origin = "http://viewer.example";
  test::Running s(o, test::fake_services(stats));
  auto c = s.client();
  EXPECT_EQ(c.Get("/healthz")->get_header_value("Access-Control-Allow-Origin"),
            "http://viewer.example");
  auto pre = c.Options("/api/v1/sessions");
  ASSERT_TRUE(pre);
  EXPECT_EQ(pre->status, 204);
  EXPECT_NE(pre->get_header_value("Access-Control-Allow-Methods").find("PATCH"), std::string::npos);
}

TEST_F(Http, DataRootEscapesAreRefused) {
  test::Running s(options(), test::fake_services(stats));
  auto c = s.client();
  auto post = [&](const std::string& path) {
    return c.Post("/api/v1/sessions", json{{"volume", {{"path", path}}}}.dump(),
                  "application/json");
  };
  EXPECT_EQ(error_field(post("../outside.vol"), 403), "volume.path");
  EXPECT_EQ(error_field(post("sub/../../outside.vol"), 403), "volume.path");
  EXPECT_EQ(error_field(post((data.base / "outside.vol").string()), 403), "volume.path");
  EXPECT_EQ(error_field(post("link-out.vol"), 403), "volume.path");
  EXPECT_EQ(error_field(post("missing.vol"), 404), "volume.path");
  EXPECT_EQ(error_field(post("README"), 400), "volume.path");
  EXPECT_EQ(post("link-in.vol")->status, 201);
  EXPECT_EQ(post("sub/../a.vol")->status, 201);
}

TEST_F(Http, MemoryBudgetUnloadsUnusedVolumesAndRefusesWhatCannotFit) {
  auto o = options();
  // Half of the budget is for volumes (http::plan_memory), 40000 bytes: a.vol is 4096 bytes,
  // b.vol and c.vol 32768 each: not b and c at once.
  o.memory_budget = 80000;
  o.frame_cache_bytes = o.memory_budget / 8;
  ASSERT_EQ(http::plan_memory(o).volumes, 40000u);
  test::Running s(o, test::fake_services(stats));
  auto c = s.client();
  const std::string b = create(c, {{"volume", {{"path", "sub/b.vol"}}}});
  // b is in use, so it stays: c cannot fit beside it.
  EXPECT_EQ(
      error_field(
          c.Post("/api/v1/sessions", R"({"volume": {"path": "c.vol"}})", "application/json"), 507),
      "volume.path");
  create(c, {{"volume", {{"path", "a.vol"}}}});  // 4096 fits beside b
  c.Delete("/api/v1/sessions/" + b);
  create(c, {{"volume", {{"path", "c.vol"}}}});  // b is unused now: unloaded to make room
  auto m = c.Get("/metrics")->body;
  EXPECT_NE(m.find("ivie_volumes_loaded 2"), std::string::npos) << m;
  EXPECT_NE(m.find("ivie_volume_bytes 36864"), std::string::npos) << m;
}

TEST_F(Http, MalformedRequestsGet4xxJsonNamingTheFieldAndTheServerKeepsServing) {
  auto o = options();
  o.max_body_bytes = 4096;
  test::Running s(o, test::fake_services(stats));
  auto c = s.client();
  const std::string id = create(c, kSmall);
  const std::string sess = "/api/v1/sessions/" + id;
  EXPECT_EQ(error_field(c.Post("/api/v1/sessions", "{not json", "application/json"), 400), "body");
  EXPECT_EQ(error_field(c.Post("/api/v1/sessions", "[1, 2]", "application/json"), 400), "body");
  EXPECT_EQ(error_field(c.Post("/api/v1/sessions", "", "application/json"), 400), "body");
  EXPECT_EQ(error_field(c.Post("/api/v1/sessions", R"({"colour": 1})", "application/json"), 400),
            "colour");
  EXPECT_EQ(
      error_field(c.Post("/api/v1/sessions", R"({"image": {"width": "wide"}})", "application/json"),
                  400),
      "image.width");
  EXPECT_EQ(error_field(c.Post("/api/v1/sessions", R"({"session": {"motion_budget_ms": -1}})",
                               "application/json"),
                        400),
            "session.motion_budget_ms");
  EXPECT_EQ(
      error_field(c.Post("/api/v1/sessions", R"({"volume": {"channel": 3}})", "application/json"),
                  400),
      "volume.channel");
  EXPECT_EQ(error_field(c.Patch(sess, R"({"camera": {"zoom": 0}})", "application/json"), 400),
            "camera.zoom");
  EXPECT_EQ(error_field(c.Patch(sess, R"({"render": {"mode": "xray"}})", "application/json"), 400),
            "render.mode");
  EXPECT_EQ(body(c.Get(sess))["camera"]["zoom"], 1);  // nothing of a refused PATCH was applied
  EXPECT_EQ(error_field(c.Get("/api/v1/nothing"), 404), "path");
  EXPECT_EQ(error_field(c.Put("/api/v1/sessions", "{}", "application/json"), 405), "method");
  EXPECT_EQ(error_field(c.Delete("/api/v1/volumes"), 405), "method");
  EXPECT_EQ(error_field(c.Get("/api/v1/sessions/not-an-id"), 400), "id");
  // An unknown id with this server's tag (docs/deploy.md) is 404: it ended or expired.
  EXPECT_EQ(error_field(c.Get(sess.substr(0, sess.size() - 24) + "0123456789abcdef01234567/frame"),
                        404),
            "id");
  EXPECT_EQ(error_field(c.Get(sess + "/frame?motion=2"), 400), "motion");
  EXPECT_EQ(error_field(c.Get(sess + "/frame?motion=yes"), 400), "motion");
  EXPECT_EQ(error_field(c.Get(sess + "/frame?quality=0"), 400), "quality");
  EXPECT_EQ(error_field(c.Get(sess + "/frame?format=gif"), 400), "format");
  EXPECT_EQ(error_field(c.Get(sess + "/frame?zoom=2"), 400), "zoom");
  EXPECT_EQ(error_field(c.Get(sess + "/histogram?bins=0"), 400), "bins");
  EXPECT_EQ(error_field(
                c.Post("/api/v1/sessions", std::string(8000, ' ') + "{}", "application/json"), 413),
            "body");
  EXPECT_EQ(error_field(c.Post("/api/v1/render", R"({"render": {"method": "reference"}})",
                               "application/json"),
                        422),
            "render.method");  // the fake workspace has only slices2d
  auto h = c.Get("/healthz");
  ASSERT_TRUE(h);
  EXPECT_EQ(h->status, 200);
  EXPECT_EQ(c.Get(sess + "/frame")->status, 200);
}

// A scene is JSON (issue 22): a body declared as another type is 415 on Content-Type, before it
// is read; no type, a JSON type with parameters or suffix, and curl -d's default form type (the
// README's examples) are read as JSON.
TEST_F(Http, AJsonBodyUnderAnotherDeclaredTypeIs415) {
  test::Running s(options(), test::fake_services(stats));
  auto c = s.client();
  const std::string id = create(c, kSmall);
  const std::string sess = "/api/v1/sessions/" + id;
  const std::string small = kSmall.dump();
  for (const char* type : {"text/plain", "text/plain; charset=utf-8", "application/xml"}) {
    EXPECT_EQ(error_field(c.Post("/api/v1/sessions", small, type), 415), "Content-Type") << type;
    EXPECT_EQ(error_field(c.Patch(sess, R"({"camera": {"zoom": 2}})", type), 415), "Content-Type")
        << type;
    EXPECT_EQ(error_field(c.Post("/api/v1/render", small, type), 415), "Content-Type") << type;
  }
  EXPECT_EQ(body(c.Get(sess))["camera"]["zoom"], 1) << "nothing of a refused PATCH was applied";
  for (const char* type : {"application/json", "Application/JSON; charset=utf-8",
                           "application/merge-patch+json", "application/x-www-form-urlencoded"})
    EXPECT_EQ(c.Post("/api/v1/sessions", small, type)->status, 201) << type;
  // No Content-Type at all (httplib's client would send text/plain): a raw request.
  const std::string bare =
      "POST /api/v1/sessions HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n"
      "Content-Length: " +
      std::to_string(small.size()) + "\r\n\r\n" + small;
  EXPECT_EQ(test::exchange(s.port(), bare).rfind("HTTP/1.1 201", 0), 0u) << "no type";
}

TEST_F(Http, HistogramCountsEveryVoxel) {
  test::Running s(options(), test::fake_services(stats));
  auto c = s.client();
  const std::string id =
      create(c, {{"volume", {{"path", "a.vol"}}}});  // 16^3, values (i+j+k) in 0..45
  auto r = c.Get("/api/v1/sessions/" + id + "/histogram?bins=46");
  ASSERT_EQ(r->status, 200) << r->body;
  const json h = body(r);
  EXPECT_EQ(h["range"], json({0.0, 45.0}));
  ASSERT_EQ(h["counts"].size(), 46u);
  // Bin width 45/46 < 1: value v lands in bin floor(v * 46 / 45); brute force the expected counts.
  std::vector<std::uint64_t> expect(46, 0);
  for (int k = 0; k < 16; ++k)
    for (int j = 0; j < 16; ++j)
      for (int i = 0; i < 16; ++i)
        ++expect[static_cast<std::size_t>(std::min(45, (i + j + k) * 46 / 45))];
  EXPECT_EQ(h["counts"].get<std::vector<std::uint64_t>>(), expect);
}

TEST_F(Http, BoundaryHistogramPassesTheQueryToTheFiltersModule) {
  test::Running s(options(), test::fake_services(stats));
  auto c = s.client();
  const std::string id = create(c, {{"volume", {{"path", "a.vol"}}}});
  const std::string url = "/api/v1/sessions/" + id + "/boundary-histogram";
  auto r = c.Get(url + "?threshold=50&bins=32&sigma=0.5&thin=false");
  ASSERT_EQ(r->status, 200) << r->body;
  const json h = body(r);
  // The reference: the filters module on the same field (the identity chain's output is the
  // volume itself) with the options the query spells; the server must add nothing else.
  filters::BoundaryOptions o;
  o.threshold = 50, o.bins = 32, o.presmooth = 0.5, o.thin = false;
  const json expect = filters::to_json(
      filters::boundary_histogram(*test::ramp_volume({16, 16, 16}, "a").channels[0], o));
  for (const char* key :
       {"lo", "hi", "bins", "counts", "iso_values", "threshold", "boundary_voxels"})
    EXPECT_EQ(h[key], expect[key]) << key;
  EXPECT_EQ(h["counts"].size(), 32u);
  EXPECT_GT(h["boundary_voxels"].get<double>(), 0);  // not vacuous: a ramp's gradient is everywhere
  // Several scales: one answer each, the first also at the top level.
  auto m = c.Get(url + "?scales=0,1,2");
  ASSERT_EQ(m->status, 200) << m->body;
  EXPECT_EQ(body(m)["scales"].size(), 3u);
  EXPECT_EQ(body(m)["scales"][0]["counts"], body(m)["counts"]);
  EXPECT_EQ(error_field(c.Get(url + "?threshold=101"), 400), "threshold");  // a percentile
  EXPECT_EQ(error_field(c.Get(url + "?bins=x"), 400), "bins");
  EXPECT_EQ(error_field(c.Get(url + "?sigma=-1"), 400), "sigma");
  EXPECT_EQ(error_field(c.Get(url + "?thin=maybe"), 400), "thin");
  EXPECT_EQ(error_field(c.Get(url + "?scales=1,,2"), 400), "scales");
  EXPECT_EQ(error_field(c.Get(url + "?colour=1"), 400), "colour");
  EXPECT_EQ(c.Get(url)->status, 200);  // and it keeps serving
}

TEST_F(Http, FramesAndHistogramsReportChainTimes) {
  test::Running s(options(), test::fake_services(stats));
  auto c = s.client();
  const std::string id = create(c, {{"volume", {{"path", "a.vol"}}}});
  auto f = c.Get("/api/v1/sessions/" + id + "/frame");
  ASSERT_EQ(f->status, 200);
  EXPECT_EQ(f->get_header_value("X-Ivie-Chain-Ms"), "0.00");  // the identity stand-in takes no time
  EXPECT_EQ(f->get_header_value("X-Ivie-Partial"), "0");
  const json h = body(c.Get("/api/v1/sessions/" + id + "/histogram"));
  EXPECT_TRUE(h["stage_ms"].is_array());
  EXPECT_EQ(h["lo"], 0.0);
  EXPECT_EQ(h["hi"], 45.0);
}

TEST_F(Http, DetachedNrrdDataFilesOutsideTheRootAreRefused) {
  // Real NRRD headers read by the volume module: a detached header names its data file.
  const std::string raw(64, '\x07');
  std::ofstream(data.base / "secret.raw", std::ios::binary) << raw;
  std::ofstream(data.root / "ok.raw", std::ios::binary) << raw;
  auto header = [&](const std::string& name, const std::string& file) {
    std::ofstream(data.root / name)
        << "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 4\nencoding: raw\ndata file: " << file
        << "\n";
  };
  header("up.nrrd", "../secret.raw");
  header("abs.nrrd", (data.base / "secret.raw").string());
  header("ok.nrrd", "ok.raw");
  http::Services services = test::fake_services(stats);
  services.volumes = store::default_source();
  test::Running s(options(), std::move(services));
  auto c = s.client();
  auto post = [&](const std::string& path) {
    return c.Post("/api/v1/sessions", json{{"volume", {{"path", path}}}}.dump(),
                  "application/json");
  };
  EXPECT_EQ(error_field(post("up.nrrd"), 403), "volume.path");
  EXPECT_EQ(error_field(post("abs.nrrd"), 403), "volume.path");
  EXPECT_EQ(post("ok.nrrd")->status, 201);  // a data file beside its header is fine
  std::set<std::string> names;
  const json list = body(c.Get("/api/v1/volumes"));
  for (const auto& v : list["volumes"]) names.insert(v["name"].get<std::string>());
  EXPECT_TRUE(names.count("ok.nrrd"));
  EXPECT_FALSE(names.count("up.nrrd"));
  EXPECT_FALSE(names.count("abs.nrrd"));
}

TEST_F(Http, StaticFilesAreServedWithoutEscapes) {
  const fs::path web = data.base / "web";
  fs::create_directories(web);
  std::ofstream(web / "index.html") << "<html>ivie</html>";
  std::ofstream(web / "app.js") << "let x = 1;";
  auto o = options();
  o.web_root = web;
  test::Running s(o, test::fake_services(stats));
  auto c = s.client();
  auto index = c.Get("/");
  ASSERT_EQ(index->status, 200);
  EXPECT_EQ(index->body, "<html>ivie</html>");
  EXPECT_NE(index->get_header_value("Content-Type").find("text/html"), std::string::npos);
  EXPECT_NE(c.Get("/app.js")->get_header_value("Content-Type").find("javascript"),
            std::string::npos);
  EXPECT_EQ(c.Get("/../root/a.vol")->status, 404);
  EXPECT_EQ(c.Get("/%2e%2e/outside.vol")->status, 404);
}

TEST_F(Http, ShutdownFinishesFramesInFlight) {
  test::FakeStats slow;
  auto s = std::make_unique<test::Running>(options(),
                                           test::fake_services(slow, 300.0 / (64 * 0.016384)));
  const std::string id = [&] {
    auto c = s->client();
    return create(c, kSmall);
  }();
  int status = 0;
  auto client = s->client();
  std::thread get([&] {
    auto r = client.Get("/api/v1/sessions/" + id + "/frame");
    status = r ? r->status : -static_cast<int>(r.error());
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  s.reset();  // stop() while the frame renders
  get.join();
  EXPECT_EQ(status, 200);
}

// Progressive stills (docs/api.md): a still that will take longer than about a frame answers a
// fast frame of the view at its full size at once (X-Ivie-Refining: 1), and the next request of
// that still joins its render in the background instead of drawing it again; a still known to be
// quick answers as before. The fake renderer paints slices mod 256: the fast frame draws fewer.
TEST_F(Http, AProgressiveStillAnswersAFastFrameThenTheRefinedStillOnce) {
  // 64 slices of 320x240 at 40 ms per slice-megapixel: a 198 ms still, a 33 ms budget.
  test::Running s(options(), test::fake_services(stats, 40.0));
  auto c = s.client();
  const std::string id = create(c, {{"image", {{"width", 320}, {"height", 240}}}});
  const std::string url = "/api/v1/sessions/" + id + "/frame";
  auto fast = c.Get(url + "?motion=0&progressive=1");
  ASSERT_EQ(fast->status, 200) << fast->body;
  EXPECT_EQ(fast->get_header_value("X-Ivie-Refining"), "1");
  EXPECT_EQ(fast->get_header_value("X-Ivie-Frame-Source"), "progressive");
  EXPECT_EQ(fast->get_header_value("X-Ivie-Motion"), "1");
  const Image quick = test::decode_frame(fast);
  EXPECT_EQ(std::pair(quick.width, quick.height), std::pair(320, 240));
  const int fast_slices = std::stoi(fast->get_header_value("X-Ivie-Slices"));
  EXPECT_LT(fast_slices, 64);

  auto still = c.Get(url + "?motion=0");
  ASSERT_EQ(still->status, 200) << still->body;
  const std::string source = still->get_header_value("X-Ivie-Frame-Source");
  EXPECT_TRUE(source == "refined" || source == "cache") << source;
  EXPECT_EQ(still->get_header_value("X-Ivie-Motion"), "0");
  EXPECT_EQ(std::stoi(still->get_header_value("X-Ivie-Slices")), 64);
  EXPECT_FALSE(still->has_header("X-Ivie-Refining"));
  EXPECT_EQ(test::decode_frame(still).pixel(10, 10)[0], 64);
  EXPECT_EQ(stats.renders, 2) << "the still was drawn again";
  EXPECT_EQ(still->get_header_value("ETag"),
            c.Get(url + "?motion=0&progressive=1")->get_header_value("ETag"));

  // A new view: its still is known to be slow now, and is answered progressively again.
  const std::string turn = json{{"camera", {{"azimuth_deg", 40}}}}.dump();
  auto again = c.Post(url + "?motion=0&progressive=1", turn, "application/json");
  ASSERT_EQ(again->status, 200) << again->body;
  EXPECT_EQ(again->get_header_value("X-Ivie-Refining"), "1");
  // A view changed before the refined still was asked for: that still is not the scene's now,
  // and the new view's still is drawn whole.
  const std::string turn2 = json{{"camera", {{"azimuth_deg", 80}}}}.dump();
  auto moved = c.Post(url + "?motion=0", turn2, "application/json");
  ASSERT_EQ(moved->status, 200) << moved->body;
  EXPECT_EQ(moved->get_header_value("X-Ivie-Frame-Source"), "render");
  EXPECT_EQ(std::stoi(moved->get_header_value("X-Ivie-Slices")), 64);

  // A session whose stills are quick (a generous budget) gets them directly.
  const std::string quick_id = create(c, {{"image", {{"width", 320}, {"height", 240}}},
                                          {"camera", {{"azimuth_deg", 120}}},
                                          {"session", {{"motion_budget_ms", 500}}}});
  const std::string quick_url = "/api/v1/sessions/" + quick_id + "/frame";
  ASSERT_EQ(c.Get(quick_url + "?motion=0&progressive=1")->get_header_value("X-Ivie-Refining"), "1");
  ASSERT_EQ(c.Get(quick_url + "?motion=0")->status, 200);
  const std::string turn3 = json{{"camera", {{"azimuth_deg", 160}}}}.dump();
  auto direct = c.Post(quick_url + "?motion=0&progressive=1", turn3, "application/json");
  ASSERT_EQ(direct->status, 200);
  EXPECT_EQ(direct->get_header_value("X-Ivie-Frame-Source"), "render");
  EXPECT_FALSE(direct->has_header("X-Ivie-Refining"));
  EXPECT_EQ(error_field(c.Get(url + "?progressive=2"), 400), "progressive");
}

// A request that joined a refined still which then stopped (the session's scene moved on, here by
// a PATCH of the same camera) draws the still itself: 200, never the stopped render's 499.
TEST_F(Http, ARequestJoiningARefinedStillThatStoppedDrawsItItself) {
  test::Running s(options(), test::fake_services(stats, 40.0));
  auto c = s.client();
  const json view = {{"camera", {{"azimuth_deg", 30}}}};
  const std::string id = create(c, {{"image", {{"width", 320}, {"height", 240}}}, {"camera", view["camera"]}});
  const std::string busy = create(c, {{"image", {{"width", 768}, {"height", 768}}}});
  const std::string url = "/api/v1/sessions/" + id + "/frame";
  // The one render thread is busy for ~1.5 s with another session's still; meanwhile the
  // progressive request queues its fast frame and its refined still, and a second request joins
  // the refined one.
  std::thread hold([&] { s.client().Get("/api/v1/sessions/" + busy + "/frame"); });
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  std::thread fast([&] {
    // Its fast frame shows the newest scene (the PATCH's version): no refinement is promised.
    EXPECT_EQ(s.client().Get(url + "?motion=0&progressive=1")->status, 200);
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  int status = 0;
  std::string source, slices, body;
  std::thread join([&] {
    auto r = s.client().Get(url + "?motion=0");
    if (!r) return;
    status = r->status, body = r->body;
    source = r->get_header_value("X-Ivie-Frame-Source"), slices = r->get_header_value("X-Ivie-Slices");
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  ASSERT_EQ(c.Patch("/api/v1/sessions/" + id, view.dump(), "application/json")->status, 200);
  for (std::thread* t : {&hold, &fast, &join}) t->join();
  EXPECT_EQ(status, 200) << body;
  EXPECT_EQ(source, "render");
  EXPECT_EQ(slices, "64");
}
