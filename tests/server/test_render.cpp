// The real server (volume loaders, GL and CPU renderers, chain evaluator) over HTTP: a frame is
// the library's render of the same scene, motion frames are cheaper, real volumes are listed.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <future>
#include <nlohmann/json.hpp>
#include <thread>

#include "../volume/files.h"
#include "harness.h"
#include "protocol/scene.h"
#include "raw_http.h"
#include "real_services.h"
#include "renderer/filters/evaluator.h"
#include "renderer/imageio/imageio.h"
#include "renderer/metrics/metrics.h"
#include "renderer/reference/reference.h"
#include "renderer/slices2d/slices2d.h"
#include "renderer/volume/demo.h"
#include "renderer/volume/load.h"

using namespace ivie;
using nlohmann::json;

namespace {

bool have_gl() {
  try {
    gl::Context::create();
    return true;
  } catch (const UserError&) {
    return false;
  }
}

// The mean of R, G and B over the image (0..255).
double brightness(const Image& img) {
  double sum = 0;
  for (std::size_t i = 0; i < img.rgba.size(); i += 4)
    sum += img.rgba[i] + img.rgba[i + 1] + img.rgba[i + 2];
  return sum / (3.0 * static_cast<double>(img.width) * img.height);
}

// The library's render of a scene on the demo volume, as ivie-render makes it.
Image library_render(const json& doc, Renderer& renderer) {
  const protocol::Scene scene = protocol::parse_scene(doc);
  const Volume v = make_demo_volume();
  filters::ChainEvaluator ev(std::size_t{256} << 20);
  const auto out =
      ev.evaluate(scene.chain, v.channels.at(static_cast<std::size_t>(scene.volume.channel)));
  RenderParams p = protocol::render_params(scene, out.field->box());
  p.point_map = out.point_map;
  return renderer.render({out.field, nullptr}, p).image;
}

// A view of the demo's microtubule channel with a chain, as a user would set it.
json scene(const std::string& method) {
  return {{"volume", {{"path", "demo"}, {"channel", 1}}},
          {"camera", {{"azimuth_deg", 35}, {"elevation_deg", 25}, {"zoom", 1.3}}},
          {"transfer",
           {{"chain", {{{"op", "gaussian"}, {"sigma", {1, 1, 0.5}}}}},
            {"colormap", {{150, 0, 0, 0, 0}, {400, 0.2, 0.8, 0.3, 0.05}, {1200, 1, 1, 0.6, 0.4}}}}},
          {"render", {{"method", method}}},
          {"image", {{"width", 128}, {"height", 128}, {"quality", 95}, {"subsampling", "444"}}}};
}

}  // namespace

TEST(ServerRender, Slices2dFrameMatchesTheLibraryRender) {
  if (!have_gl()) GTEST_SKIP() << "no GL context can be made here";
  test::Running s({}, test::real_services());
  auto c = s.client();
  auto r = c.Post("/api/v1/sessions", scene("slices2d").dump(), "application/json");
  ASSERT_EQ(r->status, 201) << r->body;
  const std::string id = json::parse(r->body)["id"];
  auto f = c.Get("/api/v1/sessions/" + id + "/frame");
  ASSERT_EQ(f->status, 200) << f->body;
  const Image served = test::decode_frame(f);
  ASSERT_EQ(served.width, 128);
  ASSERT_EQ(served.height, 128);
  auto ctx = gl::Context::create();
  Slices2dRenderer direct(ctx);
  const Image expect = library_render(scene("slices2d"), direct);
  // Same renderer, same scene: only JPEG at quality 95 with 4:4:4 chroma differs, which stays
  // above 40 dB (the issue's bound) on smooth rendered images.
  EXPECT_GE(metrics::psnr(served, expect), 40.0);
}

TEST(ServerRender, ReferenceFrameMatchesTheLibraryRender) {
  test::Running s({}, test::real_services());
  auto c = s.client();
  json doc = scene("reference");
  doc["image"]["width"] = 64;  // the CPU ray caster in double precision: keep it small
  doc["image"]["height"] = 64;
  auto f = c.Post("/api/v1/render", doc.dump(), "application/json");
  ASSERT_EQ(f->status, 200) << f->body;
  ReferenceRenderer direct;
  EXPECT_GE(metrics::psnr(test::decode_frame(f), library_render(doc, direct)),
            40.0);  // as above: JPEG q95 4:4:4 only
}

