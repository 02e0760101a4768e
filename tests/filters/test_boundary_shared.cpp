// The boundary histogram's proposals on real volumes with known boundaries (../shared/data):
// the embryo's tissue surface and the MRI head's internal boundaries. Skips where the data is
// absent. Depends on: renderer/filters (boundary), renderer/volume (loaders), GoogleTest.
#include <gtest/gtest.h>

#include <filesystem>

#include "renderer/filters/boundary.h"
#include "renderer/volume/load.h"

using namespace ivie;

namespace {

std::string data(const std::string& name) { return std::string(IVIE_SHARED_DATA) + "/" + name; }

std::string values(const filters::BoundaryHistogram& h) {
  std::string s;
  for (const auto& v : h.iso_values) s += std::to_string(v.value) + " ";
  return s;
}

// True when one of the first `n` proposals lies in [lo, hi].
bool proposes(const filters::BoundaryHistogram& h, std::size_t n, double lo, double hi) {
  for (std::size_t i = 0; i < std::min(n, h.iso_values.size()); ++i)
    if (h.iso_values[i].value >= lo && h.iso_values[i].value <= hi) return true;
  return false;
}

}  // namespace

TEST(BoundaryShared, EmbryoTissueSurfaceRanksFirst) {
  if (!std::filesystem::exists(data("embryo.nrrd")))
    GTEST_SKIP() << data("embryo.nrrd") << " absent";
  const Volume v = load_volume(data("embryo.nrrd"));
  // Background 0..6 (92% of the voxels), tissue ~80-90: its surface's middle value is ~42 (the
  // boundary voxels' mean gradient peaks at 40-48). Bins are 0.77 wide; +-6 allows the
  // pre-smoothing's shift of a curved surface's middle value.
  const auto h = filters::boundary_histogram(v.channel(0), {});
  ASSERT_FALSE(h.iso_values.empty());
  EXPECT_NEAR(h.iso_values[0].value, 44, 6) << values(h);
  // Nothing proposed in the background's noise (0..6, the old top proposals 1.2, 2.7, 8.1).
  for (const auto& iso : h.iso_values) EXPECT_GT(iso.value, 10) << values(h);
  // The old default threshold, the 90th percentile of |grad| alone, lies in that noise and
  // lets it propose a value there (the ranking by mean gradient alone puts it below 42 now).
  filters::BoundaryOptions old;
  old.threshold = 90, old.relative = 0;
  const auto o = filters::boundary_histogram(v.channel(0), old);
  EXPECT_LT(o.threshold, 1.0);
  EXPECT_GT(h.threshold, 2.0);
  EXPECT_TRUE(proposes(o, o.iso_values.size(), 0, 10)) << values(o);
}

TEST(BoundaryShared, MriHeadInternalBoundariesAreProposed) {
  const std::string file = data("xyz_8bit_calibrated_anisotropic__mri_head.tif");
  if (!std::filesystem::exists(file)) GTEST_SKIP() << file << " absent";
  const Volume v = load_volume(file);
  const auto h = filters::boundary_histogram(v.channel(0), {});
  // Brain (~60-65) against CSF in the ventricles (~15-20) and the dark band under the skull:
  // the contour at 42-56 follows the ventricles and the brain's surface (looked at on slice 13).
  EXPECT_TRUE(proposes(h, 3, 42, 56)) << values(h);
  // The bright scalp fat (~110-150) against the dark skull: the steepest boundary (mean |grad|
  // ~36 mm^-1 against ~22 for the brain's), at 84-98 after the pre-smoothing.
  EXPECT_TRUE(proposes(h, 3, 84, 98)) << values(h);
  // Each proposal carries the mean gradient that ranked it.
  for (const auto& iso : h.iso_values) EXPECT_GT(iso.mean_gradient, h.threshold) << iso.value;
}
