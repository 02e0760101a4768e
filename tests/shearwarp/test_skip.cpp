// Shear-warp's skipping structures (renderer/shearwarp/skip.h) against brute force.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <random>

#include "renderer/shearwarp/skip.h"

namespace ivie::shearwarp {
namespace {

// Random ranges over a box of (nw, nv, nb) cells, each lo <= hi.
BlockRanges random_ranges(std::int64_t nw, std::int64_t nv, std::int64_t nb, unsigned seed) {
  BlockRanges r;
  r.nw = nw, r.nv = nv, r.nb = nb, r.nu = nb * kBlock;
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> value(0, 4095);
  for (std::int64_t c = 0; c < nw * nv * nb; ++c) {
    const auto a = static_cast<std::uint16_t>(value(rng)),
               b = static_cast<std::uint16_t>(value(rng));
    r.lo.push_back(std::min(a, b));
    r.hi.push_back(std::max(a, b));
  }
  return r;
}

// The definition: the min of lo and max of hi over every cell within (dk, dj, db), clamped.
BlockRanges brute_dilate(const BlockRanges& r, int dk, int dj, int db) {
  BlockRanges out = r;
  for (std::int64_t k = 0; k < r.nw; ++k)
    for (std::int64_t j = 0; j < r.nv; ++j)
      for (std::int64_t b = 0; b < r.nb; ++b) {
        std::uint16_t lo = 0xFFFF, hi = 0;
        for (std::int64_t kk = std::max<std::int64_t>(0, k - dk); kk <= std::min(r.nw - 1, k + dk);
             ++kk)
          for (std::int64_t jj = std::max<std::int64_t>(0, j - dj);
               jj <= std::min(r.nv - 1, j + dj); ++jj)
            for (std::int64_t bb = std::max<std::int64_t>(0, b - db);
                 bb <= std::min(r.nb - 1, b + db); ++bb) {
              const auto i = static_cast<std::size_t>((kk * r.nv + jj) * r.nb + bb);
              lo = std::min(lo, r.lo[i]), hi = std::max(hi, r.hi[i]);
            }
        const auto i = static_cast<std::size_t>((k * r.nv + j) * r.nb + b);
        out.lo[i] = lo, out.hi[i] = hi;
      }
  return out;
}

// Radii of zero, one, several, and past the box's size along an axis (the window then covers the
// whole line from every cell); boxes with one cell along an axis.
TEST(ShearWarpSkip, DilationIsTheMinAndMaxOverTheWindow) {
  struct Case {
    std::int64_t nw, nv, nb;
    int dk, dj, db;
  };
  const Case cases[] = {{9, 7, 5, 0, 0, 0}, {9, 7, 5, 1, 1, 1},   {9, 7, 5, 3, 2, 1},
                        {9, 7, 5, 8, 6, 4}, {9, 7, 5, 20, 30, 9}, {1, 7, 5, 2, 3, 1},
                        {9, 1, 1, 4, 2, 2}, {16, 12, 3, 5, 0, 2}};
  unsigned seed = 1;
  for (const Case& c : cases) {
    const BlockRanges r = random_ranges(c.nw, c.nv, c.nb, seed++);
    BlockRanges fast = random_ranges(3, 2, 4, 99);  // storage of another shape, reused
    dilate(r, c.dk, c.dj, c.db, fast);
    const BlockRanges slow = brute_dilate(r, c.dk, c.dj, c.db);
    using Dims = std::array<std::int64_t, 4>;
    EXPECT_EQ((Dims{fast.nw, fast.nv, fast.nb, fast.nu}), (Dims{r.nw, r.nv, r.nb, r.nu}));
    EXPECT_EQ(fast.lo, slow.lo) << c.nw << "x" << c.nv << "x" << c.nb << " by " << c.dk << ","
                                << c.dj << "," << c.db;
    EXPECT_EQ(fast.hi, slow.hi) << c.nw << "x" << c.nv << "x" << c.nb << " by " << c.dk << ","
                                << c.dj << "," << c.db;
    if (c.dk + c.dj + c.db > 0) {
      EXPECT_NE(fast.lo, r.lo);  // the case dilates something
    }
  }
}

}  // namespace
}  // namespace ivie::shearwarp
