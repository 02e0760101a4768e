// Bad files: truncated, wrong magic, over the memory budget, zero dims, inconsistent channels,
// unsupported formats. Each must be a UserError naming the file and the problem, with no large
// allocation. Depends on: renderer/volume (load.h), tests/volume/files.h, GoogleTest.
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "renderer/volume/load.h"
#include "tests/volume/files.h"

// The largest single operator-new request since the last reset: how the tests see that a file
// declaring gigabytes was refused before its buffer was made. Replacing the global operator new
// is the standard hook for this; it covers std::vector, which holds every sample buffer.
namespace {
std::atomic<std::size_t> g_largest{0};
}

[[gnu::noinline]] void* operator new(std::size_t n) {
  std::size_t seen = g_largest.load(std::memory_order_relaxed);
  while (n > seen && !g_largest.compare_exchange_weak(seen, n)) {
  }
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
// Not inlined: GCC would otherwise see free() meet operator new and warn of a mismatch.
[[gnu::noinline]] void operator delete(void* p) noexcept { std::free(p); }
[[gnu::noinline]] void operator delete(void* p, std::size_t) noexcept { std::free(p); }

using namespace ivie;
using ivie::test::as_bytes;
using ivie::test::write_bytes;

namespace {

class BadFiles : public test::TempDir {
 protected:
  // Runs `f`, which must throw a UserError; checks that the message names the file and
  // contains `problem`, and that no allocation reached `max_alloc` bytes.
  void expect_error(const std::function<void()>& f, const std::string& file,
                    const std::string& problem, std::size_t max_alloc = 1 << 20,
                    const std::string& code = "bad_file") {
    g_largest = 0;
    std::string message = "(no error)", got_code;
    try {
      f();
    } catch (const UserError& e) {
      message = e.what();
      got_code = e.code();
      EXPECT_EQ(e.field(), file);
    }
    EXPECT_NE(message.find(file), std::string::npos) << message;
    EXPECT_NE(message.find(problem), std::string::npos) << message;
    EXPECT_EQ(got_code, code) << message;
    EXPECT_LT(g_largest.load(), max_alloc) << message;
  }
  void expect_load_error(const std::string& name, const std::string& problem,
                         const LoadOptions& options = {}, const std::string& code = "bad_file") {
    const std::string p = path(name);
    expect_error([&] { load_volume(p, options); }, p, problem, 1 << 20, code);
  }
};

std::string nrrd(const std::string& type, const std::string& sizes, const std::string& extra = "",
                 int dimension = 3) {
  return "NRRD0004\ntype: " + type + "\ndimension: " + std::to_string(dimension) +
         "\nsizes: " + sizes + "\nendian: little\nencoding: raw\n" + extra + "\n";
}

TEST_F(BadFiles, TruncatedNrrdIsRefusedBeforeAllocating) {
  // 4 MB declared, 100 bytes present: the size check comes before the buffer.
  write_bytes(path("t.nrrd"), nrrd("ushort", "1024 1024 2") + std::string(100, '\0'));
  expect_load_error("t.nrrd", "truncated");
}

TEST_F(BadFiles, TruncatedGzipNrrd) {
  const std::vector<std::uint16_t> values(64 * 64 * 4, 7);
  const std::string gz = test::gzip(as_bytes(values));
  write_bytes(path("g.nrrd"),
              "NRRD0004\ntype: ushort\ndimension: 3\nsizes: 64 64 4\n"
              "endian: little\nencoding: gzip\n\n" +
                  gz.substr(0, gz.size() / 2));
  expect_load_error("g.nrrd", "truncated");
  // A stream that decodes fine but holds too few samples.
  write_bytes(path("s.nrrd"),
              "NRRD0004\ntype: ushort\ndimension: 3\nsizes: 64 64 5\n"
              "endian: little\nencoding: gzip\n\n" +
                  gz);
  expect_load_error("s.nrrd", "truncated");
  write_bytes(path("c.nrrd"),
              "NRRD0004\ntype: ushort\ndimension: 3\nsizes: 64 64 4\n"
              "endian: little\nencoding: gzip\n\n" +
                  std::string(300, 'z'));
  expect_load_error("c.nrrd", "corrupt gzip");
}

TEST_F(BadFiles, TruncatedTiff) {
  test::TiffSpec s;
  s.width = 64;
  s.height = 64;
  s.pages = 6;
  s.rows_per_strip = 64;
  s.description = "ImageJ=1.54f\nimages=6\nslices=6\n";
  test::write_tiff(path("t.tif"), s);
  const std::string whole = test::read_bytes(path("t.tif"));
  // Cut inside the last page's samples: its directory and part of its strip are gone.
  write_bytes(path("t.tif"), whole.substr(0, whole.size() - 5000));
  expect_load_error("t.tif", "page");
}

TEST_F(BadFiles, TruncatedTiffDirectoriesOrSamples) {
  // ImageJ writes the first directory, then all samples, then the other directories: a cut
  // file loses directories, which libtiff notices while counting them.
  const std::string whole =
      test::read_bytes(std::string(IVIE_SHARED_DATA) + "/xyz_calibrated_16bit__golgi_bfa.tif");
  write_bytes(path("golgi.tif"), whole.substr(0, whole.size() * 9 / 10));
  expect_load_error("golgi.tif", "truncated or corrupt: the page directories end");
  // Directories intact, samples cut: one strip of 256 bytes, 100 present.
  write_bytes(path("s.tif"), test::tiny_tiff(16, 16, 256) + std::string(100, '\x05'));
  expect_load_error("s.tif", "cannot read strip");
}

TEST_F(BadFiles, TruncatedRaw) {
  write_bytes(path("r.raw"), std::string(1000, '\0'));
  const std::string p = path("r.raw");
  expect_error(
      [&] {
        load_raw(p, {{10, 10, 10}, SampleType::uint16, {1, 1, 1}, false, 1, 0});
      },
      p, "truncated");
  expect_error(
      [&] {
        load_raw(p, {{10, 10, 10}, SampleType::uint8, {1, 1, 1}, false, 1, 8});
      },
      p, "truncated");
}

TEST_F(BadFiles, WrongMagic) {
  write_bytes(path("a.tif"), "GIF89a, not a TIFF at all");
  expect_load_error("a.tif", "wrong magic");
  write_bytes(path("b.nrrd"), "NRRX0004\ntype: uchar\n");
  expect_load_error("b.nrrd", "wrong magic");
  write_bytes(path("c.vol"), "whatever");
  expect_load_error("c.vol", "unsupported format");
  write_bytes(path("d.tif"), "");
  expect_load_error("d.tif", "empty");
  write_bytes(path("e.raw"), "rawdata");
  expect_load_error("e.raw", "explicit dims");
  const std::string missing = path("missing.nrrd");
  expect_error([&] { probe_volume(missing); }, missing, "no such file", 1 << 20, "not_found");
  // TIFF magic but garbage after it.
  write_bytes(path("f.tif"), std::string("II*\0", 4) + std::string("\xff\xff\xff\x7f", 4) + "junk");
  expect_load_error("f.tif", "TIFF");
}

TEST_F(BadFiles, OverBudgetIsRefusedBeforeAllocating) {
  // 2 TiB declared in a 100-byte file, the default 8 GiB budget.
  write_bytes(path("big.nrrd"), nrrd("ushort", "16384 16384 4096"));
  expect_load_error("big.nrrd", "memory budget", {}, "too_large");
  // A real 2-channel file whose samples (2 x 64 x 64 x 16 x 2 = 256 KiB) exceed a 64 KiB budget.
  std::vector<std::uint16_t> values(2 * 64 * 64 * 16, 1);
  write_bytes(path("c.nrrd"), nrrd("ushort", "2 64 64 16", "", 4) + as_bytes(values));
  expect_load_error("c.nrrd", "memory budget", {64 << 10}, "too_large");
  // The same through libtiff.
  test::TiffSpec s;
  s.width = 64;
  s.height = 64;
  s.pages = 16;
  test::write_tiff(path("c.tif"), s);
  expect_load_error("c.tif", "memory budget", {64 << 10}, "too_large");
  // Raw with a declared size that overflows 64 bits.
  write_bytes(path("r.raw"), "tiny");
  const std::string p = path("r.raw");
  expect_error(
      [&] {
        load_raw(p,
                 {{1ll << 40, 1ll << 40, 1ll << 40}, SampleType::float32, {1, 1, 1}, false, 1, 0});
      },
      p, "overflows", 1 << 20, "too_large");
  expect_error(
      [&] {
        load_raw(p, {{4096, 4096, 4096}, SampleType::float32, {1, 1, 1}, false, 1, 0}, {1 << 20});
      },
      p, "memory budget", 1 << 20, "too_large");
  // The budget lets a file that fits through, and the allocation hook does see its buffer
  // (otherwise the checks above would pass vacuously).
  g_largest = 0;
  EXPECT_NO_THROW(load_volume(path("c.tif"), {256 << 10}));
  EXPECT_GE(g_largest.load(), 64u * 64u * 16u * 2u);
}

TEST_F(BadFiles, SignedToFloatConversionCountsAgainstTheBudget) {
  // 2 bytes per sample fit, the float copy (4 more) does not.
  std::vector<std::int16_t> values(32 * 32 * 32, -1);
  write_bytes(path("s.nrrd"), nrrd("short", "32 32 32") + as_bytes(values));
  expect_load_error("s.nrrd", "memory budget", {100 << 10}, "too_large");
  EXPECT_EQ(load_volume(path("s.nrrd"), {400 << 10}).type(), SampleType::float32);
}

TEST_F(BadFiles, ZeroDims) {
  write_bytes(path("z.nrrd"), nrrd("uchar", "4 0 4"));
  expect_load_error("z.nrrd", "dimension y is 0");
  write_bytes(path("n.nrrd"), nrrd("uchar", "4 -3 4"));
  expect_load_error("n.nrrd", "dimension y is -3");
  write_bytes(path("c.nrrd"), nrrd("uchar", "0 4 4 4", "", 4));
  expect_load_error("c.nrrd", "channel");
  write_bytes(path("r.raw"), "abc");
  const std::string p = path("r.raw");
  expect_error(
      [&] {
        load_raw(p, {{0, 1, 1}, SampleType::uint8, {1, 1, 1}, false, 1, 0});
      },
      p, "dimension x is 0");
  expect_error(
      [&] {
        load_raw(p, {{1, 1, 1}, SampleType::uint8, {1, 1, 1}, false, 0, 0});
      },
      p, "channel count is 0");
  // A TIFF whose ImageWidth is 0: a hand-made file, as libtiff will not write one.
  write_bytes(path("z.tif"), test::tiny_tiff(0, 4, 0));
  expect_load_error("z.tif", "TIFF");
}

TEST_F(BadFiles, InconsistentChannelCount) {
  test::TiffSpec s;
  s.pages = 5;
  s.description = "ImageJ=1.54f\nimages=5\nchannels=2\n";
  test::write_tiff(path("a.tif"), s);
  expect_load_error("a.tif", "inconsistent channel count");
  s.description = "ImageJ=1.54f\nimages=6\nchannels=2\nslices=3\n";  // 5 pages, not 6
  test::write_tiff(path("b.tif"), s);
  expect_load_error("b.tif", "inconsistent page count");
  s.description = "ImageJ=1.54f\nimages=5\nchannels=2\nslices=3\n";  // 2 x 3 is not 5
  test::write_tiff(path("c.tif"), s);
  expect_load_error("c.tif", "inconsistent channel count");
  s.description =
      "<OME><Image><Pixels DimensionOrder=\"XYZCT\" SizeX=\"8\" SizeY=\"6\" "
      "SizeZ=\"3\" SizeC=\"2\" SizeT=\"1\"/></Image></OME>";
  test::write_tiff(path("d.ome.tif"), s);
  expect_load_error("d.ome.tif", "inconsistent channel count");
  s.description =
      "<OME><Image><Pixels DimensionOrder=\"XYZCT\" SizeX=\"9\" SizeY=\"6\"/></Image></OME>";
  test::write_tiff(path("e.ome.tif"), s);
  expect_load_error("e.ome.tif", "SizeX");
  s.description =
      "<OME><Image><Pixels DimensionOrder=\"XYZZT\" SizeX=\"8\" SizeY=\"6\"/></Image></OME>";
  test::write_tiff(path("f.ome.tif"), s);
  expect_load_error("f.ome.tif", "DimensionOrder");
  // Pages of different sizes cannot be one stack.
  test::TiffSpec small;
  small.pages = 2;
  test::write_tiff(path("g.tif"), small);
  small.width = 4;
  small.pages = 1;
  test::write_tiff(path("g.tif"), small, true);
  expect_load_error("g.tif", "page 2 is 4x6");
}

TEST_F(BadFiles, UnsupportedSampleFormat) {
  test::TiffSpec rgb;
  rgb.bits = 8;
  rgb.samples = 3;
  test::write_tiff(path("rgb.tif"), rgb);
  expect_load_error("rgb.tif", "3 samples per pixel");
  test::TiffSpec i32;
  i32.bits = 32;
  i32.format = SAMPLEFORMAT_INT;
  test::write_tiff(path("i32.tif"), i32);
  expect_load_error("i32.tif", "32-bit signed integer");
  test::TiffSpec f64;
  f64.bits = 64;
  f64.format = SAMPLEFORMAT_IEEEFP;
  f64.value = [](std::uint32_t, std::uint32_t, std::uint32_t) { return 0.0; };
  test::write_tiff(path("f64.tif"), f64);
  expect_load_error("f64.tif", "64-bit floating-point");
  test::TiffSpec bits;
  bits.bits = 1;
  test::write_tiff(path("bits.tif"), bits);
  expect_load_error("bits.tif", "1-bit");

  write_bytes(path("d.nrrd"), nrrd("double", "2 2 2") + std::string(64, '\0'));
  expect_load_error("d.nrrd", "type: 'double' is not supported");
  write_bytes(
      path("a.nrrd"),
      "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: ascii\n\n1 2 3 4 5 6 7 8\n");
  expect_load_error("a.nrrd", "encoding: 'ascii' is not supported");
  write_bytes(path("2d.nrrd"), nrrd("uchar", "4 4", "", 2) + std::string(16, '\0'));
  expect_load_error("2d.nrrd", "dimension: 2 is not supported");
  write_bytes(path("e.nrrd"),
              "NRRD0004\ntype: ushort\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n\n" +
                  std::string(16, '\0'));
  expect_load_error("e.nrrd", "no 'endian' field");
  write_bytes(path("s.nrrd"),
              nrrd("uchar", "2 2 2", "spacings: 1 zero 1\n") + std::string(8, '\0'));
  expect_load_error("s.nrrd", "spacings: 'zero' is not a number");
  write_bytes(path("l.nrrd"), nrrd("uchar", "2 2 2", "data file: LIST\n") + "a.raw\n");
  expect_load_error("l.nrrd", "lists of data files");
}

TEST_F(BadFiles, ProbeReportsHeaderErrors) {
  // Probing checks the header's numbers too (it costs nothing and a listing must not lie).
  write_bytes(path("z.nrrd"), nrrd("uchar", "4 0 4"));
  const std::string p = path("z.nrrd");
  expect_error([&] { probe_volume(p); }, p, "dimension y is 0");
  test::TiffSpec rgb;
  rgb.bits = 8;
  rgb.samples = 3;
  test::write_tiff(path("rgb.tif"), rgb);
  const std::string r = path("rgb.tif");
  expect_error([&] { probe_volume(r); }, r, "samples per pixel");
}

}  // namespace