// Fewer slices is the structural claim; that they cost less is bench_server's figure (its motion
// and still rows, docs/bench/server.txt): a frame's time on a busy machine is not the test's.
TEST(ServerRender, Slices2dMotionFramesUseFewerSlices) {
  if (!have_gl()) GTEST_SKIP() << "no GL context can be made here";
  test::Running s({}, test::real_services());
  auto c = s.client();
  json doc = scene("slices2d");
  doc["image"] = {{"width", 256}, {"height", 256}};
  doc["session"] = {{"motion_budget_ms", 4}};  // tight enough that llvmpipe and GPUs both cut
  auto r = c.Post("/api/v1/sessions", doc.dump(), "application/json");
  ASSERT_EQ(r->status, 201) << r->body;
  const std::string url = "/api/v1/sessions/" + std::string(json::parse(r->body)["id"]) + "/frame";
  auto still = c.Get(url);
  ASSERT_EQ(still->status, 200);
  c.Get(url + "?motion=1");  // warm-up: the texture upload, and the model's first point
  const int still_slices = std::stoi(still->get_header_value("X-Ivie-Slices"));
  for (int i = 0; i < 5; ++i) {
    c.Patch(url.substr(0, url.size() - 6), json{{"camera", {{"azimuth_deg", 35 + 3 * i}}}}.dump(),
            "application/json");
    auto m = c.Get(url + "?motion=1");
    ASSERT_EQ(m->status, 200);
    EXPECT_LT(std::stoi(m->get_header_value("X-Ivie-Slices")), still_slices);
    EXPECT_EQ(test::decode_frame(m).width, 256);
  }
}

TEST(ServerRender, ListsTheSharedVolumes) {
  http::Options o;
  o.data_root = IVIE_SHARED_DATA;
  if (!std::filesystem::is_directory(o.data_root))
    GTEST_SKIP() << "no shared data at " << IVIE_SHARED_DATA;
  test::Running s(o, test::real_services());
  auto r = s.client().Get("/api/v1/volumes");
  ASSERT_EQ(r->status, 200);
  bool embryo = false;
  const json list = json::parse(r->body)["volumes"];
  for (const auto& v : list)
    if (v["name"] == "embryo.nrrd") {
      embryo = true;
      EXPECT_EQ(v["dims"], json({256, 256, 256}));  // data/README.md
      EXPECT_EQ(v["type"], "uint8");
    }
  EXPECT_TRUE(embryo);
}

namespace {
using Clock = std::chrono::steady_clock;
double ms_since(Clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
}
}  // namespace

TEST(ServerRender, EmbryoWithTheDefaultSceneThroughThePool) {
  // Regression: this request once crashed a render thread inside Slices2dRenderer::draw_slices.
  if (!have_gl()) GTEST_SKIP() << "no GL context can be made here";
  const std::filesystem::path file = std::filesystem::path(IVIE_SHARED_DATA) / "embryo.nrrd";
  if (!std::filesystem::is_regular_file(file)) GTEST_SKIP() << "no " << file;
  http::Options o;
  o.data_root = IVIE_SHARED_DATA;
  test::Running s(o, test::real_services());
  auto c = s.client();
  const json doc = {{"volume", {{"path", "embryo.nrrd"}}},
                    {"image", {{"width", 128}, {"height", 128}}}};
  for (int i = 0; i < 2; ++i) {  // twice: the second frame reuses the uploaded stacks
    auto r = c.Post("/api/v1/render", doc.dump(), "application/json");
    ASSERT_TRUE(r) << "no answer: the server died";
    ASSERT_EQ(r->status, 200) << r->body;
    const Image img = test::decode_frame(r);
    EXPECT_EQ(img.width, 128);
    EXPECT_EQ(img.height, 128);
  }
  EXPECT_EQ(c.Get("/healthz")->status, 200);  // still serving
}

