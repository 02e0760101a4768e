// The microscopy views over HTTP: the slice endpoint against an expectation computed here,
// its errors naming the query parameter; scale bar, axes and box burned into session frames
// (and into their ETags); a two-channel volume opening as a green/magenta composite with
// percentile contrast; channel colours in the volume listing. Depends on: server/http,
// renderer/{imageio,overlay,display}, the harness, GoogleTest.
#include <gtest/gtest.h>

#include "protocol/display/defaults.h"
#include "renderer/imageio/imageio.h"
#include "renderer/overlay/overlay.h"
#include "tests/server/harness.h"

using namespace ivie;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

// A data root with "a.vol", a fake 6 x 5 x 4 ramp volume (value i + j + k), and "two.vol", a
// two-channel volume (the ramp and 100 - ramp).
struct Views : ::testing::Test {
  fs::path root = fs::temp_directory_path() / ("ivie-views-" + session::random_id());
  test::FakeStats stats;
  Views() {
    fs::create_directories(root);
    std::ofstream(root / "a.vol") << "FAKE 6 5 4";
    std::ofstream(root / "two.vol") << "FAKE 6 5 4";
  }
  ~Views() override { fs::remove_all(root); }
  http::Options options() {
    http::Options o;
    o.data_root = root;
    return o;
  }
  http::Services services() {
    http::Services s = test::fake_services(stats);
    auto load = s.volumes.load;
    s.volumes.load = [load](const fs::path& p, std::size_t budget, int time) {
      Volume v = load(p, budget, time);
      if (p.filename() != "two.vol") return v;
      Field f = make_field(v.dims(), v.spacing(), SampleType::uint8);
      auto out = f.samples_mut<std::uint8_t>();
      const auto in = v.channel(0).samples<std::uint8_t>();
      for (std::size_t i = 0; i < out.size(); ++i) out[i] = static_cast<std::uint8_t>(100 - in[i]);
      finish_field(f);
      v.channels.push_back(std::make_shared<const Field>(std::move(f)));
      return v;
    };
    return s;
  }
};

json body(const httplib::Result& r) { return json::parse(r->body); }

std::string create(httplib::Client& c, const json& scene) {
  auto r = c.Post("/api/v1/sessions", scene.dump(), "application/json");
  EXPECT_EQ(r->status, 201) << r->body;
  return body(r)["id"];
}

std::string error_field(const httplib::Result& r, int status) {
  EXPECT_EQ(r->status, status) << r->body;
  return json::parse(r->body)["error"]["field"];
}

Image png(const httplib::Result& r) {
  EXPECT_EQ(r->get_header_value("Content-Type"), "image/png");
  return imageio::decode_png(
      {reinterpret_cast<const std::uint8_t*>(r->body.data()), r->body.size()});
}

}  // namespace

TEST_F(Views, SliceIsThePlaneClassifiedByTheColourMap) {
  test::Running s(options(), services());
  auto c = s.client();
  // Grey with opacity v / 20: a voxel of value v shows as v / 20 (over black, one unit thick).
  const std::string id =
      create(c, {{"volume", {{"path", "a.vol"}}},
                 {"transfer", {{"colormap", {{0, 1, 1, 1, 0}, {20, 1, 1, 1, 1}}}}}});
  const std::string url = "/api/v1/sessions/" + id + "/slice";
  const Image z = png(c.Get(url + "?axis=z&index=2"));
  ASSERT_EQ(z.width, 6);
  ASSERT_EQ(z.height, 5);
  // Row 0 is the top: y = 4 - row; value i + j + k.
  for (int y = 0; y < 5; ++y)
    for (int x = 0; x < 6; ++x)
      EXPECT_EQ(z.pixel(x, y)[0], to_byte((x + (4 - y) + 2) / 20.0)) << x << "," << y;
  // axis=y: x right, z up; a given width scales it (4 z voxels over 6 x voxels: 12 x 8).
  const Image y = png(c.Get(url + "?axis=y&index=1&width=12"));
  ASSERT_EQ(y.width, 12);
  ASSERT_EQ(y.height, 8);
  for (int row = 0; row < 8; ++row)
    for (int x = 0; x < 12; ++x)
      EXPECT_EQ(y.pixel(x, row)[0], to_byte((x / 2 + 1 + (3 - row / 2)) / 20.0)) << x << "," << row;
  EXPECT_EQ(c.Get(url + "?axis=x&index=0&format=jpeg")->get_header_value("Content-Type"),
            "image/jpeg");
}

TEST_F(Views, SliceErrorsNameTheQueryParameter) {
  test::Running s(options(), services());
  auto c = s.client();
  const std::string url =
      "/api/v1/sessions/" + create(c, {{"volume", {{"path", "a.vol"}}}}) + "/slice";
  EXPECT_EQ(error_field(c.Get(url + "?axis=z&index=4"), 400), "index");  // 4 z voxels: 0..3
  EXPECT_EQ(error_field(c.Get(url + "?axis=x&index=-1"), 400), "index");
  EXPECT_EQ(error_field(c.Get(url + "?axis=z"), 400), "index");
  EXPECT_EQ(error_field(c.Get(url + "?axis=w&index=0"), 400), "axis");
  EXPECT_EQ(error_field(c.Get(url + "?index=0"), 400), "axis");
  EXPECT_EQ(error_field(c.Get(url + "?axis=z&index=0&format=gif"), 400), "format");
  EXPECT_EQ(error_field(c.Get(url + "?axis=z&index=0&width=0"), 400), "width");
  EXPECT_EQ(error_field(c.Get(url + "?axis=z&index=0&depth=1"), 400), "depth");
  EXPECT_EQ(c.Get(url + "?axis=z&index=3")->status, 200);
}

