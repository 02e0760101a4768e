// The volume store with OME-Zarr folders: a store in the data root resolves and is listed as
// one volume (with its levels, its chunk files never listed), a store or a chunk that leads out
// of the root by a symlink is refused, and a store over the budget loads a coarser level; over
// HTTP the listing has its levels and its frames say the level drawn (X-Ivie-Level).
// Depends on: server/store, server/http, renderer/volume, GoogleTest; tests/zarr/stores.h.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "harness.h"
#include "renderer/core/errors.h"
#include "server/store/store.h"
#include "tests/zarr/stores.h"

namespace ivie {
namespace {

namespace fs = std::filesystem;

class StoreZarr : public test::ZarrDir {
 protected:
  void SetUp() override {
    test::ZarrDir::SetUp();
    fs::create_directories(path("root/sub"));
    test::hand_shard_store(path("root/sub/hand.ome.zarr"));
    // A two-level v2 store: level 1 halves x (4 -> 2) and keeps the rest.
    const std::string two = path("root/two.zarr");
    test::put(two + "/.zattrs", R"({"multiscales": [{"version": "0.4", "axes": [
        {"name": "z", "type": "space"}, {"name": "y", "type": "space"},
        {"name": "x", "type": "space"}], "datasets": [
        {"path": "0", "coordinateTransformations": [{"type": "scale", "scale": [1, 1, 1]}]},
        {"path": "1", "coordinateTransformations": [{"type": "scale", "scale": [1, 1, 2]}]}]}]})");
    test::put(two + "/0/.zarray", test::zarray("[2, 2, 4]", "[2, 2, 4]"));
    test::put(two + "/1/.zarray", test::zarray("[2, 2, 2]", "[2, 2, 2]"));
    test::put(two + "/0/0.0.0", test::le_bytes<std::uint16_t>(std::vector<std::uint16_t>(16, 1)));
    test::put(two + "/1/0.0.0", test::le_bytes<std::uint16_t>({1, 2, 3, 4, 5, 6, 7, 8}));
    test::put(path("root/readme.txt"), "not a volume");
    fs::create_directories(path("root/plain_folder"));
  }
};

TEST_F(StoreZarr, ListsAStoreAsOneVolumeWithItsLevels) {
  store::VolumeStore st(path("root"), 64 << 20, store::default_source());
  const auto list = st.list();
  std::vector<std::string> names;
  for (const auto& v : list) names.push_back(v.name);
  EXPECT_EQ(names, (std::vector<std::string>{"demo", "sub/hand.ome.zarr", "two.zarr"}));
  const auto& two = list[2];
  EXPECT_EQ(two.format, "ome-zarr");
  ASSERT_EQ(two.levels_or_one().size(), 2u);
  EXPECT_EQ(two.levels[1].dims, (Dims{2, 2, 2}));
  EXPECT_EQ(two.levels[1].spacing, (Spacing{2, 1, 1}));
  EXPECT_EQ(list[0].levels_or_one().size(), 1u);  // the demo: one level, its own dims
  EXPECT_EQ(list[0].levels_or_one()[0].dims, list[0].dims);
  EXPECT_EQ(st.acquire("sub/hand.ome.zarr")->dims(), (Dims{4, 2, 2}));
  EXPECT_THROW(st.resolve("plain_folder"), UserError);
}

TEST_F(StoreZarr, BudgetLoadsTheLevelThatFits) {
  // Level 0: 32 bytes, level 1: 16.
  store::VolumeStore st(path("root"), 20, store::default_source());
  const auto v = st.acquire("two.zarr");
  EXPECT_EQ(v->level, 1);
  EXPECT_EQ(v->dims(), (Dims{2, 2, 2}));
  EXPECT_EQ(v->spacing(), (Spacing{3, 1, 1}));  // level 0's box: x from 0 to 3
  EXPECT_EQ(st.resident_bytes(), 16u);
}

TEST_F(StoreZarr, SymlinksOutOfTheRootAreRefused) {
  test::hand_shard_store(path("outside.zarr"));
  fs::create_directory_symlink(path("outside.zarr"), path("root/link.zarr"));
  // A chunk inside a store in the root that is a link to a file outside it.
  test::hand_shard_store(path("root/chunk_link.zarr"));
  fs::remove(path("root/chunk_link.zarr/0/c/0/0/0"));
  fs::create_symlink(path("outside.zarr/0/c/0/0/0"), path("root/chunk_link.zarr/0/c/0/0/0"));
  store::VolumeStore st(path("root"), 64 << 20, store::default_source());
  try {
    st.resolve("link.zarr");
    FAIL() << "a store outside the root resolved";
  } catch (const UserError& e) {
    EXPECT_EQ(e.code(), "forbidden");
  }
  try {
    st.acquire("chunk_link.zarr");
    FAIL() << "a chunk outside the store was read";
  } catch (const UserError& e) {
    EXPECT_EQ(e.code(), "forbidden") << e.what();
    EXPECT_EQ(std::string(e.what()).find(path("root")), std::string::npos) << e.what();
  }
  std::vector<std::string> names;
  for (const auto& v : st.list()) names.push_back(v.name);
  EXPECT_EQ(std::count(names.begin(), names.end(), "link.zarr"), 0);
}

// CONTRACT "Accuracy target and large volumes": the listing gives each volume's levels (one for a
// plain file) and a frame of a multi-level volume answers X-Ivie-Level; the fake renderer.
TEST_F(StoreZarr, TheListingHasTheLevelsAndFramesSayTheLevelDrawn) {
  test::FakeStats stats;
  http::Options o;
  o.data_root = path("root");
  test::Running s(o, {store::default_source(),
                      [&stats] { return std::make_unique<test::FakeWorkspace>(stats, 1.0); },
                      test::identity_chain(), nullptr});
  auto c = s.client();
  auto r = c.Get("/api/v1/volumes");
  ASSERT_EQ(r->status, 200);
  const nlohmann::json listing = nlohmann::json::parse(r->body);
  std::map<std::string, nlohmann::json> levels;
  for (const auto& v : listing["volumes"]) levels[v["name"]] = v["levels"];
  EXPECT_EQ(levels["two.zarr"], nlohmann::json::parse(
                                    R"([{"dims": [4, 2, 2], "spacing": [1, 1, 1]},
                                        {"dims": [2, 2, 2], "spacing": [2, 1, 1]}])"));
  EXPECT_EQ(levels["demo"].size(), 1u);
  for (const auto& [volume, header] : {std::pair{"two.zarr", "0"}, std::pair{"demo", ""}}) {
    const nlohmann::json scene = {{"volume", {{"path", volume}}},
                                  {"image", {{"width", 32}, {"height", 32}}}};
    auto f = c.Post("/api/v1/render", scene.dump(), "application/json");
    ASSERT_EQ(f->status, 200) << volume << ": " << f->body;
    EXPECT_EQ(f->get_header_value("X-Ivie-Level"), header) << volume;
  }
}

}  // namespace
}  // namespace ivie
