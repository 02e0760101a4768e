// A two-channel shaded scene renders the same image through ivie-render, POST /api/v1/render and
// a session's frame (CONTRACT: one scene, one image), and the histograms answer per channel.
// Depends on: server/http, server/methods, renderer/filters, tools/ivie-render (the program).
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "harness.h"
#include "real_services.h"
#include "renderer/imageio/imageio.h"

using namespace ivie;
using nlohmann::json;

namespace {

// The demo's DNA (green) and microtubules (magenta, smoothed), lit, with a clip plane: every
// per-channel path (chain, colour map, point map) and the shading and clip are in the image.
json two_channel_scene() {
  return json::parse(R"({
    "volume": {"path": "demo"},
    "camera": {"azimuth_deg": 30, "elevation_deg": 20, "zoom": 1.2},
    "channels": [
      {"channel": 0, "colormap": [[200, 0, 1, 0, 0], [1500, 0, 1, 0, 0.3]]},
      {"channel": 1, "chain": [{"op": "gaussian", "sigma": [1, 1, 1]}],
       "colormap": [[150, 1, 0, 1, 0], [900, 1, 0, 1, 0.4]]}],
    "render": {"method": "reference", "shading": {"specular": 0.3}},
    "clip": {"planes": [[0, 0, -1, 1e4]]},
    "image": {"width": 48, "height": 48, "format": "png"}})");
}

Image decode_png(const std::string& body) {
  return imageio::decode_png({reinterpret_cast<const std::uint8_t*>(body.data()), body.size()});
}

}  // namespace

TEST(ServerChannels, OneSceneOneImageOnEveryPath) {
  const json doc = two_channel_scene();
  test::Running s({}, test::real_services());
  auto c = s.client();
  auto stateless = c.Post("/api/v1/render", doc.dump(), "application/json");
  ASSERT_EQ(stateless->status, 200) << stateless->body;

  auto created = c.Post("/api/v1/sessions", doc.dump(), "application/json");
  ASSERT_EQ(created->status, 201) << created->body;
  const std::string id = json::parse(created->body)["id"];
  auto frame = c.Get("/api/v1/sessions/" + id + "/frame");
  ASSERT_EQ(frame->status, 200) << frame->body;

  const auto dir =
      std::filesystem::temp_directory_path() / ("ivie-channels-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "scene.json") << doc.dump();
  const std::string cmd = std::string(IVIE_RENDER_EXE) + " --scene " +
                          (dir / "scene.json").string() + " --out " + (dir / "out.png").string() +
                          " > " + (dir / "log.txt").string();
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const Image cli = imageio::read_image((dir / "out.png").string());
  std::filesystem::remove_all(dir);

  // PNG is lossless and every path runs the same chains and the same renderer: equal pixels.
  const Image a = decode_png(stateless->body), b = decode_png(frame->body);
  ASSERT_EQ(a.width, 48);
  EXPECT_EQ(a.rgba, b.rgba);
  EXPECT_EQ(a.rgba, cli.rgba);
  // And the image shows both channels: some pixels are mostly green, some mostly magenta.
  int green = 0, magenta = 0;
  for (std::size_t i = 0; i < a.rgba.size(); i += 4) {
    const int r = a.rgba[i], g = a.rgba[i + 1], bl = a.rgba[i + 2];
    green += g > 2 * (r + bl) + 10;
    magenta += r > 2 * g + 10 && bl > 2 * g + 10;
  }
  EXPECT_GT(green, 10);
  EXPECT_GT(magenta, 10);
}

TEST(ServerChannels, HistogramsArePerChannel) {
  test::Running s({}, test::real_services());
  auto c = s.client();
  auto created = c.Post("/api/v1/sessions", two_channel_scene().dump(), "application/json");
  ASSERT_EQ(created->status, 201) << created->body;
  const std::string base = "/api/v1/sessions/" + std::string(json::parse(created->body)["id"]);
  auto h0 = c.Get(base + "/histogram?bins=16&channel=0");
  auto h1 = c.Get(base + "/histogram?bins=16&channel=1");
  ASSERT_EQ(h0->status, 200) << h0->body;
  ASSERT_EQ(h1->status, 200) << h1->body;
  // Channel 1's chain (a Gaussian) gives float output with its own range.
  EXPECT_NE(json::parse(h0->body)["range"], json::parse(h1->body)["range"]);
  auto b1 = c.Get(base + "/boundary-histogram?channel=1");
  ASSERT_EQ(b1->status, 200) << b1->body;
  auto bad = c.Get(base + "/histogram?channel=2");
  EXPECT_GE(bad->status, 400);
  EXPECT_LT(bad->status, 500);
  EXPECT_EQ(json::parse(bad->body)["error"]["field"], "channel");
}

TEST(ServerChannels, GlMethodsSayWhatTheyCannotRender) {
  // A method asked for a feature it lacks (iso-surfaces in the slice methods) is a clear 4xx
  // naming the field, never a wrong image.
  test::Running s({}, test::real_services());
  auto c = s.client();
  for (const char* method : {"slices2d", "slices3d"}) {
    json doc = two_channel_scene();
    doc["render"]["method"] = method;
    doc["render"]["mode"] = "isosurface";
    doc["render"]["iso"] = {{{"value", 300}, {"color", {1, 0.8, 0.6}}, {"opacity", 1}}};
    auto r = c.Post("/api/v1/render", doc.dump(), "application/json");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 422) << method << ": " << r->body;
    EXPECT_EQ(json::parse(r->body)["error"]["code"], "unsupported") << r->body;
    EXPECT_EQ(json::parse(r->body)["error"]["field"], "render.mode") << r->body;
  }
}