TEST(ServerRender, MotionAfterAChainEditUsesOnlyItsSlicesAndTheNextStillIsWhole) {
  if (!have_gl()) GTEST_SKIP() << "no GL context can be made here";
  const std::filesystem::path file = std::filesystem::path(IVIE_SHARED_DATA) / "embryo.nrrd";
  if (!std::filesystem::is_regular_file(file)) GTEST_SKIP() << "no " << file;
  // A median costs per output voxel; looking down z the motion frame computes 32 of the 256
  // layers (each with a halo of 1 on either side: 96 layers' input), the whole chain all 256.
  // The slice count is the claim here; what the part costs against the whole chain is
  // bench_filters' "slices 24..40 of the cold chain" against its "cold evaluate".
  const json chain = {{{"op", "median"}, {"size", 3}}};
  const Volume embryo = load_volume(file.string());
  http::Options o;
  o.data_root = IVIE_SHARED_DATA;
  test::Running s(o, test::real_services());
  auto c = s.client();
  // One slice per layer, as asked (not the error target's choice): the still compared below is
  // the direct render of the same scene.
  const int full_slices = static_cast<int>(embryo.dims()[2]);
  json doc = {{"volume", {{"path", "embryo.nrrd"}}},
              {"transfer", {{"colormap", {{40, 0, 0, 0, 0}, {150, 1, 0.9, 0.7, 0.1}}}}},
              {"render", {{"slices", full_slices}}},
              {"image", {{"width", 128}, {"height", 128}}}};
  auto r = c.Post("/api/v1/sessions", doc.dump(), "application/json");
  ASSERT_EQ(r->status, 201) << r->body;
  const std::string sess = "/api/v1/sessions/" + std::string(json::parse(r->body)["id"]);
  const auto first = c.Get(sess + "/frame");
  ASSERT_EQ(first->status, 200);
  ASSERT_EQ(std::stoi(first->get_header_value("X-Ivie-Slices")), full_slices);
  for (int i = 0; i < 4; ++i) {  // the model learns this view's cost
    c.Patch(sess, json{{"camera", {{"azimuth_deg", i}}}}.dump(), "application/json");
    c.Get(sess + "/frame?motion=1");
  }
  ASSERT_EQ(
      c.Patch(sess, json{{"transfer", {{"chain", chain}}}}.dump(), "application/json")->status,
      200);
  auto m = c.Get(sess + "/frame?motion=1");
  ASSERT_EQ(m->status, 200) << m->body;
  EXPECT_EQ(m->get_header_value("X-Ivie-Partial"), "1");
  EXPECT_LE(std::stoi(m->get_header_value("X-Ivie-Slices")), full_slices / 8);
  // The next still frame: the whole chain (finished in the background), as a fresh render.
  auto still = c.Get(sess + "/frame?format=png");
  ASSERT_EQ(still->status, 200);
  EXPECT_EQ(still->get_header_value("X-Ivie-Partial"), "0");
  const Image served = imageio::decode_png(
      {reinterpret_cast<const std::uint8_t*>(still->body.data()), still->body.size()});
  doc["transfer"]["chain"] = chain;
  doc["camera"] = {{"azimuth_deg", 3}};
  const protocol::Scene scene = protocol::parse_scene(doc);
  filters::ChainEvaluator ev(std::size_t{256} << 20);
  const auto out = ev.evaluate(scene.chain, embryo.channels.at(0));
  RenderParams p = protocol::render_params(scene, out.field->box());
  p.point_map = out.point_map;
  auto ctx = gl::Context::create();
  Slices2dRenderer direct(ctx);
  // PNG is lossless and the renderer deterministic: the same pixels (PSNR is infinite then).
  EXPECT_GE(metrics::psnr(served, direct.render({out.field, nullptr}, p).image), 60.0);
}

// render.target_db (CONTRACT "Accuracy target"): a still says its estimate; a lower target
// draws fewer slices; a motion frame has no estimate; explicit slices are drawn as asked.
TEST(ServerRender, StillsAreDrawnToTheTargetAndSayTheirEstimate) {
  if (!have_gl()) GTEST_SKIP() << "no GL context can be made here";
  test::Running s({}, test::real_services());
  auto c = s.client();
  // A stateless still's X-Ivie-Estimated-Db ("" when absent) and X-Ivie-Slices.
  auto still = [&](const json& render) {
    const json doc = {{"volume", {{"path", "demo"}}},
                      {"camera", {{"azimuth_deg", 25}, {"elevation_deg", 15}}},
                      {"render", render},
                      {"image", {{"width", 160}, {"height", 160}}}};
    auto r = c.Post("/api/v1/render", doc.dump(), "application/json");
    EXPECT_EQ(r->status, 200) << r->body;
    return std::pair{r->get_header_value("X-Ivie-Estimated-Db"),
                     std::stoi(r->get_header_value("X-Ivie-Slices"))};
  };
  std::map<int, int> slices;
  for (int t : {30, 50}) {
    // The class learns its rung over a few stills of the same view.
    std::pair<std::string, int> r;
    for (int k = 0; k < 3; ++k) r = still({{"method", "slices2d"}, {"target_db", t}});
    ASSERT_FALSE(r.first.empty()) << t;
    EXPECT_GE(std::stod(r.first), t - 1.0);
    slices[t] = r.second;
  }
  EXPECT_LT(slices[30], slices[50]);
  const auto asked = still({{"method", "slices2d"}, {"slices", 37}});
  EXPECT_EQ(asked.second, 37);
  EXPECT_FALSE(asked.first.empty());
  auto sess = c.Post("/api/v1/sessions", json{{"volume", {{"path", "demo"}}}}.dump(), "application/json");
  ASSERT_EQ(sess->status, 201);
  auto m = c.Get("/api/v1/sessions/" + json::parse(sess->body)["id"].get<std::string>() +
                 "/frame?motion=1");
  ASSERT_EQ(m->status, 200);
  EXPECT_FALSE(m->has_header("X-Ivie-Estimated-Db"));
}

