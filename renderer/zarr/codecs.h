// Internals of the Zarr reader: the byte codecs (blosc, zstd, zlib/gzip, crc32c), each bounded by
// the size its output may have so a corrupt or hostile chunk never allocates past it.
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

// CRC-32C (Castagnoli), as Zarr v3's crc32c codec stores it.
std::uint32_t crc32c(std::span<const std::byte> data);

// Strips and checks the 4-byte little-endian crc32c at the end of `data`.
void check_crc32c(std::vector<std::byte>& data, const std::string& file);

}  // namespace ivie::zarr::detail
