// OME-Zarr stores read back voxel for voxel: Zarr v2 stores written by python3-zarr (every
// compressor, both separators), Zarr v3 stores (sharded or not) by tests/zarr/write_stores.py, a
// sharded store whose bytes are written out here, and the level load_volume() picks by budget.
// Depends on: renderer/zarr, renderer/volume, GoogleTest; python3 with zarr 2 and numcodecs.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cstdlib>
#include <cstring>

#include "renderer/core/errors.h"
#include "renderer/volume/load.h"
#include "renderer/volume/ome_zarr.h"
#include "renderer/zarr/zarr.h"
#include "tests/zarr/stores.h"

namespace ivie {
namespace {

namespace fs = std::filesystem;

// The stores write_stores.py wrote, once for the whole suite.
class PythonStores : public ::testing::TestWithParam<const char*> {
 protected:
  static void SetUpTestSuite() {
    dir_ =
        (fs::temp_directory_path() / ("ivie-zarr-python-" + std::to_string(::getpid()))).string();
    fs::remove_all(dir_);
    const std::string cmd = std::string(IVIE_ZARR_PYTHON) + " " + IVIE_SOURCE_ROOT +
                            "/tests/zarr/write_stores.py " + dir_ + " > " + dir_ + ".log 2>&1";
    const int rc = std::system(cmd.c_str());
    status_ = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  }
  static void TearDownTestSuite() {
    fs::remove_all(dir_);
    fs::remove(dir_ + ".log");
  }
  void SetUp() override {
    if (status_ == 77)
      GTEST_SKIP() << "python3-zarr or python3-numcodecs is missing (deploy/install-deps.sh)";
    ASSERT_EQ(status_, 0) << test::slurp(dir_ + ".log");
  }
  static std::string store(const std::string& name) { return dir_ + "/" + name + ".zarr"; }
  static std::string expected(const std::string& name, int level, int t, int c) {
    return test::slurp(dir_ + "/" + name + ".expected/" + std::to_string(level) + "_" +
                       std::to_string(t) + "_" + std::to_string(c) + ".raw");
  }
  static inline std::string dir_;
  static inline int status_ = -1;
};

// Every level, time point and channel read whole, and a box across chunk borders, equal what
// python wrote (bit for bit: no tolerance, the reader decodes and copies).
TEST_P(PythonStores, ReadsWhatPythonWrote) {
  const std::string name = GetParam();
  const auto s = zarr::Store::open(store(name));
  const auto& info = s.info();
  const std::size_t w = zarr::dtype_size(info.type);
  for (int level = 0; level < static_cast<int>(info.levels.size()); ++level)
    for (int t = 0; t < info.times; ++t)
      for (int c = 0; c < info.channels; ++c) {
        SCOPED_TRACE(name + " level " + std::to_string(level) + " t " + std::to_string(t) + " c " +
                     std::to_string(c));
        const auto& l = info.levels[static_cast<std::size_t>(level)];
        const std::string want = expected(name, level, t, c);
        const auto full = zarr::full_region(l);
        std::string got(static_cast<std::size_t>(full.voxels()) * w, '\0');
        s.read_region(level, c, t, full,
                      std::span(reinterpret_cast<std::byte*>(got.data()), got.size()));
        ASSERT_EQ(got.size(), want.size());
        EXPECT_TRUE(got == want) << "the samples differ";
        // A box from a third to two thirds (at least one voxel) of each axis.
        zarr::Region box;
        for (std::size_t a = 0; a < 3; ++a) {
          box.lo[a] = l.dims[a] / 3;
          box.hi[a] = std::max(box.lo[a] + 1, l.dims[a] * 2 / 3 + 1);
        }
        std::string part(static_cast<std::size_t>(box.voxels()) * w, '\0');
        s.read_region(level, c, t, box,
                      std::span(reinterpret_cast<std::byte*>(part.data()), part.size()));
        const auto size = box.size();
        for (std::int64_t z = 0; z < size[2]; ++z)
          for (std::int64_t y = 0; y < size[1]; ++y) {
            const auto from = static_cast<std::size_t>(
                (((box.lo[2] + z) * l.dims[1] + box.lo[1] + y) * l.dims[0] + box.lo[0]));
            const auto to = static_cast<std::size_t>((z * size[1] + y) * size[0]);
            ASSERT_EQ(part.substr(to * w, static_cast<std::size_t>(size[0]) * w),
                      want.substr(from * w, static_cast<std::size_t>(size[0]) * w))
                << "box row y " << y << " z " << z;
          }
      }
}

// load_volume() gives level 0 of channel c, time 0, as read_region does (signed samples with a
// negative one as float32 of the same values).
TEST_P(PythonStores, LoadVolumeGivesLevelZero) {
  const std::string name = GetParam();
  const auto s = zarr::Store::open(store(name));
  const Volume v = load_volume(store(name));
  EXPECT_EQ(v.level, 0);
  ASSERT_EQ(v.channel_count(), s.info().channels);
  for (int c = 0; c < v.channel_count(); ++c) {
    const Field f = read_zarr_field(s, 0, c, 0, zarr::full_region(s.info().levels[0]));
    ASSERT_EQ(v.dims(), f.dims);
    for (std::int64_t k = 0; k < f.dims[2]; ++k)
      for (std::int64_t j = 0; j < f.dims[1]; ++j)
        for (std::int64_t i = 0; i < f.dims[0]; ++i) {
          double want = f.at(i, j, k);
          // read_zarr_field keeps a signed file's bits in unsigned samples: their two's
          // complement value (an integer conversion; a double past the range would be UB).
          if (s.info().type == zarr::DType::int16)
            want = static_cast<std::int16_t>(static_cast<std::uint16_t>(want));
          if (s.info().type == zarr::DType::int8)
            want = static_cast<std::int8_t>(static_cast<std::uint8_t>(want));
          ASSERT_EQ(v.channel(c).at(i, j, k), want) << i << " " << j << " " << k;
        }
  }
}

INSTANTIATE_TEST_SUITE_P(Stores, PythonStores,
                         ::testing::Values("v2_blosc_dot", "v2_blosc_slash", "v2_zstd_big",
                                           "v2_zlib_tczyx", "v2_gzip_f4", "v2_none_i2", "v2_fill",
                                           "v2_yx", "v2_pyramid", "v3_zstd", "v3_transpose_gzip",
                                           "v3_shard_end", "v3_shard_start", "v3_pyramid"));

// The metadata: axes, scales, units, omero colours and windows, levels.
TEST_F(PythonStores, PyramidMetadata) {
  const VolumeInfo info = probe_volume(store("v2_pyramid"));
  EXPECT_EQ(info.format, "ome-zarr");
  EXPECT_EQ(info.name, "v2_pyramid.zarr");
  EXPECT_EQ(info.dims, (Dims{32, 24, 16}));
  EXPECT_EQ(info.spacing, (Spacing{0.5, 1, 1}));
  EXPECT_EQ(info.unit, "µm");
  EXPECT_EQ(info.channels, 2);
  EXPECT_EQ(info.type, SampleType::uint16);
  ASSERT_EQ(info.levels.size(), 3u);
  EXPECT_EQ(info.levels[1].dims, (Dims{16, 12, 8}));
  EXPECT_EQ(info.levels[1].spacing, (Spacing{1, 2, 2}));
  EXPECT_EQ(info.levels[2].dims, (Dims{8, 6, 4}));
  EXPECT_EQ(info.levels[2].spacing, (Spacing{2, 4, 4}));
  ASSERT_EQ(info.channel_colors.size(), 2u);
  EXPECT_EQ(info.channel_colors[0], (std::array<double, 3>{1, 0, 0}));
  EXPECT_EQ(info.channel_colors[1], (std::array<double, 3>{0, 1, 128 / 255.0}));
  ASSERT_EQ(info.channel_windows.size(), 2u);
  EXPECT_EQ(info.channel_windows[1], (std::array<double, 2>{5, 90}));
  const VolumeInfo t = probe_volume(store("v2_zlib_tczyx"));
  EXPECT_EQ(t.times, 2);
  EXPECT_EQ(t.channels, 2);
  EXPECT_EQ(probe_volume(store("v2_yx")).dims, (Dims{10, 12, 1}));
  EXPECT_EQ(probe_volume(store("v3_pyramid")).levels.size(), 2u);
}

// Over a budget that level 0 does not fit, the finest level that fits, over level 0's box.
TEST_F(PythonStores, BudgetPicksACoarserLevelWithLevelZerosBox) {
  const Volume full = load_volume(store("v2_pyramid"));
  // Level 0: 2 channels x 32x24x16 x 2 bytes = 49152; level 1: 6144; level 2: 768.
  const Volume v = load_volume(store("v2_pyramid"), LoadOptions{7000, 0});
  EXPECT_EQ(v.level, 1);
  EXPECT_EQ(v.level_count(), 3);
  EXPECT_EQ(full.level_count(), 3);
  EXPECT_EQ(v.dims(), (Dims{16, 12, 8}));
  // The same world box to rounding (the spacing is level 0's extent over the level's voxels).
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(v.channel(0).box().hi[a], full.channel(0).box().hi[a], 1e-12);
    EXPECT_EQ(v.channel(0).box().lo[a], full.channel(0).box().lo[a]);
  }
  bool noted = false;
  for (const auto& n : v.notes) noted |= n.find("level 1 of 3 loaded") != std::string::npos;
  EXPECT_TRUE(noted);
  // Level 1's samples are python's level 1.
  const std::string want = expected("v2_pyramid", 1, 0, 1);
  EXPECT_TRUE(std::memcmp(v.channel(1).bytes.data(), want.data(), want.size()) == 0);
  EXPECT_EQ(load_volume(store("v2_pyramid"), LoadOptions{800, 0}).level, 2);
  // The store's budget reservation is the level's, not level 0's.
  const VolumeInfo info = probe_volume(store("v2_pyramid"));
  EXPECT_EQ(info.load_bytes(7000), 6144u);
  EXPECT_EQ(info.load_bytes(), 49152u);
  try {
    load_volume(store("v2_pyramid"), LoadOptions{700, 0});
    FAIL() << "no level fits 700 bytes";
  } catch (const UserError& e) {
    EXPECT_EQ(e.code(), "too_large");
  }
}

// A region of one level (what a view of a pyramid reads): level 0's samples of that box, at the
// level's spacing stretched over level 0's box, and every level listed; a plain file has none.
TEST_F(PythonStores, ARegionOfALevelIsThatCropOfTheLevel) {
  const Volume full = load_volume(store("v2_pyramid"));
  const LevelRegion r{0, {3, 5, 2}, {19, 20, 11}};
  const Volume part = load_volume_region(store("v2_pyramid"), r);
  EXPECT_EQ(part.level, 0);
  EXPECT_EQ(part.dims(), (Dims{16, 15, 9}));
  EXPECT_EQ(part.spacing(), full.spacing());
  ASSERT_EQ(part.levels.size(), 3u);
  EXPECT_EQ(part.levels[1].dims, (Dims{16, 12, 8}));
  for (int c = 0; c < 2; ++c)
    for (std::int64_t k = 0; k < 9; ++k)
      for (std::int64_t j = 0; j < 15; ++j)
        for (std::int64_t i = 0; i < 16; ++i)
          ASSERT_EQ(part.channel(c).at(i, j, k), full.channel(c).at(i + 3, j + 5, k + 2));
  // Level 1's stretched spacing: level 0's extent over the level's voxels.
  const Volume coarse = load_volume_region(store("v2_pyramid"), {1, {0, 0, 0}, {4, 4, 4}});
  for (int a = 0; a < 3; ++a)
    EXPECT_NEAR(coarse.spacing()[static_cast<std::size_t>(a)], part.levels[1].spacing[static_cast<std::size_t>(a)], 1e-12);
  for (const LevelRegion bad : {LevelRegion{3, {0, 0, 0}, {1, 1, 1}}, LevelRegion{0, {0, 0, 0}, {33, 1, 1}},
                                LevelRegion{0, {2, 0, 0}, {2, 1, 1}}})
    EXPECT_THROW(load_volume_region(store("v2_pyramid"), bad), UserError);
}

// The same v3 stores read by zarrita (npm), an independent reader: it must see the raw bytes
// the test above compares IVIE's reader with, so the writer is checked against the spec as
// another implementation reads it.
TEST_F(PythonStores, ZarritaReadsTheV3StoresAlike) {
  const std::string node = IVIE_NODE;
  if (node.empty()) GTEST_SKIP() << "no Node.js (deploy/install-deps.sh installs it)";
  const std::string log = dir_ + ".zarrita.log";
  const std::string cmd = node + " " + IVIE_SOURCE_ROOT + "/tests/zarr/zarrita/check.mjs " + dir_ +
                          " v3_zstd v3_transpose_gzip v3_shard_end v3_shard_start v3_pyramid > " +
                          log + " 2>&1";
  const int rc = std::system(cmd.c_str());
  const int status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  if (status == 77) GTEST_SKIP() << "zarrita is missing (npm ci in tests/zarr/zarrita)";
  EXPECT_EQ(status, 0) << test::slurp(log);
  fs::remove(log);
}

class HandStores : public test::ZarrDir {};

// The crc32c of the standard check string (RFC 3720's CRC-32C check value).
TEST(Crc32c, CheckValue) {
  const std::string s = "123456789";
  EXPECT_EQ(zarr::detail::crc32c(std::span(reinterpret_cast<const std::byte*>(s.data()), s.size())),
            0xE3069283u);
}

// Every byte of the shard written out by hand: two inner chunks present, two missing (fill 9).
TEST_F(HandStores, ShardedV3ByHand) {
  test::hand_shard_store(path("hand.zarr"));
  const Volume v = load_volume(path("hand.zarr"));
  ASSERT_EQ(v.dims(), (Dims{4, 2, 2}));
  EXPECT_EQ(v.spacing(), (Spacing{0.5, 2, 3}));
  EXPECT_EQ(v.unit, "µm");
  const std::vector<std::uint16_t> want = {1, 2, 9, 9, 3, 4, 9, 9, 9, 9, 5, 6, 9, 9, 7, 8};
  const auto got = v.channel(0).samples<std::uint16_t>();
  EXPECT_EQ(std::vector<std::uint16_t>(got.begin(), got.end()), want);
  const auto s = zarr::Store::open(path("hand.zarr"));
  EXPECT_EQ(s.info().levels[0].origin, (std::array<double, 3>{1, 1, 1}));
  EXPECT_TRUE(s.info().levels[0].sharded);
  EXPECT_EQ(s.info().levels[0].chunk, (zarr::Index3{2, 2, 1}));
  // One voxel of the second inner chunk of z 1.
  const Field f = read_zarr_field(s, 0, 0, 0, {{3, 1, 1}, {4, 2, 2}});
  EXPECT_EQ(f.at(0, 0, 0), 8);
}

}  // namespace
}  // namespace ivie
