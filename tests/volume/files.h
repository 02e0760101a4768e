// Test helpers: a per-test temporary folder and writers for NRRD, gzip, raw and TIFF files
// (TIFF through libtiff itself, so the loader is checked against the library's own encoder).
// Depends on: GoogleTest, libtiff, zlib.
#pragma once
#include <gtest/gtest.h>
#include <tiffio.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "renderer/core/errors.h"

namespace ivie::test {

// A fresh folder per test, removed afterwards.
class TempDir : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = std::filesystem::temp_directory_path() /
           ("ivie-volume-" + std::string(info->test_suite_name()) + "-" + info->name() + "-" +
            std::to_string(::getpid()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

 private:
  std::filesystem::path dir_;
};

inline void write_bytes(const std::string& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

inline std::string read_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

// The bytes of a vector of numbers in the machine's order, optionally reversed per word.
template <class T>
std::string as_bytes(const std::vector<T>& values, bool swap = false) {
  std::string out(values.size() * sizeof(T), '\0');
  std::memcpy(out.data(), values.data(), out.size());
  if (swap)
    for (std::size_t i = 0; i < out.size(); i += sizeof(T))
      std::reverse(out.begin() + static_cast<std::ptrdiff_t>(i),
                   out.begin() + static_cast<std::ptrdiff_t>(i + sizeof(T)));
  return out;
}

// gzip (not zlib) framing, as NRRD's "encoding: gzip" has it.
inline std::string gzip(const std::string& data) {
  z_stream z{};
  EXPECT_EQ(deflateInit2(&z, 6, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY), Z_OK);
  std::string out(deflateBound(&z, static_cast<uLong>(data.size())) + 64, '\0');
  z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  z.avail_in = static_cast<uInt>(data.size());
  z.next_out = reinterpret_cast<Bytef*>(out.data());
  z.avail_out = static_cast<uInt>(out.size());
  EXPECT_EQ(deflate(&z, Z_FINISH), Z_STREAM_END);
  out.resize(z.total_out);
  deflateEnd(&z);
  return out;
}

// `n` zero bytes, gzip-framed, deflated a MiB at a time: a bomb (1 GiB is ~1 MB on disk)
// without the inflated bytes in memory.
inline std::string gzip_zeros(std::size_t n) {
  z_stream z{};
  EXPECT_EQ(deflateInit2(&z, 9, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY), Z_OK);
  const std::string zeros(std::size_t{1} << 20, '\0');
  std::string out, chunk(1 << 16, '\0');
  for (std::size_t left = n;;) {
    const std::size_t step = std::min(left, zeros.size());
    z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(zeros.data()));
    z.avail_in = static_cast<uInt>(step);
    left -= step;
    const int flush = left == 0 ? Z_FINISH : Z_NO_FLUSH;
    int rc = Z_OK;
    do {
      z.next_out = reinterpret_cast<Bytef*>(chunk.data());
      z.avail_out = static_cast<uInt>(chunk.size());
      rc = deflate(&z, flush);
      out.append(chunk.data(), chunk.size() - z.avail_out);
    } while (z.avail_out == 0 || (flush == Z_FINISH && rc != Z_STREAM_END));
    if (left == 0) break;
  }
  deflateEnd(&z);
  return out;
}

// The process's peak resident set so far (VmHWM): a load that inflated a bomb raises it by the
// bomb's size, whatever the machine's speed.
inline std::size_t peak_resident_bytes() {
  std::ifstream status("/proc/self/status");
  for (std::string line; std::getline(status, line);)
    if (line.rfind("VmHWM:", 0) == 0) return std::stoull(line.substr(6)) * 1024;  // in kB
  ADD_FAILURE() << "no VmHWM in /proc/self/status";
  return 0;
}

// What a test TIFF looks like; value(page, x, y) gives every sample.
struct TiffSpec {
  std::uint32_t width = 8, height = 6, pages = 4;
  std::uint16_t bits = 16, format = SAMPLEFORMAT_UINT, samples = 1;
  bool big_endian = false;
  bool big_tiff = false;   // 64-bit offsets (BigTIFF)
  std::uint32_t tile = 0;  // 0: strips of `rows_per_strip` rows; else square tiles of this size
  std::uint32_t rows_per_strip = 2;
  std::uint16_t compression = COMPRESSION_NONE;
  std::string description;  // on the first page
  float resolution = 0;     // pixels per unit on x and y; 0: no resolution tags
  std::uint16_t resolution_unit = RESUNIT_NONE;
  std::function<double(std::uint32_t page, std::uint32_t x, std::uint32_t y)> value =
      [](std::uint32_t p, std::uint32_t x, std::uint32_t y) { return p * 100.0 + y * 10.0 + x; };
};

// Encodes one sample of `spec`'s type at `out`.
inline void put_sample(const TiffSpec& s, double v, unsigned char* out) {
  if (s.format == SAMPLEFORMAT_IEEEFP) {
    const auto f = static_cast<float>(v);
    std::memcpy(out, &f, 4);
  } else if (s.bits == 8) {
    const auto b = static_cast<std::int8_t>(static_cast<int>(v));
    std::memcpy(out, &b, 1);
  } else if (s.bits == 16) {
    const auto w = static_cast<std::int16_t>(static_cast<int>(v));
    std::memcpy(out, &w, 2);
  } else if (s.bits == 32) {
    const auto d = static_cast<std::int32_t>(v);
    std::memcpy(out, &d, 4);
  }
}

// Writes `spec` with libtiff ("b"/"l" picks the byte order; libtiff swaps the samples itself).
// With `append`, the pages are added to an existing file.
inline void write_tiff(const std::string& path, const TiffSpec& s, bool append = false) {
  const std::string mode =
      append ? "a" : std::string("w") + (s.big_endian ? "b" : "l") + (s.big_tiff ? "8" : "");
  TIFF* t = TIFFOpen(path.c_str(), mode.c_str());
  ASSERT_NE(t, nullptr);
  const std::size_t bytes = s.bits / 8 * s.samples;  // 0 for 1-bit: those rows stay zero
  for (std::uint32_t p = 0; p < s.pages; ++p) {
    TIFFSetField(t, TIFFTAG_IMAGEWIDTH, s.width);
    TIFFSetField(t, TIFFTAG_IMAGELENGTH, s.height);
    TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, s.bits);
    TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, s.samples);
    TIFFSetField(t, TIFFTAG_SAMPLEFORMAT, s.format);
    TIFFSetField(t, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
    TIFFSetField(t, TIFFTAG_PHOTOMETRIC, s.samples == 3 ? PHOTOMETRIC_RGB : PHOTOMETRIC_MINISBLACK);
    TIFFSetField(t, TIFFTAG_COMPRESSION, s.compression);
    if (p == 0 && !s.description.empty())
      TIFFSetField(t, TIFFTAG_IMAGEDESCRIPTION, s.description.c_str());
    if (s.resolution > 0) {
      TIFFSetField(t, TIFFTAG_XRESOLUTION, s.resolution);
      TIFFSetField(t, TIFFTAG_YRESOLUTION, s.resolution);
      TIFFSetField(t, TIFFTAG_RESOLUTIONUNIT, s.resolution_unit);
    }
    if (s.tile) {
      TIFFSetField(t, TIFFTAG_TILEWIDTH, s.tile);
      TIFFSetField(t, TIFFTAG_TILELENGTH, s.tile);
      std::vector<unsigned char> tile(s.tile * s.tile * bytes);
      for (std::uint32_t y0 = 0; y0 < s.height; y0 += s.tile)
        for (std::uint32_t x0 = 0; x0 < s.width; x0 += s.tile) {
          std::fill(tile.begin(), tile.end(), 0xAB);  // padding outside the image: must be ignored
          for (std::uint32_t y = 0; y < s.tile && y0 + y < s.height; ++y)
            for (std::uint32_t x = 0; x < s.tile && x0 + x < s.width; ++x)
              for (std::uint16_t c = 0; c < s.samples; ++c)
                put_sample(s, s.value(p, x0 + x, y0 + y),
                           &tile[((y * s.tile + x) * s.samples + c) * (s.bits / 8)]);
          ASSERT_GE(TIFFWriteTile(t, tile.data(), x0, y0, 0, 0), 0);
        }
    } else {
      TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, s.rows_per_strip);
      std::vector<unsigned char> row((s.width * s.samples * s.bits + 7) / 8);
      for (std::uint32_t y = 0; y < s.height; ++y) {
        for (std::uint32_t x = 0; x < s.width; ++x)
          for (std::uint16_t c = 0; c < s.samples; ++c)
            put_sample(s, s.value(p, x, y), &row[(x * s.samples + c) * (s.bits / 8)]);
        ASSERT_EQ(TIFFWriteScanline(t, row.data(), y, 0), 1);
      }
    }
    ASSERT_TRUE(TIFFWriteDirectory(t));
  }
  TIFFClose(t);
}

