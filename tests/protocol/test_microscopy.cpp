// Tests of the scene's microscopy fields (CONTRACT "Microscopy scene fields"): parsing, errors that
// name the field, merging of partial updates, round trip, and the render parameters they give.
#include <gtest/gtest.h>

#include "protocol/scene.h"
#include "renderer/core/errors.h"

using namespace ivie;
using nlohmann::json;

namespace {
std::string rejected_field(const json& j) {
  try {
    protocol::parse_scene(j);
  } catch (const UserError& e) {
    return e.field();
  }
  return "(accepted)";
}

// The contract's example of the microscopy fields.
const char* kExample = R"({"volume": {"path": "cell.tif", "time": 0},
 "channels": [{"channel": 0, "colormap": [[100, 0, 1, 0, 0], [900, 0, 1, 0, 0.3]], "chain": [], "visible": true},
              {"channel": 1, "colormap": [[50, 1, 0, 1, 0], [400, 1, 0, 1, 0.3]]}],
 "render": {"mode": "composite", "shading": {"ambient": 0.3, "diffuse": 0.7, "specular": 0.2, "shininess": 16},
            "iso": [{"value": 42, "color": [1, 0.8, 0.6], "opacity": 1.0}]},
 "clip": {"box": [[0, 0, 0], [20, 40, 10]], "planes": [[1, 0, 0, -12.5]]},
 "image": {"scale_bar": true, "axes": true}})";
}  // namespace

TEST(Microscopy, ContractExampleParses) {
  const auto s = protocol::parse_scene(json::parse(kExample));
  ASSERT_EQ(s.channels.size(), 2u);
  EXPECT_EQ(s.channels[1].channel, 1);
  EXPECT_TRUE(s.channels[1].visible);
  EXPECT_EQ(s.channels[1].colormap.points.back()[0], 400);
  EXPECT_TRUE(s.render.shading.enabled);
  EXPECT_EQ(s.render.shading.shininess, 16);
  ASSERT_EQ(s.render.surfaces.size(), 1u);
  EXPECT_EQ(s.render.surfaces[0].value, 42);
  EXPECT_EQ(s.render.surfaces[0].color, glm::dvec3(1, 0.8, 0.6));
  ASSERT_TRUE(s.clip.box.has_value());
  EXPECT_EQ(s.clip.box->hi, glm::dvec3(20, 40, 10));
  ASSERT_EQ(s.clip.planes.size(), 1u);
  EXPECT_EQ(s.clip.planes[0].w, -12.5);
  EXPECT_TRUE(s.image.scale_bar);
  EXPECT_TRUE(s.image.axes);
}

TEST(Microscopy, RoundTripsThroughJson) {
  auto s = protocol::parse_scene(json::parse(kExample));
  s.volume.time = 3;
  s.render.mode = Mode::isosurface;
  EXPECT_EQ(protocol::parse_scene(protocol::to_json(s)), s);
  // The band form of iso survives too (the two forms of render.iso replace each other).
  auto b = protocol::default_scene();
  b.render.iso = {{10, 20}, 3};
  EXPECT_EQ(protocol::parse_scene(protocol::to_json(b)), b);
  for (const char* mode : {"minip", "average", "isosurface"})
    EXPECT_EQ(to_string(protocol::parse_scene({{"render", {{"mode", mode}}}}).render.mode),
              std::string(mode));
}

