// Test helpers for tests/zarr: file writers that make parent folders, and a hand-made Zarr v3
// sharded store whose every byte the test knows. Depends on: GoogleTest, zlib, tests/volume/files.h
// (the per-test folder), renderer/zarr (crc32c of the index, itself checked against a vector).
#pragma once
#include <gtest/gtest.h>
#include <zlib.h>

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "renderer/zarr/codecs.h"
#include "tests/volume/files.h"

namespace ivie::test {

// A fresh folder per test, removed afterwards (tests/volume's).
using ZarrDir = TempDir;

// Writes `bytes` to `path`, making its folders.
inline void put(const std::string& path, const std::string& bytes) {
  std::filesystem::create_directories(std::filesystem::path(path).parent_path());
  write_bytes(path, bytes);
}

inline std::string slurp(const std::string& path) { return read_bytes(path); }

// Replaces the first `from` in the file at `path` by `to`.
inline void edit(const std::string& path, const std::string& from, const std::string& to) {
  std::string text = read_bytes(path);
  const auto at = text.find(from);
  ASSERT_NE(at, std::string::npos) << path << " holds no " << from;
  text.replace(at, from.size(), to);
  write_bytes(path, text);
}

// `bytes` compressed by zlib.
inline std::string zlib_packed(const std::string& bytes) {
  std::string packed(compressBound(bytes.size()), '\0');
  uLongf n = packed.size();
  compress(reinterpret_cast<Bytef*>(packed.data()), &n,
           reinterpret_cast<const Bytef*>(bytes.data()), bytes.size());
  return packed.substr(0, n);
}

template <class T>
std::string le_bytes(const std::vector<T>& v) {
  std::string out;
  for (T x : v)
    for (std::size_t b = 0; b < sizeof(T); ++b)
      out += static_cast<char>((static_cast<std::uint64_t>(x) >> (8 * b)) & 0xFF);
  return out;
}

inline std::string with_crc(const std::string& s) {
  const auto c = zarr::detail::crc32c(
      std::span<const std::byte>(reinterpret_cast<const std::byte*>(s.data()), s.size()));
  return s + le_bytes(std::vector<std::uint32_t>{c});
}

// A Zarr v2 / NGFF 0.4 store of one zyx level "0" with this .zarray (and a .zattrs naming it).
inline void v2_store(const std::string& root, const std::string& zarray,
                     const std::string& dataset_path = "0") {
  put(root + "/.zgroup", R"({"zarr_format": 2})");
  put(root + "/.zattrs", R"({"multiscales": [{"version": "0.4", "axes": [
      {"name": "z", "type": "space"}, {"name": "y", "type": "space"},
      {"name": "x", "type": "space"}],
      "datasets": [{"path": ")" +
                             dataset_path +
                             R"(", "coordinateTransformations": [
      {"type": "scale", "scale": [1, 1, 1]}]}]}]})");
  put(root + "/" + dataset_path + "/.zarray", zarray);
}

// The .zarray of a zyx uint16 array.
inline std::string zarray(const std::string& shape, const std::string& chunks,
                          const std::string& compressor = "null",
                          const std::string& dtype = "<u2") {
  return R"({"zarr_format": 2, "shape": )" + shape + R"(, "chunks": )" + chunks +
         R"(, "dtype": ")" + dtype + R"(", "compressor": )" + compressor +
         R"(, "fill_value": 0, "order": "C", "filters": null})";
}

// The sharded v3 store of the hand-computed test: uint16 z y x = 2 x 2 x 4, one shard holding
// inner chunks of 1 x 2 x 2 (local order (z0,x0) (z0,x1) (z1,x0) (z1,x1)); the first holds
// 1 2 3 4, the last 5 6 7 8, the other two are missing (fill 9). Index at the end, crc32c.
// Returns the shard's path so a test can spoil it.
inline std::string hand_shard_store(const std::string& root) {
  put(root + "/zarr.json", R"({"zarr_format": 3, "node_type": "group", "attributes": {"ome": {
      "version": "0.5", "multiscales": [{"axes": [
      {"name": "z", "type": "space", "unit": "micrometer"}, {"name": "y", "type": "space"},
      {"name": "x", "type": "space"}],
      "datasets": [{"path": "0", "coordinateTransformations": [
      {"type": "scale", "scale": [3, 2, 0.5]}, {"type": "translation",
      "translation": [1, 1, 1]}]}]}]}}})");
  put(root + "/0/zarr.json", R"({"zarr_format": 3, "node_type": "array", "shape": [2, 2, 4],
      "data_type": "uint16", "chunk_grid": {"name": "regular", "configuration":
      {"chunk_shape": [2, 2, 4]}}, "chunk_key_encoding": {"name": "default"}, "fill_value": 9,
      "codecs": [{"name": "sharding_indexed", "configuration": {"chunk_shape": [1, 2, 2],
      "codecs": [{"name": "bytes", "configuration": {"endian": "little"}}],
      "index_codecs": [{"name": "bytes", "configuration": {"endian": "little"}},
      {"name": "crc32c"}], "index_location": "end"}}]})");
  const std::string body = le_bytes<std::uint16_t>({1, 2, 3, 4, 5, 6, 7, 8});
  const std::uint64_t none = ~std::uint64_t{0};
  const std::string index = with_crc(le_bytes<std::uint64_t>({0, 8, none, none, none, none, 8, 8}));
  const std::string shard = root + "/0/c/0/0/0";
  put(shard, body + index);
  return shard;
}

}  // namespace ivie::test