// A little-endian one-page 8-bit TIFF header and directory made by hand (libtiff will not
// write broken files): width x height, an optional ImageDescription, then one strip of
// `strip_bytes` declared to start right after them. Append the strip's bytes (or fewer, or
// more) to make the file.
inline std::string tiny_tiff(unsigned width, unsigned height, unsigned strip_bytes,
                             const std::string& description = "") {
  auto u16 = [](unsigned v) {
    return std::string{static_cast<char>(v & 255), static_cast<char>(v >> 8)};
  };
  auto u32 = [&](unsigned v) { return u16(v & 0xFFFF) + u16(v >> 16); };
  auto entry = [&](unsigned tag, unsigned type, unsigned count, unsigned value) {
    return u16(tag) + u16(type) + u32(count) + (type == 3 ? u16(value) + u16(0) : u32(value));
  };
  const unsigned entries = description.empty() ? 8 : 9;
  const unsigned text_at = 8 + 2 + entries * 12 + 4;
  const auto text_size = static_cast<unsigned>(description.empty() ? 0 : description.size() + 1);
  const unsigned data_at = text_at + text_size;
  std::string ifd = entry(256, 3, 1, width) + entry(257, 3, 1, height) + entry(258, 3, 1, 8) +
                    entry(259, 3, 1, 1) + entry(262, 3, 1, 1);
  if (!description.empty()) ifd += entry(270, 2, text_size, text_at);  // tags in ascending order
  ifd += entry(273, 4, 1, data_at) + entry(278, 3, 1, height) + entry(279, 4, 1, strip_bytes);
  return std::string("II*\0", 4) + u32(8) + u16(entries) + ifd + u32(0) +
         (description.empty() ? "" : description + std::string(1, '\0'));
}

// The code and message of the UserError `f` throws, or "(no error)" for both.
struct Caught {
  std::string code = "(no error)", message = "(no error)";
};
inline Caught caught(const std::function<void()>& f) {
  try {
    f();
  } catch (const UserError& e) {
    return {e.code(), e.what()};
  }
  return {};
}

}  // namespace ivie::test