TEST(Microscopy, ErrorsNameTheField) {
  EXPECT_EQ(rejected_field({{"volume", {{"time", -1}}}}), "volume.time");
  EXPECT_EQ(rejected_field({{"volume", {{"time", 1.5}}}}), "volume.time");
  EXPECT_EQ(
      rejected_field(
          {{"channels", {{{"colormap", {{0, 0, 0, 0, 0}}}}, {{"colormap", {{0, 0, 2, 0, 0}}}}}}}),
      "channels[1].colormap[0][2]");
  EXPECT_EQ(rejected_field({{"channels", {{{"chain", {{{"op", "nope"}}}}}}}}),
            "channels[0].chain[0].op");
  EXPECT_EQ(rejected_field({{"channels", {{{"visible", 1}}}}}), "channels[0].visible");
  EXPECT_EQ(rejected_field({{"channels", {{{"channel", -2}}}}}), "channels[0].channel");
  EXPECT_EQ(rejected_field({{"channels", {{{"color", 1}}}}}), "channels[0].color");
  EXPECT_EQ(rejected_field({{"channels", 3}}), "channels");
  EXPECT_EQ(rejected_field({{"render", {{"shading", {{"ambient", 2}}}}}}),
            "render.shading.ambient");
  EXPECT_EQ(rejected_field({{"render", {{"shading", {{"shine", 2}}}}}}), "render.shading.shine");
  EXPECT_EQ(rejected_field({{"render", {{"iso", {{{"color", {1, 1, 1}}}}}}}}),
            "render.iso[0].value");
  EXPECT_EQ(rejected_field({{"render", {{"iso", {{{"value", 1}, {"color", {1, 3, 1}}}}}}}}),
            "render.iso[0].color[1]");
  EXPECT_EQ(rejected_field({{"render", {{"iso", {{{"value", 1}, {"opacity", 1.5}}}}}}}),
            "render.iso[0].opacity");
  EXPECT_EQ(rejected_field({{"clip", {{"box", {{0, 0, 0}, {1, -1, 1}}}}}}), "clip.box[1][1]");
  EXPECT_EQ(rejected_field({{"clip", {{"box", {{0, 0}, {1, 1, 1}}}}}}), "clip.box[0]");
  EXPECT_EQ(rejected_field({{"clip", {{"planes", {{0, 0, 0, 1}}}}}}), "clip.planes[0]");
  EXPECT_EQ(rejected_field({{"clip", {{"planes", {{1, 0, 0, "x"}}}}}}), "clip.planes[0][3]");
  EXPECT_EQ(rejected_field({{"clip", {{"sphere", 1}}}}), "clip.sphere");
  EXPECT_EQ(rejected_field({{"image", {{"scale_bar", "yes"}}}}), "image.scale_bar");
  EXPECT_EQ(rejected_field({{"image", {{"axes", 0}}}}), "image.axes");
}

TEST(Microscopy, PatchesMergeAnySubset) {
  const auto base = protocol::parse_scene(json::parse(kExample));
  // One channel's colour map, the others untouched.
  auto s = protocol::merge_scene(
      base, json::parse(R"({"channels": [{}, {"colormap": [[0, 1, 1, 1, 0.5]]}]})"));
  EXPECT_EQ(s.channels[0], base.channels[0]);
  EXPECT_EQ(s.channels[1].colormap.points.size(), 1u);
  EXPECT_EQ(s.channels[1].channel, 1);
  s = protocol::merge_scene(base, json::parse(R"({"channels": [{}, {"visible": false}]})"));
  EXPECT_FALSE(s.channels[1].visible);
  ASSERT_EQ(protocol::shown_channels(s).size(), 1u);
  // Shading: one key keeps the others; null switches it off.
  s = protocol::merge_scene(base, json::parse(R"({"render": {"shading": {"specular": 0}}})"));
  EXPECT_TRUE(s.render.shading.enabled);
  EXPECT_EQ(s.render.shading.specular, 0);
  EXPECT_EQ(s.render.shading.ambient, 0.3);
  EXPECT_FALSE(protocol::merge_scene(base, json::parse(R"({"render": {"shading": null}})"))
                   .render.shading.enabled);
  // Clip: the planes alone; the box removed with null.
  s = protocol::merge_scene(base, json::parse(R"({"clip": {"planes": []}})"));
  EXPECT_TRUE(s.clip.box.has_value());
  EXPECT_TRUE(s.clip.planes.empty());
  EXPECT_FALSE(protocol::merge_scene(s, json::parse(R"({"clip": {"box": null}})")).clip.active());
  // An empty channel list goes back to volume.channel and transfer.
  EXPECT_TRUE(protocol::merge_scene(base, json::parse(R"({"channels": []})")).channels.empty());
  // A bad patch leaves nothing half-applied.
  EXPECT_THROW(
      protocol::merge_scene(base, json::parse(R"({"clip": {"planes": []}, "channels": 1})")),
      UserError);
}

