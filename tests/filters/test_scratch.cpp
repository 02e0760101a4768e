// The filters' recycling pool: what its idle buffers hold is known (the server counts it), it is
// bounded by its capacity, and it gives everything back when asked.
// Depends on: renderer/filters (scratch), GoogleTest.
#include <gtest/gtest.h>

#include "renderer/filters/scratch.h"

using namespace ivie::filters;

namespace {

constexpr std::size_t kMiB = std::size_t{1} << 20;

// The pool is the process's: every test starts from an empty one at the default capacity.
class Scratch : public ::testing::Test {
 protected:
  void SetUp() override {
    set_pool_capacity(std::size_t{512} << 20);
    release_pooled();
  }
};

TEST_F(Scratch, IdleBuffersAreCountedAndReused) {
  recycle_bytes(take_bytes(8 * kMiB));
  // A new buffer: the idle 8 MiB one would waste more than half of itself on 2 MiB.
  recycle_bytes(take_bytes(2 * kMiB));
  EXPECT_EQ(pooled_bytes(), 10 * kMiB);
  const std::vector<std::byte> again = take_bytes(8 * kMiB);  // the 8 MiB buffer, not a new one
  EXPECT_EQ(pooled_bytes(), 2 * kMiB);
  EXPECT_EQ(again.size(), 8 * kMiB);
}

TEST_F(Scratch, ReleaseFreesEveryIdleBuffer) {
  recycle_bytes(take_bytes(8 * kMiB));
  recycle_bytes(take_bytes(2 * kMiB));
  EXPECT_EQ(release_pooled(), 10 * kMiB);
  EXPECT_EQ(pooled_bytes(), 0u);
  EXPECT_EQ(release_pooled(), 0u);
}

TEST_F(Scratch, TheCapacityBoundsWhatIsKept) {
  for (int i = 0; i < 4; ++i) recycle_bytes(std::vector<std::byte>(4 * kMiB));
  EXPECT_EQ(pooled_bytes(), 16 * kMiB);
  set_pool_capacity(10 * kMiB);  // sheds buffers now, down to 8 MiB
  EXPECT_EQ(pool_capacity(), 10 * kMiB);
  EXPECT_EQ(pooled_bytes(), 8 * kMiB);
  recycle_bytes(std::vector<std::byte>(4 * kMiB));  // 12 MiB would pass the capacity: freed
  EXPECT_EQ(pooled_bytes(), 8 * kMiB);
}

}  // namespace
