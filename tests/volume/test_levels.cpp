// The level and region a view of a pyramid reads (region_for_view): the coarsest level whose
// voxels are no wider than the view's pixels, the voxels around what it sees with their halo,
// coarser while that is over the voxel budget. Depends on: renderer/volume, GoogleTest.
#include <gtest/gtest.h>

#include "renderer/volume/volume.h"

namespace ivie {
namespace {

// 64³ halved twice, each level stretched over level 0's box [0, 63]³.
const std::vector<LevelInfo> kLevels = {{{64, 64, 64}, {1, 1, 1}},
                                        {{32, 32, 32}, {63.0 / 31, 63.0 / 31, 63.0 / 31}},
                                        {{16, 16, 16}, {63.0 / 15, 63.0 / 15, 63.0 / 15}}};
const Box kWhole{{0, 0, 0}, {63, 63, 63}};
constexpr std::int64_t kAny = 1 << 30;

TEST(RegionForView, NothingWhenTheResidentLevelIsFineEnough) {
  EXPECT_FALSE(region_for_view(kLevels, 2, kWhole, 4.5, 0, kAny));
  EXPECT_FALSE(region_for_view(kLevels, 0, kWhole, 0.1, 0, kAny));  // nothing finer exists
  EXPECT_FALSE(region_for_view({}, 0, kWhole, 0.1, 0, kAny));       // a file without levels
}

TEST(RegionForView, TheCoarsestLevelNoWiderThanAPixel) {
  EXPECT_EQ(region_for_view(kLevels, 2, kWhole, 2.5, 0, kAny)->level, 1);
  EXPECT_EQ(region_for_view(kLevels, 2, kWhole, 1.0, 0, kAny)->level, 0);
  // Pixels finer than level 0's voxels still read level 0, the finest there is.
  EXPECT_EQ(region_for_view(kLevels, 2, kWhole, 0.25, 0, kAny)->level, 0);
}

TEST(RegionForView, TheVoxelsAroundWhatIsSeenWithTheirHalo) {
  const Box seen{{10.5, 20, 0}, {20, 30.2, 5}};
  const auto r = region_for_view(kLevels, 2, seen, 1.0, 2, kAny);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->lo, (Dims{8, 18, 0}));
  EXPECT_EQ(r->hi, (Dims{23, 34, 8}));
  // The whole box with a halo stays inside the level.
  const auto all = region_for_view(kLevels, 2, kWhole, 2.5, 3, kAny);
  EXPECT_EQ(all->lo, (Dims{0, 0, 0}));
  EXPECT_EQ(all->hi, (Dims{32, 32, 32}));
}

TEST(RegionForView, CoarserWhileOverTheVoxelBudget) {
  // Level 0 of the whole box is 64³; level 1 32³ fits a 40³ budget, nothing fits 10³.
  EXPECT_EQ(region_for_view(kLevels, 2, kWhole, 0.5, 0, 40 * 40 * 40)->level, 1);
  EXPECT_FALSE(region_for_view(kLevels, 2, kWhole, 0.5, 0, 10 * 10 * 10));
}

}  // namespace
}  // namespace ivie
