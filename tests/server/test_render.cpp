// The real server (volume loaders, GL and CPU renderers, chain evaluator) over HTTP: a frame is
// the library's render of the same scene, motion frames are cheaper, real volumes are listed.
#include <nlohmann/json.hpp>

#include "harness.h"
#include "protocol/scene.h"
#include "renderer/filters/evaluator.h"
#include "renderer/imageio/imageio.h"
#include "renderer/metrics/metrics.h"
#include "renderer/reference/reference.h"
#include "renderer/slices2d/slices2d.h"
#include "renderer/volume/demo.h"
#include "server/methods/methods.h"

using namespace ivie;
using nlohmann::json;

namespace {

http::Services real_services() {
  return {store::default_source(), methods::workspace_factory(),
          pipeline::evaluator_runner(std::make_shared<filters::ChainEvaluator>(std::size_t{256} << 20))};
}

bool have_gl() {
  try {
    gl::Context::create();
    return true;
  } catch (const UserError&) {
    return false;
  }
}

Image decode(const httplib::Result& r) {
  return imageio::decode_jpeg({reinterpret_cast<const std::uint8_t*>(r->body.data()), r->body.size()});
}

// The library's render of a scene on the demo volume, as ivie-render makes it.
Image library_render(const json& doc, Renderer& renderer) {
  const protocol::Scene scene = protocol::parse_scene(doc);
  const Volume v = make_demo_volume();
  filters::ChainEvaluator ev(std::size_t{256} << 20);
  const auto out = ev.evaluate(scene.chain, v.channels.at(static_cast<std::size_t>(scene.volume.channel)));
  RenderParams p = protocol::render_params(scene, out.field->box());
  p.point_map = out.point_map;
  return renderer.render({out.field, nullptr}, p).image;
}

// A view of the demo's microtubule channel with a chain, as a user would set it.
json scene(const std::string& method) {
  return {{"volume", {{"path", "demo"}, {"channel", 1}}},
          {"camera", {{"azimuth_deg", 35}, {"elevation_deg", 25}, {"zoom", 1.3}}},
          {"transfer", {{"chain", {{{"op", "gaussian"}, {"sigma", {1, 1, 0.5}}}}},
                        {"colormap", {{150, 0, 0, 0, 0}, {400, 0.2, 0.8, 0.3, 0.05}, {1200, 1, 1, 0.6, 0.4}}}}},
          {"render", {{"method", method}}},
          {"image", {{"width", 128}, {"height", 128}, {"quality", 95}, {"subsampling", "444"}}}};
}

}  // namespace

TEST(ServerRender, Slices2dFrameMatchesTheLibraryRender) {
  if (!have_gl()) GTEST_SKIP() << "no GL context can be made here";
  test::Running s({}, real_services());
  auto c = s.client();
  auto r = c.Post("/api/v1/sessions", scene("slices2d").dump(), "application/json");
  ASSERT_EQ(r->status, 201) << r->body;
  const std::string id = json::parse(r->body)["id"];
  auto f = c.Get("/api/v1/sessions/" + id + "/frame");
  ASSERT_EQ(f->status, 200) << f->body;
  const Image served = decode(f);
  ASSERT_EQ(served.width, 128);
  ASSERT_EQ(served.height, 128);
  auto ctx = gl::Context::create();
  Slices2dRenderer direct(ctx);
  const Image expect = library_render(scene("slices2d"), direct);
  // Same renderer, same scene: only JPEG at quality 95 with 4:4:4 chroma differs, which stays
  // above 40 dB (the bound) on smooth rendered images.
  EXPECT_GE(metrics::psnr(served, expect), 40.0);
}

TEST(ServerRender, ReferenceFrameMatchesTheLibraryRender) {
  test::Running s({}, real_services());
  auto c = s.client();
  json doc = scene("reference");
  doc["image"]["width"] = 64;  // the CPU ray caster in double precision: keep it small
  doc["image"]["height"] = 64;
  auto f = c.Post("/api/v1/render", doc.dump(), "application/json");
  ASSERT_EQ(f->status, 200) << f->body;
  ReferenceRenderer direct;
  EXPECT_GE(metrics::psnr(decode(f), library_render(doc, direct)), 40.0);  // as above: JPEG q95 4:4:4 only
}

TEST(ServerRender, Slices2dMotionFramesUseFewerSlicesAndLessTime) {
  if (!have_gl()) GTEST_SKIP() << "no GL context can be made here";
  test::Running s({}, real_services());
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
  double still_ms = std::stod(still->get_header_value("X-Ivie-Render-Ms"));
  const int still_slices = std::stoi(still->get_header_value("X-Ivie-Slices"));
  std::vector<double> motion_ms;
  for (int i = 0; i < 5; ++i) {
    c.Patch(url.substr(0, url.size() - 6), json{{"camera", {{"azimuth_deg", 35 + 3 * i}}}}.dump(), "application/json");
    auto m = c.Get(url + "?motion=1");
    ASSERT_EQ(m->status, 200);
    EXPECT_LT(std::stoi(m->get_header_value("X-Ivie-Slices")), still_slices);
    motion_ms.push_back(std::stod(m->get_header_value("X-Ivie-Render-Ms")));
    EXPECT_EQ(decode(m).width, 256);
  }
  std::sort(motion_ms.begin(), motion_ms.end());
  EXPECT_LT(motion_ms[2], still_ms);  // the median motion frame is cheaper than the still one
}

TEST(ServerRender, ListsTheSharedVolumes) {
  http::Options o;
  o.data_root = IVIE_SHARED_DATA;
  if (!std::filesystem::is_directory(o.data_root)) GTEST_SKIP() << "no shared data at " << IVIE_SHARED_DATA;
  test::Running s(o, real_services());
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
