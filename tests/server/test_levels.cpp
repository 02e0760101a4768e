// A pyramid too big to hold whole (issue 20, item 4): its stills draw the region of the finer
// level their view needs, and show what a server holding level 0 whole shows; views that level
// is fine enough for, and motion frames, draw what is resident; a region that does not fit
// beside the volumes in use falls back to the resident level.
// Depends on: server/http (real services), renderer/metrics, GoogleTest; tests/zarr/stores.h.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "harness.h"
#include "real_services.h"
#include "renderer/metrics/metrics.h"
#include "tests/zarr/stores.h"

namespace ivie {
namespace {

constexpr int kN = 128;  // level 0: 128³ uint16 (4 MiB); level 1: 64³ (512 KiB)

// Gaussian blobs of sigma one voxel on an 8-voxel grid: detail that level 1's 2x2x2 means
// blur to about a third of its height.
std::vector<std::uint16_t> level0() {
  std::vector<std::uint16_t> v(static_cast<std::size_t>(kN) * kN * kN);
  for (int k = 0; k < kN; ++k)
    for (int j = 0; j < kN; ++j)
      for (int i = 0; i < kN; ++i) {
        const auto d = [](int x) { return x % 8 - 4; };
        const double r2 = d(i) * d(i) + d(j) * d(j) + d(k) * d(k);
        v[(static_cast<std::size_t>(k) * kN + j) * kN + i] =
            static_cast<std::uint16_t>(40000 * std::exp(-0.5 * r2));
      }
  return v;
}

std::vector<std::uint16_t> halved(const std::vector<std::uint16_t>& v, int n) {
  const int h = n / 2;
  std::vector<std::uint16_t> out(static_cast<std::size_t>(h) * h * h);
  for (int k = 0; k < h; ++k)
    for (int j = 0; j < h; ++j)
      for (int i = 0; i < h; ++i) {
        double sum = 0;
        for (int c = 0; c < 8; ++c)
          sum += v[(static_cast<std::size_t>(2 * k + (c >> 2)) * n + 2 * j + (c >> 1 & 1)) * n +
                   2 * i + (c & 1)];
        out[(static_cast<std::size_t>(k) * h + j) * h + i] =
            static_cast<std::uint16_t>(std::lround(sum / 8));
      }
  return out;
}

class ServerLevels : public test::ZarrDir {
 protected:
  void SetUp() override {
    test::ZarrDir::SetUp();
    const std::string store = path("root/blobs.zarr");
    test::put(store + "/.zgroup", R"({"zarr_format": 2})");
    test::put(store + "/.zattrs", R"({"multiscales": [{"version": "0.4", "axes": [
        {"name": "z", "type": "space"}, {"name": "y", "type": "space"},
        {"name": "x", "type": "space"}], "datasets": [
        {"path": "0", "coordinateTransformations": [{"type": "scale", "scale": [1, 1, 1]}]},
        {"path": "1", "coordinateTransformations": [{"type": "scale", "scale": [2, 2, 2]}]}]}]})");
    const auto l0 = level0();
    const std::string n0 = std::to_string(kN), n1 = std::to_string(kN / 2);
    test::put(store + "/0/.zarray",
              test::zarray("[" + n0 + "," + n0 + "," + n0 + "]", "[" + n0 + "," + n0 + ",32]"));
    for (int c = 0; c < kN / 32; ++c) {
      std::vector<std::uint16_t> chunk;
      for (int k = 0; k < kN; ++k)
        for (int j = 0; j < kN; ++j)
          for (int i = 32 * c; i < 32 * c + 32; ++i)
            chunk.push_back(l0[(static_cast<std::size_t>(k) * kN + j) * kN + i]);
      test::put(store + "/0/0.0." + std::to_string(c), test::le_bytes(chunk));
    }
    test::put(store + "/1/.zarray",
              test::zarray("[" + n1 + "," + n1 + "," + n1 + "]", "[" + n1 + "," + n1 + "," + n1 + "]"));
    test::put(store + "/1/0.0.0", test::le_bytes(halved(l0, kN)));
  }

  // A server whose volumes get `volume_bytes`: 5/8 of the memory budget without a frame cache
  // (http::plan_memory).
  test::Running server(std::size_t volume_bytes) {
    http::Options o;
    o.data_root = path("root");
    o.memory_budget = volume_bytes * 8 / 5;
    o.frame_cache_bytes = 0;
    return test::Running(o, test::real_services());
  }
};