TEST_F(Views, ScaleBarAxesAndBoxAreBurnedIntoFrames) {
  test::Running s(options(), services());
  auto c = s.client();
  const json image = {{"width", 200}, {"height", 160}, {"format", "png"}};
  const std::string plain = create(c, {{"volume", {{"path", "a.vol"}}}, {"image", image}});
  json marked_image = image;
  marked_image["scale_bar"] = true, marked_image["axes"] = true, marked_image["box"] = true;
  const std::string marked = create(c, {{"volume", {{"path", "a.vol"}}}, {"image", marked_image}});
  auto a = c.Get("/api/v1/sessions/" + plain + "/frame");
  auto b = c.Get("/api/v1/sessions/" + marked + "/frame");
  EXPECT_NE(a->get_header_value("ETag"), b->get_header_value("ETag"));
  const Image pa = png(a), pb = png(b);
  // The fake renderer paints a uniform grey: every pure white pixel is the bar or its label,
  // every pure red one (the x axis) the triad.
  int white = 0, red = 0, white_plain = 0;
  int run = 0, longest = 0;
  for (int y = 0; y < pb.height; ++y, run = 0)
    for (int x = 0; x < pb.width; ++x) {
      const auto* p = pb.pixel(x, y);
      const bool w = p[0] == 255 && p[1] == 255 && p[2] == 255;
      white += w;
      red += p[0] == overlay::kAxisColors[0][0] && p[1] == overlay::kAxisColors[0][1];
      white_plain += pa.pixel(x, y)[0] == 255;
      run = w ? run + 1 : 0;
      longest = std::max(longest, run);
    }
  EXPECT_EQ(white_plain, 0);
  EXPECT_GT(red, 10);
  // The bar has the length the overlay computes for the session's camera on this box.
  const Box box = render_box(*test::ramp_volume({6, 5, 4}, "a").channels[0]);
  const Camera cam = orbit_camera(box, 30, 20, 1);
  const auto bar = overlay::scale_bar(cam, 200, 160, box, "");
  EXPECT_EQ(longest, static_cast<int>(std::lround(bar.pixels))) << bar.label;
}

TEST_F(Views, TwoChannelVolumeOpensAsAComposite) {
  test::Running s(options(), services());
  auto c = s.client();
  const json scene =
      body(c.Get("/api/v1/sessions/" + create(c, {{"volume", {{"path", "two.vol"}}}})));
  ASSERT_EQ(scene["channels"].size(), 2u) << scene.dump();
  // Green and magenta, each ramped over its own 0.1..99.9 percentiles: the ramp's values run
  // 0..12 (i + j + k), the second channel's 88..100 (100 - ramp).
  const json& g = scene["channels"][0];
  const json& m = scene["channels"][1];
  auto rgb = [](const json& c) {
    return json{c["colormap"][3][1], c["colormap"][3][2], c["colormap"][3][3]};
  };
  EXPECT_EQ(rgb(g), json({0, 1, 0}));
  EXPECT_EQ(rgb(m), json({1, 0, 1}));
  EXPECT_EQ(g["colormap"][0][0], 0);
  EXPECT_EQ(g["colormap"][3][0], 12);
  EXPECT_EQ(m["colormap"][0][0], 88);
  EXPECT_EQ(m["colormap"][3][0], 100);
  EXPECT_EQ(m["channel"], 1);
  // A scene that chose its transfer function or channel keeps it.
  const json chosen = body(
      c.Get("/api/v1/sessions/" + create(c, {{"volume", {{"path", "two.vol"}, {"channel", 1}}}})));
  EXPECT_TRUE(chosen["channels"].empty());
  // A session switching to the two-channel volume opens it the same way.
  const std::string later = create(c, {{"volume", {{"path", "a.vol"}}}});
  auto p = c.Patch("/api/v1/sessions/" + later, json{{"volume", {{"path", "two.vol"}}}}.dump(),
                   "application/json");
  ASSERT_EQ(p->status, 200) << p->body;
  EXPECT_EQ(body(c.Get("/api/v1/sessions/" + later))["channels"], scene["channels"]);
  // The single-channel volume is unchanged, and the listing names every channel's colour.
  EXPECT_TRUE(
      body(c.Get("/api/v1/sessions/" + create(c, {{"volume", {{"path", "a.vol"}}}})))["channels"]
          .empty());
  const json listing = body(c.Get("/api/v1/volumes"));  // kept: the loop reads inside it
  for (const json& v : listing["volumes"])
    EXPECT_EQ(v["channel_colors"].size(), v["channels"].get<std::size_t>()) << v.dump();
}