TEST(ServerRender, EveryGlMethodOfTheRegistryRenders) {
  if (!have_gl()) GTEST_SKIP() << "no GL context can be made here";
  test::Running s({}, test::real_services());
  auto c = s.client();
  for (const std::string method : {"slices2d", "raycast"}) {
    json doc = scene(method);
    doc["image"] = {{"width", 64}, {"height", 64}};
    auto f = c.Post("/api/v1/render", doc.dump(), "application/json");
    ASSERT_EQ(f->status, 200) << method << ": " << f->body;
    EXPECT_EQ(f->get_header_value("X-Ivie-Method"), method);
    EXPECT_EQ(test::decode_frame(f).width, 64);
  }
}

// render.method "auto": frames never wait for the calibration (it runs on its own thread; its
// cache goes to this test's own folder): until /healthz says it is ready they are drawn by the
// provisional choice, then by the calibrated one, for stills and motion frames alike, and each
// frame says which method drew it.
TEST(ServerRender, AutoIsProvisionalUntilCalibratedThenTheCalibratedChoice) {
  const auto cache =
      std::filesystem::temp_directory_path() / ("ivie_auto_" + std::to_string(::getpid()));
  ::setenv("XDG_CACHE_HOME", cache.c_str(), 1);
  test::Running s({}, test::real_services());
  auto c = s.client();
  EXPECT_EQ(json::parse(c.Get("/healthz")->body)["auto"]["state"], "idle")
      << "nothing measured before a frame asks for auto";
  json doc = scene("auto");
  doc["image"] = {{"width", 64}, {"height", 64}};
  auto r = c.Post("/api/v1/sessions", doc.dump(), "application/json");
  ASSERT_EQ(r->status, 201) << r->body;
  const std::string id = json::parse(r->body)["id"];
  const auto frame_method = [&](const char* motion) {
    auto f = c.Get("/api/v1/sessions/" + id + "/frame?motion=" + motion);
    EXPECT_EQ(f->status, 200) << f->body;
    EXPECT_EQ(test::decode_frame(f).width, 64);
    return f->get_header_value("X-Ivie-Method");
  };
  const bool gl = have_gl();
  const auto t0 = std::chrono::steady_clock::now();
  // The first frame starts the calibration and, far quicker than it, is drawn provisionally.
  EXPECT_EQ(frame_method("0"), autoselect::provisional_setting(false, gl).method);
  json state = json::parse(c.Get("/healthz")->body)["auto"];
  while (state["state"] == "measuring" &&
         std::chrono::steady_clock::now() - t0 < std::chrono::minutes(4)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    state = json::parse(c.Get("/healthz")->body)["auto"];
  }
  ASSERT_EQ(state["state"], "ready") << state.dump();
  EXPECT_FALSE(state["from_cache"].get<bool>()) << "measured here, in a fresh cache";
  EXPECT_EQ(frame_method("0"), state["still"]["method"]);
  EXPECT_EQ(frame_method("1"), state["motion"]["method"]);
  // Later stills of this scene try the other methods once each (a trial far slower than the
  // fastest measured is stopped and drawn by another), then keep the fastest measured
  // (autoselect::SceneChooser, tested there): every answer is a 200 from a candidate, and the
  // choice settles.
  std::vector<std::string> drawn;
  for (int i = 0; i < 8; ++i) {
    c.Patch("/api/v1/sessions/" + id, json{{"camera", {{"azimuth_deg", 40 + 7 * i}}}}.dump(), "application/json");
    drawn.push_back(frame_method("0"));
  }
  for (const std::string& m : drawn)
    EXPECT_TRUE(m == "slices2d" || m == "shearwarp" || m == "raycast" || m == "slices3d") << m;
  EXPECT_EQ(drawn[5], drawn[7]) << "settled after the trials";
  EXPECT_EQ(drawn[6], drawn[7]) << "settled after the trials";
  EXPECT_TRUE(std::filesystem::exists(cache / "ivie" / "auto.json")) << "the calibration is cached";
  std::filesystem::remove_all(cache);
}

// A reference frame of the demo's two channels under faint maps (no ray terminates early), lit,
// size x size: each sample costs far more than the admission estimate assumes.
namespace {
json faint_lit_demo(int size) {
  const json faint = {{0, 0, 0, 0, 0.001}, {4000, 1, 1, 1, 0.01}};
  return {{"volume", {{"path", "demo"}}},
          {"camera", {{"azimuth_deg", 35}, {"elevation_deg", 25}, {"zoom", 1.3}}},
          {"channels", {{{"channel", 0}, {"colormap", faint}}, {{"channel", 1}, {"colormap", faint}}}},
          {"render",
           {{"method", "reference"},
            {"shading", {{"ambient", 0.3}, {"diffuse", 0.7}, {"specular", 0.2}}}}},
          {"image", {{"width", size}, {"height", size}}}};
}
}  // namespace

