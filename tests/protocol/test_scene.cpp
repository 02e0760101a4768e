// Tests of the scene JSON: defaults, every field's validation, merge and round trip.
#include <gtest/gtest.h>

#include "protocol/scene.h"
#include "renderer/core/errors.h"

using namespace ivie;
using nlohmann::json;

namespace {
// The field a bad document is rejected for.
std::string rejected_field(const json& j) {
  try {
    protocol::parse_scene(j);
  } catch (const UserError& e) {
    return e.field();
  }
  return "(accepted)";
}
}  // namespace

TEST(Scene, ContractExampleParses) {
  const json j = json::parse(R"({"volume": {"path": "name-in-data-root.tif", "channel": 0},
 "camera": {"azimuth_deg": 30, "elevation_deg": 20, "zoom": 1.0},
 "transfer": {"chain": [{"op": "gaussian", "sigma": [1, 1, 0.5]}],
              "colormap": [[40, 0, 0, 0, 0], [255, 1, 1, 1, 0.2]]},
 "render": {"method": "slices2d", "slices": 0, "mode": "composite", "background": [0, 0, 0]},
 "image": {"width": 512, "height": 512, "format": "jpeg", "quality": 90}})");
  const auto s = protocol::parse_scene(j);
  EXPECT_EQ(s.volume.path, "name-in-data-root.tif");
  ASSERT_EQ(s.chain.size(), 1u);
  EXPECT_EQ(s.chain[0].op, "gaussian");
  EXPECT_EQ(s.colormap.points.size(), 2u);
  EXPECT_EQ(s.image.quality, 90);
}

TEST(Scene, RoundTripsThroughJson) {
  auto s = protocol::default_scene();
  s.render.mode = Mode::iso;
  s.render.iso.values = {10, 20};
  s.camera.orbit = false;
  s.camera.eye = {1, 2, 3};
  s.camera.projection = Projection::orthographic;
  s.camera.parallel_scale = 4;
  EXPECT_EQ(protocol::parse_scene(protocol::to_json(s)), s);
}

TEST(Scene, ClassificationIsTheMethodsDefaultUnlessGiven) {
  auto s = protocol::default_scene();
  EXPECT_EQ(s.render.classification, Classification::method_default);
  EXPECT_FALSE(protocol::to_json(s)["render"].contains("classification"));
  for (const auto& [name, c] : {std::pair{"preintegrated", Classification::preintegrated},
                                {"post", Classification::post}}) {
    const auto t = protocol::merge_scene(s, {{"render", {{"classification", name}}}});
    EXPECT_EQ(t.render.classification, c);
    EXPECT_EQ(protocol::to_json(t)["render"]["classification"], name);
    EXPECT_EQ(protocol::parse_scene(protocol::to_json(t)), t);
  }
  EXPECT_EQ(rejected_field({{"render", {{"classification", "pre"}}}}), "render.classification");
}

TEST(Scene, ErrorsNameTheField) {
  EXPECT_EQ(rejected_field({{"volume", {{"paht", "x"}}}}), "volume.paht");
  EXPECT_EQ(rejected_field({{"colour", 1}}), "colour");
  EXPECT_EQ(rejected_field({{"image", {{"width", 0}}}}), "image.width");
  EXPECT_EQ(rejected_field({{"image", {{"width", 5000}}}}), "image.width");
  EXPECT_EQ(rejected_field({{"image", {{"quality", "high"}}}}), "image.quality");
  EXPECT_EQ(rejected_field({{"render", {{"method", "magic"}}}}), "render.method");
  EXPECT_EQ(rejected_field({{"render", {{"background", {0, 2, 0}}}}}), "render.background[1]");
  EXPECT_EQ(rejected_field({{"camera", {{"zoom", 0}}}}), "camera.zoom");
  EXPECT_EQ(rejected_field({{"render", {{"target_db", 10}}}}), "render.target_db");
  EXPECT_EQ(rejected_field({{"render", {{"target_db", "high"}}}}), "render.target_db");
  EXPECT_EQ(rejected_field({{"camera", {{"elevation_deg", 91}}}}), "camera.elevation_deg");
  EXPECT_EQ(rejected_field({{"transfer", {{"colormap", {{0, 0, 0, 0, 2}}}}}}),
            "transfer.colormap[0][4]");
  EXPECT_EQ(rejected_field({{"transfer", {{"colormap", {{5, 0, 0, 0, 0}, {1, 0, 0, 0, 0}}}}}}),
            "transfer.colormap[1][0]");
  EXPECT_EQ(rejected_field({{"transfer", {{"chain", {{{"sigma", 1}}}}}}}), "transfer.chain[0].op");
  EXPECT_EQ(rejected_field(json::array()), "");
  // Issue 9 item 9: "embryo.nrrd\u0000x" was cut at the NUL and loaded embryo.nrrd.
  EXPECT_EQ(rejected_field(json::parse(R"({"volume": {"path": "embryo.nrrd\u0000x"}})")),
            "volume.path");
}

TEST(Scene, MergeAppliesASubsetAndSwitchesCameraKinds) {
  const auto base = protocol::default_scene();
  auto s = protocol::merge_scene(base, {{"camera", {{"azimuth_deg", 90}}}});
  EXPECT_EQ(s.camera.azimuth_deg, 90);
  EXPECT_EQ(s.image, base.image);
  EXPECT_EQ(base.render.target_db, 40);  // CONTRACT "Accuracy target": the default
  EXPECT_EQ(protocol::merge_scene(base, {{"render", {{"target_db", 30}}}}).render.target_db, 30);
  s = protocol::merge_scene(
      s, {{"camera", {{"eye", {0, 0, 5}}, {"center", {0, 0, 0}}, {"up", {0, 1, 0}}}}});
  EXPECT_FALSE(s.camera.orbit);
  s = protocol::merge_scene(s, {{"camera", {{"zoom", 2}}}});
  EXPECT_TRUE(s.camera.orbit);
  EXPECT_EQ(s.camera.azimuth_deg, 30);  // a fresh orbit camera, not the old azimuth
  EXPECT_THROW(protocol::merge_scene(s, {{"image", {{"width", -1}}}}), UserError);
}

TEST(Scene, OrbitCameraFollowsTheContract) {
  Box box{{0, 0, 0}, {2, 2, 2}};
  const Camera c = orbit_camera(box, 0, 0, 1);
  const double d = std::sqrt(3.0) / std::sin(15.0 * 3.14159265358979 / 180);
  EXPECT_NEAR(c.eye.z, 1 + d, 1e-9);
  EXPECT_NEAR(c.eye.x, 1, 1e-9);
  const Camera c90 = orbit_camera(box, 90, 0, 2);
  EXPECT_NEAR(c90.eye.x, 1 + d, 1e-9);
  EXPECT_NEAR(c90.fov_y_deg, 15, 1e-12);
}

TEST(Scene, OrbitFieldOfViewIsClampedLikeVtk) {
  Box box{{0, 0, 0}, {1, 1, 1}};
  // zoom 1e-3 would ask for 30000 degrees; VTK's vtkCamera clamps the view angle at 179.
  EXPECT_DOUBLE_EQ(orbit_camera(box, 0, 0, 1e-3).fov_y_deg, 179.0);
  EXPECT_DOUBLE_EQ(orbit_camera(box, 0, 0, 0.5).fov_y_deg, 60.0);
}