TEST(Microscopy, VolumeSpacingOverridesTheFilesAndGoesWithItsFile) {
  // CONTRACT "Accuracy target and large volumes": volume.spacing, positive and finite.
  auto s = protocol::parse_scene(
      json::parse(R"({"volume": {"path": "a.tif", "spacing": [0.2, 0.2, 1.5]}})"));
  ASSERT_TRUE(s.volume.spacing.has_value());
  EXPECT_EQ(*s.volume.spacing, (std::array<double, 3>{0.2, 0.2, 1.5}));
  EXPECT_EQ(protocol::parse_scene(protocol::to_json(s)), s);
  EXPECT_FALSE(protocol::to_json(protocol::default_scene())["volume"].contains("spacing"));
  // The same file keeps it; null gives the file's back; another file drops it unless given.
  EXPECT_EQ(protocol::merge_scene(s, {{"volume", {{"time", 1}}}}).volume.spacing, s.volume.spacing);
  EXPECT_EQ(protocol::merge_scene(s, {{"volume", {{"path", "a.tif"}}}}).volume.spacing,
            s.volume.spacing);
  EXPECT_FALSE(
      protocol::merge_scene(s, json::parse(R"({"volume": {"spacing": null}})")).volume.spacing);
  EXPECT_FALSE(protocol::merge_scene(s, {{"volume", {{"path", "b.tif"}}}}).volume.spacing);
  EXPECT_TRUE(protocol::merge_scene(
                  s, json::parse(R"({"volume": {"path": "b.tif", "spacing": [1, 1, 2]}})"))
                  .volume.spacing);
  EXPECT_EQ(rejected_field(json::parse(R"({"volume": {"spacing": [1, 0, 1]}})")),
            "volume.spacing[1]");
  EXPECT_EQ(rejected_field(json::parse(R"({"volume": {"spacing": [1, 1, -1]}})")),
            "volume.spacing[2]");
  EXPECT_EQ(rejected_field(json::parse(R"({"volume": {"spacing": [1, 1]}})")), "volume.spacing");
  EXPECT_EQ(rejected_field(json::parse(R"({"volume": {"spacing": 2}})")), "volume.spacing");
  EXPECT_EQ(rejected_field(json::parse(R"({"volume": {"spacing": [1, 1e31, 1]}})")),
            "volume.spacing[1]");
}

TEST(Microscopy, NewChannelsGetDistinctColours) {
  const auto s = protocol::parse_scene(json::parse(R"({"channels": [{}, {}]})"));
  EXPECT_EQ(s.channels[0].channel, 0);
  EXPECT_EQ(s.channels[1].channel, 1);
  // Green, then magenta.
  EXPECT_EQ(s.channels[0].colormap.at(255), glm::dvec4(0, 1, 0, 0.2));
  EXPECT_EQ(s.channels[1].colormap.at(255), glm::dvec4(1, 0, 1, 0.2));
}

TEST(Microscopy, RenderParamsCarryEverything) {
  const auto s = protocol::merge_scene(protocol::parse_scene(json::parse(kExample)),
                                       json::parse(R"({"channels": [{"visible": false}, {}]})"));
  const RenderParams p = protocol::render_params(s, Box{{0, 0, 0}, {10, 10, 10}});
  ASSERT_EQ(p.channels.size(), 1u);  // the hidden channel is left out
  EXPECT_EQ(p.channels[0].colormap, s.channels[1].colormap);
  // The one-channel fields are the shown channel's too, not the `transfer` map's.
  EXPECT_EQ(p.colormap, s.channels[1].colormap);
  EXPECT_TRUE(p.shading.enabled);
  EXPECT_EQ(p.surfaces, s.render.surfaces);
  EXPECT_EQ(p.clip, s.clip);
  // Every channel hidden: one transparent channel, so the frame is the background.
  const auto none = protocol::merge_scene(
      s, json::parse(R"({"channels": [{"visible": false}, {"visible": false}]})"));
  const auto shown = protocol::shown_channels(none);
  ASSERT_EQ(shown.size(), 1u);
  EXPECT_EQ(shown[0].colormap.at(0).a, 0);
  // Without `channels`: one channel from volume.channel and transfer, and no
  // RenderParams::channels.
  auto legacy = protocol::default_scene();
  legacy.volume.channel = 1;
  EXPECT_TRUE(protocol::render_params(legacy, Box{}).channels.empty());
  ASSERT_EQ(protocol::shown_channels(legacy).size(), 1u);
  EXPECT_EQ(protocol::shown_channels(legacy)[0].channel, 1);
}