TEST(ServerRender, AReferenceFrameOverTheLimitStopsAndAnswers503) {
  http::Options o;
  o.max_frame_ms = std::chrono::milliseconds(500);
  test::Running s(o, test::real_services());
  auto c = s.client();
  // 256^2 rays through the demo at the default step: ~2.8e7 samples, an estimate of ~1.4 s (so
  // admitted: under 4 limits). Both channels under faint maps (no ray terminates early) and lit:
  // each sample costs far more than the estimate assumes, 5.5 s on an idle 2-core machine (one
  // opaque channel took 0.34 s there, under the limit), so the limit stops it while rendering.
  const json doc = faint_lit_demo(256);
  // Loads the demo (0.4 s of CPU under ASan) before the clock starts.
  const json small = faint_lit_demo(8);
  ASSERT_EQ(c.Post("/api/v1/render", small.dump(), "application/json")->status, 200);
  const auto t0 = Clock::now();
  auto r = c.Post("/api/v1/render", doc.dump(), "application/json");
  const double ms = ms_since(t0);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 503) << r->body;
  EXPECT_EQ(json::parse(r->body)["error"]["code"], "frame_timeout");
  // Stopped while rendering, not checked after: the limit (0.5 s) plus one row (20 ms here, a
  // few times that under ASan or TSan) and the answer, against 5.5 s for the whole frame on an
  // idle machine (and as many times more as an instrumented build is slower). 3 s is six times
  // the limit and still under the whole frame wherever it runs.
  EXPECT_LT(ms, 3000);
  EXPECT_EQ(c.Get("/healthz")->status, 200);
}

