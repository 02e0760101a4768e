// Malformed OME-Zarr stores: each gives a UserError naming the file at fault and what is wrong,
// never a crash or a read past a buffer (the sanitizer builds run these too).
// Depends on: renderer/zarr, renderer/volume, GoogleTest, tests/zarr/stores.h.
#include <gtest/gtest.h>

#include "renderer/core/errors.h"
#include "renderer/volume/load.h"
#include "renderer/zarr/zarr.h"
#include "tests/zarr/stores.h"

namespace ivie {
namespace {

class Malformed : public test::ZarrDir {
 protected:
  // load_volume() on `store` fails with `code` and a message holding `file_part` and `what`.
  void expect_error(const std::string& store, const std::string& file_part, const std::string& what,
                    const std::string& code = "bad_file") {
    try {
      load_volume(store);
      ADD_FAILURE() << store << " loaded";
    } catch (const UserError& e) {
      EXPECT_EQ(e.code(), code) << e.what();
      EXPECT_NE(std::string(e.what()).find(file_part), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  }
};

TEST_F(Malformed, BadJson) {
  test::v2_store(path("s.zarr"), test::zarray("[2, 2, 2]", "[2, 2, 2]"));
  test::put(path("s.zarr/.zattrs"), "{\"multiscales\": [");
  expect_error(path("s.zarr"), ".zattrs", "bad JSON");
  test::put(path("t.zarr/zarr.json"), "[1, 2]");
  expect_error(path("t.zarr"), "zarr.json", "not a JSON object");
}

TEST_F(Malformed, WrongJsonTypes) {
  test::v2_store(path("s.zarr"), test::zarray("\"big\"", "[2, 2, 2]"));
  expect_error(path("s.zarr"), ".zarray", "shape must list");
  test::v2_store(path("t.zarr"), test::zarray("[2, 2, 2]", "[2, 2, 2]"));
  test::put(path("t.zarr/.zattrs"), R"({"multiscales": [{"datasets": [{"path": 5}]}]})");
  expect_error(path("t.zarr"), ".zattrs", "unexpected metadata");
}

TEST_F(Malformed, UnsupportedCodec) {
  test::v2_store(path("s.zarr"), test::zarray("[2, 2, 2]", "[2, 2, 2]", R"({"id": "lzma"})"));
  expect_error(path("s.zarr"), ".zarray", "unsupported compressor/codec 'lzma'");
  test::hand_shard_store(path("t.zarr"));
  test::edit(path("t.zarr/0/zarr.json"), "\"bytes\"", "\"vlen-utf8\"");
  expect_error(path("t.zarr"), "zarr.json", "unsupported codec 'vlen-utf8'");
}

TEST_F(Malformed, UnsupportedDtype) {
  test::v2_store(path("s.zarr"), test::zarray("[2, 2, 2]", "[2, 2, 2]", "null", "<f8"));
  expect_error(path("s.zarr"), ".zarray", "unsupported dtype '<f8'");
}

TEST_F(Malformed, ChunkOfTheWrongSize) {
  // Uncompressed 2x2x2 uint16: 16 bytes; the chunk holds 6.
  test::v2_store(path("s.zarr"), test::zarray("[2, 2, 2]", "[2, 2, 2]"));
  test::put(path("s.zarr/0/0.0.0"), "abcdef");
  expect_error(path("s.zarr"), "0.0.0", "decodes to 6 bytes");
  // zlib data of 10 bytes where 16 are due.
  test::v2_store(path("t.zarr"), test::zarray("[2, 2, 2]", "[2, 2, 2]", R"({"id": "zlib"})"));
  test::put(path("t.zarr/0/0.0.0"), test::zlib_packed("0123456789"));
  expect_error(path("t.zarr"), "0.0.0", "decodes to 10 bytes");
}

TEST_F(Malformed, ChunkBombs) {
  // Chunks declared so big that one would need terabytes: refused at open.
  test::v2_store(path("a.zarr"),
                 test::zarray("[100000, 100000, 100000]", "[100000, 100000, 100000]"));
  expect_error(path("a.zarr"), ".zarray", "chunk bomb");
  // A zlib chunk inflating to 1 MiB where 16 bytes are due: stopped after 17.
  test::v2_store(path("b.zarr"), test::zarray("[2, 2, 2]", "[2, 2, 2]", R"({"id": "zlib"})"));
  test::put(path("b.zarr/0/0.0.0"), test::zlib_packed(std::string(1 << 20, '\0')));
  expect_error(path("b.zarr"), "0.0.0", "inflates past the 16 bytes");
  // A blosc header declaring 2 GiB - 16 of output for a 16-byte chunk.
  test::v2_store(path("c.zarr"), test::zarray("[2, 2, 2]", "[2, 2, 2]", R"({"id": "blosc"})"));
  std::string header = {2, 1, 0x1, 2};
  header += test::le_bytes<std::uint32_t>({0x7FFFFFF0u, 16, 32});
  test::put(path("c.zarr/0/0.0.0"), header + std::string(16, 'x'));
  expect_error(path("c.zarr"), "0.0.0", "declares 2147483632 decoded bytes");
  // A shard index claiming more inner chunks than any shard may hold.
  test::hand_shard_store(path("d.zarr"));
  test::edit(path("d.zarr/0/zarr.json"), "\"shape\": [2, 2, 4]", "\"shape\": [4096, 4096, 4096]");
  test::edit(path("d.zarr/0/zarr.json"), "{\"chunk_shape\": [2, 2, 4]}",
             "{\"chunk_shape\": [4096, 4096, 4096]}");
  expect_error(path("d.zarr"), "zarr.json", "inner chunks");
}

// 2048 x 1024 x 1 one-voxel chunks: two million file lookups, refused before the first.
TEST_F(Malformed, TooManyChunks) {
  test::v2_store(path("s.zarr"), test::zarray("[1, 1024, 2048]", "[1, 1, 1]", "null", "|u1"));
  expect_error(path("s.zarr"), ".zarray", "touches 2097152 chunks");
}

TEST_F(Malformed, AbsurdShape) {
  test::v2_store(path("s.zarr"), test::zarray("[2, 2, 1125899906842624]", "[2, 2, 2]"));
  expect_error(path("s.zarr"), ".zarray", "out of range");
}

TEST_F(Malformed, TruncatedShard) {
  const auto shard = test::hand_shard_store(path("s.zarr"));
  test::put(shard, test::slurp(shard).substr(0, 30));  // the 68-byte index needs more
  expect_error(path("s.zarr"), "c/0/0/0", "truncated shard");
}

TEST_F(Malformed, ShardIndexPastTheEnd) {
  const auto shard = test::hand_shard_store(path("s.zarr"));
  const std::uint64_t none = ~std::uint64_t{0};
  test::put(shard, test::le_bytes<std::uint16_t>({1, 2, 3, 4, 5, 6, 7, 8}) +
                       test::with_crc(
                           test::le_bytes<std::uint64_t>({0, 8, none, none, none, none, 80, 8})));
  expect_error(path("s.zarr"), "c/0/0/0", "lies past the shard");
}

TEST_F(Malformed, ShardIndexChecksum) {
  const auto shard = test::hand_shard_store(path("s.zarr"));
  std::string bytes = test::slurp(shard);
  bytes[bytes.size() - 1] = static_cast<char>(bytes.back() ^ 1);
  test::put(shard, bytes);
  expect_error(path("s.zarr"), "shard index", "crc32c checksum mismatch");
}

TEST_F(Malformed, CorruptCompressedData) {
  for (const char* id : {"zstd", "blosc", "gzip"}) {
    SCOPED_TRACE(id);
    const std::string store = path(std::string(id) + ".zarr");
    test::v2_store(store,
                   test::zarray("[2, 2, 2]", "[2, 2, 2]", std::string(R"({"id": ")") + id + "\"}"));
    test::put(store + "/0/0.0.0", std::string(24, '\x5A'));
    expect_error(store, "0.0.0", "");
  }
}

TEST_F(Malformed, DatasetPathLeavesTheStore) {
  test::v2_store(path("s.zarr"), test::zarray("[2, 2, 2]", "[2, 2, 2]"), "../outside");
  expect_error(path("s.zarr"), ".zattrs", "leaves the store");
  test::v2_store(path("t.zarr"), test::zarray("[2, 2, 2]", "[2, 2, 2]"), "/etc");
  expect_error(path("t.zarr"), ".zattrs", "not a relative path");
}

TEST_F(Malformed, SymlinkLeavesTheStore) {
  test::v2_store(path("s.zarr"), test::zarray("[2, 2, 2]", "[2, 2, 2]"));
  test::put(path("secret"), std::string(16, 's'));
  std::filesystem::create_symlink(path("secret"), path("s.zarr/0/0.0.0"));
  expect_error(path("s.zarr"), "0.0.0", "leads outside the store", "forbidden");
  // A level folder that is a link out of the store.
  test::v2_store(path("lvl"), test::zarray("[2, 2, 2]", "[2, 2, 2]"));
  test::put(path("t.zarr/.zattrs"), test::slurp(path("lvl/.zattrs")));
  std::filesystem::create_directory_symlink(path("lvl/0"), path("t.zarr/0"));
  expect_error(path("t.zarr"), "t.zarr/0", "leads outside the store", "forbidden");
}

TEST_F(Malformed, NotAStore) {
  std::filesystem::create_directories(path("empty.zarr"));
  expect_error(path("empty.zarr"), "empty.zarr", "a folder is a volume only as an OME-Zarr store");
  test::put(path("g.zarr/.zgroup"), R"({"zarr_format": 2})");
  test::put(path("g.zarr/.zattrs"), R"({"name": "no image"})");
  expect_error(path("g.zarr"), ".zattrs", "no multiscales");
}

TEST_F(Malformed, LevelsThatDisagree) {
  test::v2_store(path("s.zarr"), test::zarray("[2, 2, 2]", "[2, 2, 2]"));
  test::put(path("s.zarr/1/.zarray"), test::zarray("[2, 2]", "[2, 2]"));
  test::put(path("s.zarr/.zattrs"), R"({"multiscales": [{"axes": ["z", "y", "x"],
      "datasets": [{"path": "0"}, {"path": "1"}]}]})");
  expect_error(path("s.zarr"), "1/.zarray", "has 2 dimensions, level 0 has 3");
}

// A box outside the level and a bad channel are errors of the request, not of the file.
TEST_F(Malformed, BadRequests) {
  test::hand_shard_store(path("s.zarr"));
  const auto s = zarr::Store::open(path("s.zarr"));
  std::vector<std::byte> out(2);
  EXPECT_THROW(s.read_region(0, 0, 0, {{0, 0, 0}, {5, 1, 1}}, out), UserError);
  EXPECT_THROW(s.read_region(0, 1, 0, {{0, 0, 0}, {1, 1, 1}}, out), UserError);
  EXPECT_THROW(s.read_region(1, 0, 0, {{0, 0, 0}, {1, 1, 1}}, out), UserError);
  try {
    load_volume(path("s.zarr"), LoadOptions{1 << 20, 3});
    ADD_FAILURE() << "time point 3 loaded";
  } catch (const UserError& e) {
    EXPECT_EQ(e.field(), "volume.time");
  }
}

}  // namespace
}  // namespace ivie
