// The Zarr reader's and writer's byte codecs: blosc, zstd, zlib/gzip inflate and crc32c, each
// decoder bounded; blosc and zstd encoders.
// Depends on: codecs.h, renderer/core/errors.h; zlib, libzstd, libblosc.
#include "renderer/zarr/codecs.h"

#include <blosc.h>
#include <zlib.h>
#include <zstd.h>
#include <zstd_errors.h>

#include <algorithm>
#include <array>
#include <cstring>
#include <memory>
#include <stdexcept>

#include "renderer/core/errors.h"

namespace ivie::zarr::detail {

namespace {

void inflate_bounded(std::span<const std::byte> in, std::size_t limit, const std::string& file,
                     std::vector<std::byte>& out) {
  z_stream z{};
  // 15 + 32: the largest window, with a zlib or a gzip header detected by zlib itself.
  if (inflateInit2(&z, 15 + 32) != Z_OK) throw file_error(file, "zlib cannot start");
  out.resize(limit);
  z.next_in = reinterpret_cast<Bytef*>(const_cast<std::byte*>(in.data()));
  std::size_t in_left = in.size(), done = 0;
  int rc = Z_OK;
  for (;;) {
    const auto in_step = static_cast<uInt>(std::min<std::size_t>(in_left, 1u << 30));
    const auto out_step = static_cast<uInt>(std::min<std::size_t>(limit - done, 1u << 30));
    z.avail_in = in_step;
    z.avail_out = out_step;
    z.next_out = reinterpret_cast<Bytef*>(out.data() + done);
    rc = inflate(&z, Z_NO_FLUSH);
    in_left -= in_step - z.avail_in;
    done += out_step - z.avail_out;
    if (rc == Z_STREAM_END) break;
    if (rc != Z_OK && rc != Z_BUF_ERROR) {
      const std::string msg = z.msg ? z.msg : "zlib error";
      inflateEnd(&z);
      throw file_error(file, "corrupt zlib/gzip data: " + msg);
    }
    if (done == limit) {
      // Full: one byte more would exceed what the chunk may hold.
      Bytef extra = 0;
      z.next_out = &extra;
      z.avail_out = 1;
      z.avail_in = static_cast<uInt>(std::min<std::size_t>(in_left, 1u << 30));
      rc = inflate(&z, Z_NO_FLUSH);
      inflateEnd(&z);
      if (z.avail_out == 0)
        throw file_error(file, "the compressed chunk inflates past the " + std::to_string(limit) +
                                   " bytes it may hold");
      if (rc == Z_STREAM_END) break;
      throw file_error(file, "truncated zlib/gzip data");
    }
    if (in_left == 0 && z.avail_in == 0) {
      inflateEnd(&z);
      throw file_error(file, "truncated zlib/gzip data");
    }
  }
  inflateEnd(&z);
  out.resize(done);
}

void unblosc(std::span<const std::byte> in, std::size_t limit, const std::string& file,
             std::vector<std::byte>& out) {
  if (in.size() < BLOSC_MIN_HEADER_LENGTH)
    throw file_error(file, "blosc chunk of " + std::to_string(in.size()) +
                               " bytes is shorter than its 16-byte header");
  std::size_t nbytes = 0, cbytes = 0, blocksize = 0;
  blosc_cbuffer_sizes(in.data(), &nbytes, &cbytes, &blocksize);
  if (cbytes > in.size())
    throw file_error(file, "truncated blosc chunk: its header says " + std::to_string(cbytes) +
                               " bytes, the file holds " + std::to_string(in.size()));
  if (nbytes > limit)
    throw file_error(file, "blosc chunk declares " + std::to_string(nbytes) +
                               " decoded bytes, more than the " + std::to_string(limit) +
                               " it may hold");
  if (blosc_cbuffer_validate(in.data(), in.size(), &nbytes) != 0)
    throw file_error(file, "corrupt blosc header");
  out.resize(nbytes);
  if (nbytes == 0) return;
  const int n = blosc_decompress_ctx(in.data(), out.data(), out.size(), 1);
  if (n < 0 || static_cast<std::size_t>(n) != nbytes)
    throw file_error(file, "corrupt blosc data (blosc error " + std::to_string(n) + ")");
}

void unzstd(std::span<const std::byte> in, std::size_t limit, const std::string& file,
            std::vector<std::byte>& out) {
  const auto declared = ZSTD_getFrameContentSize(in.data(), in.size());
  if (declared == ZSTD_CONTENTSIZE_ERROR) throw file_error(file, "corrupt zstd frame header");
  if (declared != ZSTD_CONTENTSIZE_UNKNOWN && declared > limit)
    throw file_error(file, "zstd chunk declares " + std::to_string(declared) +
                               " decoded bytes, more than the " + std::to_string(limit) +
                               " it may hold");
  out.resize(limit);
  const std::size_t n = ZSTD_decompress(out.data(), out.size(), in.data(), in.size());
  if (ZSTD_isError(n)) {
    if (ZSTD_getErrorCode(n) == ZSTD_error_dstSize_tooSmall)
      throw file_error(
          file, "the zstd chunk decodes past the " + std::to_string(limit) + " bytes it may hold");
    throw file_error(file, std::string("corrupt zstd data: ") + ZSTD_getErrorName(n));
  }
  out.resize(n);
}

std::array<std::uint32_t, 256> crc_table() {
  std::array<std::uint32_t, 256> t{};
  for (std::uint32_t i = 0; i < 256; ++i) {
    std::uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = c & 1 ? 0x82F63B78u ^ (c >> 1) : c >> 1;
    t[i] = c;
  }
  return t;
}

}  // namespace

void decompress(Compressor c, std::span<const std::byte> in, std::size_t limit,
                const std::string& file, std::vector<std::byte>& out) {
  switch (c) {
    case Compressor::none:
      if (in.size() > limit)
        throw file_error(file, "uncompressed chunk of " + std::to_string(in.size()) +
                                   " bytes is larger than the " + std::to_string(limit) +
                                   " it may hold");
      out.assign(in.begin(), in.end());
      return;
    case Compressor::blosc:
      return unblosc(in, limit, file, out);
    case Compressor::zstd:
      return unzstd(in, limit, file, out);
    case Compressor::zlib:
    case Compressor::gzip:
      return inflate_bounded(in, limit, file, out);
  }
}

void compress(Compressor c, std::span<const std::byte> in, std::size_t width,
              std::vector<std::byte>& out) {
  switch (c) {
    case Compressor::none:
      out.assign(in.begin(), in.end());
      return;
    case Compressor::zstd: {
      // One context per thread, reused from chunk to chunk (ZSTD_compress() would make one each
      // time).
      thread_local std::unique_ptr<ZSTD_CCtx, decltype(&ZSTD_freeCCtx)> ctx(ZSTD_createCCtx(),
                                                                            ZSTD_freeCCtx);
      out.resize(ZSTD_compressBound(in.size()));
      const std::size_t n =
          ZSTD_compressCCtx(ctx.get(), out.data(), out.size(), in.data(), in.size(), kZstdLevel);
      if (ZSTD_isError(n))
        throw std::runtime_error(std::string("zarr::detail::compress(): zstd: ") +
                                 ZSTD_getErrorName(n));
      out.resize(n);
      return;
    }
    case Compressor::blosc: {
      out.resize(in.size() + BLOSC_MAX_OVERHEAD);
      const int n = blosc_compress_ctx(kBloscLevel, BLOSC_SHUFFLE, width, in.size(), in.data(),
                                       out.data(), out.size(), kBloscCname, 0, 1);
      if (n <= 0)
        throw std::runtime_error("zarr::detail::compress(): blosc error " + std::to_string(n));
      out.resize(static_cast<std::size_t>(n));
      return;
    }
    case Compressor::zlib:
    case Compressor::gzip:
      break;
  }
  throw std::logic_error("zarr::detail::compress(): zlib and gzip are not written");
}

std::uint32_t crc32c(std::span<const std::byte> data) {
  static const auto table = crc_table();
  std::uint32_t c = 0xFFFFFFFFu;
  for (auto b : data) c = table[(c ^ static_cast<std::uint8_t>(b)) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

void check_crc32c(std::vector<std::byte>& data, const std::string& file) {
  if (data.size() < 4)
    throw file_error(file, "shorter than the 4-byte crc32c checksum it should end with");
  const std::size_t n = data.size() - 4;
  std::uint32_t stored = 0;
  for (int i = 3; i >= 0; --i)
    stored = (stored << 8) | static_cast<std::uint8_t>(data[n + static_cast<std::size_t>(i)]);
  const std::uint32_t actual = crc32c(std::span<const std::byte>(data.data(), n));
  if (stored != actual)
    throw file_error(file, "crc32c checksum mismatch (stored " + std::to_string(stored) +
                               ", computed " + std::to_string(actual) + ")");
  data.resize(n);
}

}  // namespace ivie::zarr::detail