// "What was seen" 8 (issue 9): a client that left a 1024^2 reference render kept the only render
// thread busy to the end, and another session's small frame then took 24.7 s. The reference
// polls whether its client is still connected once per row: once the client has gone the frame
// stops within about a row, and the other session's frame answers promptly.
TEST(ServerRender, AFrameWhoseClientLeftFreesTheRenderThread) {
  http::Options o;
  o.max_frame_ms = std::chrono::milliseconds(300000);  // the time limit is not what stops it
  test::Running s(o, test::real_services());
  auto c = s.client();
  // The faint, lit scene of the test above at 1024^2: 16 times its 5.5 s on an idle machine, so
  // ~90 s of rendering (admitted: its estimate, ~22 s, is far under 4 limits).
  const json big = faint_lit_demo(1024);
  // The other session: a 64^2 reference frame (tens of ms), rendered once so that the demo is
  // loaded and the first frame's costs are paid before the measurement.
  const json small = {{"volume", {{"path", "demo"}}},
                      {"render", {{"method", "reference"}}},
                      {"image", {{"width", 64}, {"height", 64}}}};
  auto r = c.Post("/api/v1/sessions", small.dump(), "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const std::string frame = "/api/v1/sessions/" + json::parse(r->body)["id"].get<std::string>() +
                            "/frame";
  ASSERT_EQ(c.Get(frame)->status, 200);

  const auto busy = [&] {
    const auto m = c.Get("/metrics");
    return m && m->body.find("\nivie_render_busy 1\n") != std::string::npos;
  };
  {
    test::Socket gone = test::start_connect(s.port());
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    ASSERT_TRUE(test::wait_writable(gone, deadline));
    ASSERT_TRUE(test::send_all(gone, test::http_request("POST", "/api/v1/render", big.dump()),
                               deadline));
    while (!busy() && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    ASSERT_TRUE(busy()) << "the big frame never started rendering";
    std::this_thread::sleep_for(std::chrono::milliseconds(300));  // well into its rows
    ASSERT_TRUE(busy()) << "the big frame ended by itself: nothing to abandon";
  }  // the client leaves
  const auto t0 = Clock::now();
  r = c.Post(frame, R"({"camera":{"azimuth_deg":50}})", "application/json");  // not cached
  const double ms = ms_since(t0);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
  std::printf("the other session's frame after the client left: %.0f ms\n", ms);
  // A row of the big frame costs ~0.1 s (90 s / 1024 rows) and the small frame tens of ms: 20 s
  // detects a render thread held to the end (~90 s on an idle machine, longer wherever the
  // build or the machine is slower) and is a hundred times the row and the frame, so that an
  // instrumented build on a loaded machine does not miss it.
  EXPECT_LT(ms, 20000);
}

// Issue 23 item 1: a 4096² slices2d frame answered 200 after 29.5 s against the 10 s limit,
// and two of them held another session's 128² frame for 51.7 s. Now the GL methods draw in
// pieces that poll the limit, and a heavy still never takes the last render thread: the big
// frame answers 503 at its limit while the other session's small frames keep coming.
TEST(ServerRender, AHugeGlFrameStopsAtTheLimitWhileOtherSessionsFramesKeepComing) {
  http::Options o;
  o.render_threads = 2;  // a heavy still keeps one free
  o.max_frame_ms = std::chrono::milliseconds(2000);
  test::Running s(o, test::real_services());
  auto c = s.client();
  // The lit two-channel demo through the sample model's slice pass: at 4096² minutes of
  // llvmpipe work (1280x800 takes seconds), so the limit, not the end, stops it.
  const json big = {{"volume", {{"path", "demo"}}},
                    {"render",
                     {{"method", "slices2d"},
                      {"shading", {{"ambient", 0.3}, {"diffuse", 0.7}, {"specular", 0.2}}}}},
                    {"image", {{"width", 4096}, {"height", 4096}}}};
  const json small = {{"volume", {{"path", "demo"}}},
                      {"render", {{"method", "slices2d"}}},
                      {"image", {{"width", 64}, {"height", 64}}}};
  auto r = c.Post("/api/v1/sessions", small.dump(), "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const std::string frame =
      "/api/v1/sessions/" + json::parse(r->body)["id"].get<std::string>() + "/frame";
  ASSERT_EQ(c.Get(frame)->status, 200);  // the demo loaded, its textures made

  auto answer = std::async(std::launch::async, [&] {
    auto bc = s.client();
    bc.set_read_timeout(300, 0);
    auto br = bc.Post("/api/v1/render", big.dump(), "application/json");
    return std::pair{br ? br->status : -1, br ? br->body : std::string()};
  });
  // Small frames of new views (none cached) while the big one renders.
  int small_frames = 0;
  for (int az = 0; answer.wait_for(std::chrono::milliseconds(0)) != std::future_status::ready;
       az += 3) {
    auto f = c.Post(frame, json{{"camera", {{"azimuth_deg", az}}}}.dump(), "application/json");
    ASSERT_TRUE(f);
    ASSERT_EQ(f->status, 200) << f->body;
    ++small_frames;
  }
  const auto [status, body] = answer.get();
  if (status == 200)
    GTEST_SKIP() << "this device drew a 4096² lit frame under 2 s: nothing to stop";
  EXPECT_EQ(status, 503) << body;
  EXPECT_EQ(json::parse(body)["error"]["code"], "frame_timeout");
  // Behind a single render thread, or two taken by heavy frames, the first small frame would
  // have waited for the big one's end, and the loop would have ended after it: one frame. A 64²
  // frame takes milliseconds (tens under a sanitizer) against the 2 s limit.
  std::printf("small frames while the big one rendered: %d\n", small_frames);
  EXPECT_GE(small_frames, 2);
}

// A frame of more samples than --max-frame-samples is refused before it takes a render thread,
// naming the limit and the field to lower.
TEST(ServerRender, AFrameOverTheSampleLimitIsRefusedUpFront) {
  http::Options o;
  o.max_frame_samples = 1e8;
  test::Running s(o, test::real_services());
  auto c = s.client();
  json doc = {{"volume", {{"path", "demo"}}}, {"image", {{"width", 2048}, {"height", 2048}}}};
  auto r = c.Post("/api/v1/render", doc.dump(), "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 422) << r->body;
  const json e = json::parse(r->body)["error"];
  EXPECT_EQ(e["code"], "too_costly");
  EXPECT_EQ(e["field"], "image.width");
  EXPECT_NE(e["message"].get<std::string>().find("--max-frame-samples"), std::string::npos);
  doc["image"] = {{"width", 128}, {"height", 128}};  // 1.6e4 pixels x the demo's diagonal
  r = c.Post("/api/v1/render", doc.dump(), "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(c.Get("/metrics")->status, 200);
}

// Shear-warp polls the limit too, once per band of intermediate rows: a shaded frame (its
// general path, its planes refined at this size) under a 5 ms limit stops and answers 503; the
// same frame without a limit renders (under the server's default 10 s limit, a CI run's ASan
// build on a loaded machine ran past it).
TEST(ServerRender, AShearWarpFrameOverTheLimitStopsAndAnswers503) {
  json doc = scene("shearwarp");
  doc["render"]["shading"] = {{"ambient", 0.3}, {"diffuse", 0.7}, {"specular", 0.2}};
  doc["image"] = {{"width", 256}, {"height", 256}};
  http::Options o;
  o.max_frame_ms = std::chrono::milliseconds(5);
  {
    test::Running s(o, test::real_services());
    auto r = s.client().Post("/api/v1/render", doc.dump(), "application/json");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 503) << r->body;
    EXPECT_EQ(json::parse(r->body)["error"]["code"], "frame_timeout");
  }
  o.max_frame_ms = std::chrono::milliseconds(0);  // no limit
  test::Running s(o, test::real_services());
  auto c = s.client();
  c.set_read_timeout(300, 0);
  const auto r = c.Post("/api/v1/render", doc.dump(), "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
}

// volume.time: each time point of a 4-D stack is a volume of its own. The listing says how many
// there are; a session opens at the first, a PATCH moves it to another and keeps its channels
// (colour maps and chains), each shows its own samples, and one past the last is refused on
// volume.time with the session left where it was.
class ServerTimePoints : public test::TempDir {};

TEST_F(ServerTimePoints, APatchOfVolumeTimeShowsThatTimePoint) {
  test::TiffSpec t;
  t.width = t.height = 24;
  t.pages = 2 * 6 * 3;  // 2 channels x 6 slices x 3 frames (ImageJ's order: time slowest)
  t.description = "ImageJ=1.54f\nimages=36\nchannels=2\nslices=6\nframes=3\nhyperstack=true\n";
  // A bright cube whose side grows with the time point: every frame looks different.
  t.value = [](std::uint32_t page, std::uint32_t x, std::uint32_t y) {
    const std::uint32_t frame = page / 12, z = page / 2 % 6, half = 3 + 3 * frame;
    const auto in = [&](std::uint32_t v, std::uint32_t c) {
      return v + half >= c && v <= c + half;
    };
    return in(x, 12) && in(y, 12) && in(z * 4, 12) ? 3000.0 : 50.0;
  };
  test::write_tiff(path("cell.tif"), t);
  http::Options o;
  o.data_root = std::filesystem::path(path("cell.tif")).parent_path();
  test::Running s(o, test::real_services());
  auto c = s.client();
  bool listed = false;
  const json listing = json::parse(c.Get("/api/v1/volumes")->body);
  for (const json& v : listing["volumes"])
    if (v["name"] == "cell.tif") {
      listed = true;
      EXPECT_EQ(v["times"], 3);
    }
  EXPECT_TRUE(listed) << listing.dump();

  json doc = {{"volume", {{"path", "cell.tif"}}},
              {"render", {{"method", "shearwarp"}}},
              {"image", {{"width", 64}, {"height", 64}}}};
  auto r = c.Post("/api/v1/sessions", doc.dump(), "application/json");
  ASSERT_EQ(r->status, 201) << r->body;
  const std::string at = "/api/v1/sessions/" + json::parse(r->body)["id"].get<std::string>();
  const json channels = json::parse(c.Get(at)->body)["channels"];
  ASSERT_EQ(channels.size(), 2u);
  std::vector<double> lit(3);  // the frame's mean brightness at each time point
  Image at_two;                // the session's frame of time point 2
  for (int time : {0, 2, 1}) {
    if (time) {
      auto p = c.Patch(at, json{{"volume", {{"time", time}}}}.dump(), "application/json");
      ASSERT_EQ(p->status, 200) << p->body;
    }
    const json held = json::parse(c.Get(at)->body);
    EXPECT_EQ(held["volume"]["time"], time);
    EXPECT_EQ(held["channels"], channels) << "the channels stay as they were";
    auto f = c.Get(at + "/frame");
    ASSERT_EQ(f->status, 200) << f->body;
    const Image img = test::decode_frame(f);
    lit[static_cast<std::size_t>(time)] = brightness(img);
    if (time == 2) at_two = img;
  }
  // The cube grows with time: 0 < 1 < 2 in brightness, by clear margins.
  EXPECT_LT(lit[0] * 1.3, lit[2]) << lit[0] << " " << lit[1] << " " << lit[2];
  EXPECT_LT(lit[0] * 1.1, lit[1]);
  EXPECT_LT(lit[1] * 1.1, lit[2]);

  // A stateless render (what the client's movie over time asks for) at a time point draws the
  // session's image of it, pixel for pixel.
  doc["volume"]["time"] = 2;
  doc["channels"] = channels;
  auto rendered = c.Post("/api/v1/render", doc.dump(), "application/json");
  ASSERT_EQ(rendered->status, 200) << rendered->body;
  EXPECT_EQ(test::decode_frame(rendered), at_two);

  auto bad = c.Patch(at, R"({"volume":{"time":3}})", "application/json");
  ASSERT_EQ(bad->status, 400) << bad->body;
  const json e = json::parse(bad->body)["error"];
  EXPECT_EQ(e["field"], "volume.time");
  EXPECT_NE(e["message"].get<std::string>().find("0 to 2"), std::string::npos) << e.dump();
  EXPECT_EQ(e["message"].get<std::string>().find(o.data_root.string()), std::string::npos)
      << "the server's folders stay private";
  EXPECT_EQ(json::parse(c.Get(at)->body)["volume"]["time"], 1) << "the session did not move";
}

// volume.spacing (CONTRACT "Accuracy target and large volumes"): a scene's voxel size replaces
// the file's, and the world box follows. The independent reference is the same samples in a file
// that stores that spacing: the frames must be the same pixels. The listing keeps the file's.
class ServerVolumeSpacing : public test::TempDir {};

TEST_F(ServerVolumeSpacing, TheScenesSpacingDrawsWhatAFileWithThatSpacingDraws) {
  // A 16x12x8 ball off the centre, so that a taller box moves and stretches it in the view.
  std::string samples;
  for (int k = 0; k < 8; ++k)
    for (int j = 0; j < 12; ++j)
      for (int i = 0; i < 16; ++i)
        samples += static_cast<char>(
            (i - 6) * (i - 6) + (j - 6) * (j - 6) + (k - 4) * (k - 4) < 16 ? 200 : 10);
  const auto nrrd = [&](const std::string& name, const std::string& spacings) {
    test::write_bytes(path(name),
                      "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 16 12 8\nspacings: " + spacings +
                          "\nendian: little\nencoding: raw\n\n" + samples);
  };
  nrrd("flat.nrrd", "1 1 1");
  nrrd("tall.nrrd", "1 1 3");
  http::Options o;
  o.data_root = std::filesystem::path(path("flat.nrrd")).parent_path();
  test::Running s(o, test::real_services());
  auto c = s.client();
  const auto scene = [](const std::string& file) {
    return json{{"volume", {{"path", file}}},
                {"camera", {{"azimuth_deg", 40}, {"elevation_deg", 20}}},
                {"transfer", {{"colormap", {{10, 0, 0, 0, 0}, {200, 1, 1, 1, 0.5}}}}},
                // Planes as asked: at slices 0 each still's rung is what its class learned.
                {"render", {{"method", "shearwarp"}, {"slices", 24}}},
                {"image", {{"width", 64}, {"height", 64}, {"format", "png"}}}};
  };
  const auto png = [](const httplib::Result& r) {
    EXPECT_EQ(r->status, 200) << r->body;
    return imageio::decode_png(
        {reinterpret_cast<const std::uint8_t*>(r->body.data()), r->body.size()});
  };
  const auto render = [&](const json& doc) {
    return png(c.Post("/api/v1/render", doc.dump(), "application/json"));
  };
  const Image tall = render(scene("tall.nrrd"));
  const Image flat = render(scene("flat.nrrd"));
  ASSERT_NE(tall, flat) << "the two spacings draw different pictures";
  json respaced = scene("flat.nrrd");
  respaced["volume"]["spacing"] = {1, 1, 3};
  EXPECT_EQ(render(respaced), tall);
  // The file's own spacing given again is the file as it is.
  respaced["volume"]["spacing"] = {1, 1, 1};
  EXPECT_EQ(render(respaced), flat);

  // A session: a PATCH of the spacing alone, held and drawn; another file drops it.
  auto r = c.Post("/api/v1/sessions", scene("flat.nrrd").dump(), "application/json");
  ASSERT_EQ(r->status, 201) << r->body;
  const std::string at = "/api/v1/sessions/" + json::parse(r->body)["id"].get<std::string>();
  auto p = c.Patch(at, R"({"volume":{"spacing":[1,1,3]}})", "application/json");
  ASSERT_EQ(p->status, 200) << p->body;
  EXPECT_EQ(json::parse(c.Get(at)->body)["volume"]["spacing"], json({1, 1, 3}));
  EXPECT_EQ(png(c.Get(at + "/frame?format=png")), tall);
  p = c.Patch(at, R"({"volume":{"path":"tall.nrrd"}})", "application/json");
  ASSERT_EQ(p->status, 200) << p->body;
  EXPECT_FALSE(json::parse(c.Get(at)->body)["volume"].contains("spacing"));
  const json listed = json::parse(c.Get("/api/v1/volumes")->body);  // alive through the loop
  for (const json& v : listed["volumes"])
    if (v["name"] == "flat.nrrd") {
      EXPECT_EQ(v["spacing"], json({1, 1, 1})) << "the file's";
    }

  // Bad values: 400, naming volume.spacing (and the entry at fault).
  for (const auto& [bad, field] :
       std::vector<std::pair<json, std::string>>{{{1, 0, 1}, "volume.spacing[1]"},
                                                 {{1, 1, -2}, "volume.spacing[2]"},
                                                 {{1, 1}, "volume.spacing"},
                                                 {"1 1 1", "volume.spacing"},
                                                 {{1, "x", 1}, "volume.spacing[1]"}}) {
    auto e = c.Patch(at, json{{"volume", {{"spacing", bad}}}}.dump(), "application/json");
    ASSERT_EQ(e->status, 400) << bad.dump() << ": " << e->body;
    EXPECT_EQ(json::parse(e->body)["error"]["field"], field) << bad.dump();
  }
}