// A view 8x zoomed into the centre, looking down z: its pixels (about a quarter voxel) need
// level 0, over a column of about 30x30x128 voxels (under the resident level's 64³).
nlohmann::json zoomed(const std::string& method) {
  return {{"volume", {{"path", "blobs.zarr"}}},
          {"image", {{"width", 96}, {"height", 96}, {"format", "png"}}},
          {"camera", {{"azimuth_deg", 0}, {"elevation_deg", 0}, {"zoom", 8.0}}},
          {"transfer", {{"colormap", {{2000, 0, 0, 0, 0}, {30000, 1, 0.9, 0.6, 0.2}}}}},
          {"render", {{"method", method}}}};
}

Image png_of(const httplib::Result& r) {
  return imageio::decode_png({reinterpret_cast<const std::uint8_t*>(r->body.data()), r->body.size()});
}

TEST_F(ServerLevels, AZoomedStillDrawsLevelZerosRegionAsAServerHoldingItWholeDoes) {
  auto whole = server(64 << 20);  // level 0 fits
  auto small = server(1 << 20);   // level 1 (512 KiB) fits, level 0 (4 MiB) does not
  auto w = whole.client(), s = small.client();
  for (const std::string method : {"reference", "raycast", "slices2d"}) {
    SCOPED_TRACE(method);
    const auto a = w.Post("/api/v1/render", zoomed(method).dump(), "application/json");
    const auto b = s.Post("/api/v1/render", zoomed(method).dump(), "application/json");
    ASSERT_EQ(a->status, 200) << a->body;
    ASSERT_EQ(b->status, 200) << b->body;
    EXPECT_EQ(a->get_header_value("X-Ivie-Level"), "0");
    EXPECT_EQ(b->get_header_value("X-Ivie-Level"), "0");
    // The same samples from a region: the same picture to the error target's accuracy (the
    // region's box moves the ray casters' first samples; 40 dB is the default target).
    EXPECT_GT(metrics::psnr(png_of(a), png_of(b)), 40.0);
  }
}

TEST_F(ServerLevels, WideViewsAndMotionDrawTheResidentLevel) {
  auto small = server(1 << 20);
  auto s = small.client();
  nlohmann::json wide = zoomed("raycast");
  wide["camera"]["zoom"] = 1.0;  // pixels of about 2 voxels: level 1 is fine enough
  const auto r = s.Post("/api/v1/render", wide.dump(), "application/json");
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(r->get_header_value("X-Ivie-Level"), "1");
  const auto created = s.Post("/api/v1/sessions", zoomed("raycast").dump(), "application/json");
  ASSERT_EQ(created->status, 201) << created->body;
  const std::string id = nlohmann::json::parse(created->body)["id"];
  const auto motion = s.Get("/api/v1/sessions/" + id + "/frame?motion=1");
  ASSERT_EQ(motion->status, 200) << motion->body;
  EXPECT_EQ(motion->get_header_value("X-Ivie-Level"), "1");
  const auto still = s.Get("/api/v1/sessions/" + id + "/frame?motion=0");
  ASSERT_EQ(still->status, 200) << still->body;
  EXPECT_EQ(still->get_header_value("X-Ivie-Level"), "0");
}

TEST_F(ServerLevels, ARegionThatDoesNotFitFallsBackToTheResidentLevel) {
  // Room for level 1 (512 KiB) and not for a region of level 0 beside it.
  auto tight = server(600 << 10);
  auto whole = server(64 << 20);
  auto t = tight.client(), w = whole.client();
  const auto a = w.Post("/api/v1/render", zoomed("raycast").dump(), "application/json");
  const auto b = t.Post("/api/v1/render", zoomed("raycast").dump(), "application/json");
  ASSERT_EQ(b->status, 200) << b->body;
  EXPECT_EQ(b->get_header_value("X-Ivie-Level"), "1");
  // Level 1's blurred blobs: a visibly different picture (which the region above avoids).
  EXPECT_LT(metrics::psnr(png_of(a), png_of(b)), 30.0);
}

}  // namespace
}  // namespace ivie
