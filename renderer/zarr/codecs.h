// Internals of the Zarr reader and writer: the byte codecs (blosc, zstd, zlib/gzip, crc32c), each
// decoder bounded by the size its output may have so a corrupt or hostile chunk never allocates
// past it, and the encoders the writer uses (blosc, zstd).
// Depends on: renderer/core/errors.h; zlib, libzstd, libblosc in codecs.cpp.
#pragma once
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace ivie::zarr::detail {

enum class Compressor { none, blosc, zstd, zlib, gzip };

// Decodes `in` compressed by `c` into `out` (resized to what it holds, at most `limit` bytes:
// a buffer reused from chunk to chunk is neither reallocated nor zeroed); throws a file_error
// naming `file` for corrupt data or an output that would exceed the limit (a "chunk bomb" is
// refused before it is inflated: blosc's and zstd's headers declare their sizes).
void decompress(Compressor c, std::span<const std::byte> in, std::size_t limit,
                const std::string& file, std::vector<std::byte>& out);

// Encodes `in` by `c` (none, blosc or zstd) into `out`, resized to what it holds. `width` is the
// sample size (blosc shuffles bytes by it). Zlib and gzip are only decoded (a logic_error here).
void compress(Compressor c, std::span<const std::byte> in, std::size_t width,
              std::vector<std::byte>& out);

// compress()'s settings, which the writer's codec metadata states: zstd at level 3 (zstd's own
// default); blosc with its internal zstd at level 5 and byte shuffle.
inline constexpr int kZstdLevel = 3;
inline constexpr const char* kBloscCname = "zstd";
inline constexpr int kBloscLevel = 5;

// CRC-32C (Castagnoli), as Zarr v3's crc32c codec stores it.
std::uint32_t crc32c(std::span<const std::byte> data);

// Strips and checks the 4-byte little-endian crc32c at the end of `data`.
void check_crc32c(std::vector<std::byte>& data, const std::string& file);

}  // namespace ivie::zarr::detail
