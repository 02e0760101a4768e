// Bad files: truncated, wrong magic, over the memory budget, zero dims, inconsistent channels,
// unsupported formats, hostile files (random bytes, size lies, pipes, NUL bytes in paths). Each
// must be a UserError naming the file and the problem, with no large allocation. Depends on:
// renderer/volume (load.h), tests/volume/files.h, GoogleTest.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <atomic>
#include <cstdlib>
#include <new>
#include <random>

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

// The store gives a load the probe's load_bytes() (issue 23: a 33x41x25 `short` NRRD with
// negatives was refused on upload, its budget being bytes(), the float32 outcome, while the
// conversion holds one channel's integers beside the floats). Every signed layout fits it, and
// bytes() alone does not where a sample is negative.
TEST_F(BadFiles, TheProbesLoadBytesAreTheBudgetASignedLoadNeeds) {
  std::vector<std::int16_t> shorts(33 * 41 * 25, 7);
  shorts[100] = -5;
  write_bytes(path("s.nrrd"), nrrd("short", "33 41 25") + as_bytes(shorts));
  write_bytes(path("p.nrrd"), nrrd("signed short int", "33 41 25") +
                                  as_bytes(std::vector<std::int16_t>(33 * 41 * 25, 7)));
  std::vector<std::int8_t> bytes(2 * 8 * 8 * 8, 3);
  bytes[1] = -1;
  write_bytes(path("c.nrrd"), nrrd("int8_t", "2 8 8 8", "", 4) + as_bytes(bytes));
  test::TiffSpec t;  // large enough that libtiff's own structures fit its allocation limit
  t.width = 64;
  t.height = 32;
  t.rows_per_strip = 32;
  t.format = SAMPLEFORMAT_INT;
  t.value = [](std::uint32_t p, std::uint32_t x, std::uint32_t) { return p * 10.0 - x; };
  test::write_tiff(path("s.tif"), t);
  t.bits = 8;
  test::write_tiff(path("b.tif"), t);
  const std::size_t voxels = 33 * 41 * 25;
  EXPECT_EQ(probe_volume(path("s.nrrd")).load_bytes(), voxels * (4 + 2));
  EXPECT_EQ(probe_volume(path("c.nrrd")).load_bytes(), 2 * 512 * 4 + 512 * 1);
  for (const char* name : {"s.nrrd", "p.nrrd", "c.nrrd", "s.tif", "b.tif"}) {
    const VolumeInfo info = probe_volume(path(name));
    Volume v;
    ASSERT_NO_THROW(v = load_volume(path(name), {info.load_bytes()})) << name;
    EXPECT_EQ(v.type(), name == std::string("p.nrrd") ? SampleType::uint16 : SampleType::float32)
        << name;
    if (name != std::string("p.nrrd"))
      expect_load_error(name, "memory budget", {info.bytes()}, "too_large");
  }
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
  // Found by fuzz_raw: a raw layout with a non-positive spacing loaded.
  expect_error(
      [&] {
        load_raw(p, {{1, 1, 1}, SampleType::uint8, {-1, 1, 1}, false, 1, 0});
      },
      p, "spacing of axis x");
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

// True when every byte of `s` is printable ASCII: such a message is valid UTF-8 and safe in JSON.
bool printable_ascii(const std::string& s) {
  return std::all_of(s.begin(), s.end(), [](char c) { return c >= 0x20 && c < 0x7F; });
}

TEST_F(BadFiles, RandomBytesAfterNrrdMagicAreABadFileWithAPrintableMessage) {
  // Issue 9 item 2: "NRRD0004" and random bytes killed the server, because the message quoted
  // the header line's bytes and the server's JSON writer throws on invalid UTF-8. Every such file
  // must be a UserError whose message is printable ASCII and short.
  for (unsigned seed = 0; seed < 300; ++seed) {
    std::mt19937 rng(seed);
    std::string bytes = "NRRD0004\n";
    const std::size_t n = rng() % 4096;
    for (std::size_t i = 0; i < n; ++i) bytes += static_cast<char>(rng());
    write_bytes(path("r.nrrd"), bytes);
    const auto c = test::caught([&] { load_volume(path("r.nrrd")); });
    EXPECT_EQ(c.code, "bad_file") << "seed " << seed;
    EXPECT_TRUE(printable_ascii(c.message)) << "seed " << seed << ": " << c.message;
    // The path, a header line cut at 80 bytes (4 characters each as \xNN) and the explanation.
    EXPECT_LT(c.message.size(), path("r.nrrd").size() + 80 * 4 + 120) << c.message;
  }
}

TEST_F(BadFiles, FileTextInMessagesAndUnitsIsEscaped) {
  write_bytes(path("t.nrrd"), nrrd("\xff\xfe", "2 2 2") + std::string(8, '\0'));
  expect_load_error("t.nrrd", "type: '\\xFF\\xFE' is not supported");
  // A unit is shown in listings: an unknown one comes back escaped, a known one normalised.
  write_bytes(path("u.nrrd"), nrrd("uchar", "2 2 2", "space units: \"\xC3\x28\" \"um\" \"um\"\n") +
                                  std::string(8, '\0'));
  EXPECT_EQ(load_volume(path("u.nrrd")).unit, "\\xC3(");
  test::TiffSpec s;
  s.description = "ImageJ=1.54f\nimages=4\nslices=4\nunit=\xB5m\xff\n";
  test::write_tiff(path("u.tif"), s);
  EXPECT_TRUE(printable_ascii(load_volume(path("u.tif")).unit));
}

TEST_F(BadFiles, NulInAPathIsRefusedNamingVolumePath) {
  // Issue 9 item 9: the operating system opens what comes before a NUL, so "a.nrrd\0junk" would
  // load a.nrrd under another name. Every entry point refuses it as the scene's volume.path.
  write_bytes(path("a.nrrd"), nrrd("uchar", "2 2 2") + std::string(8, '\0'));
  const std::string p = path("a.nrrd") + std::string(1, '\0') + "junk";
  for (const auto& f : std::vector<std::function<void()>>{
           [&] { load_volume(p); }, [&] { probe_volume(p); },
           [&] {
             load_raw(p, {{2, 2, 2}, SampleType::uint8, {1, 1, 1}, false, 1, 0});
           }}) {
    try {
      f();
      ADD_FAILURE() << "a path with a NUL was opened";
    } catch (const UserError& e) {
      EXPECT_EQ(e.code(), "invalid_field");
      EXPECT_EQ(e.field(), "volume.path");
      EXPECT_NE(std::string(e.what()).find("NUL"), std::string::npos) << e.what();
      EXPECT_TRUE(printable_ascii(e.what())) << e.what();
    }
  }
  // A detached header naming a data file with a NUL in it.
  write_bytes(path("d.nhdr"),
              nrrd("uchar", "2 2 2", "data file: a.nrrd" + std::string(1, '\0') + "x\n"));
  expect_load_error("d.nhdr", "contains a NUL byte");
  // Found by fuzz_nrrd: a data file name that is not UTF-8 went into the message as it was.
  write_bytes(path("u.nhdr"), nrrd("uchar", "2 2 2", "data file: d\xff\xfe\n"));
  expect_load_error("u.nhdr", "data file: 'd\\xFF\\xFE' is not valid UTF-8");
}

TEST_F(BadFiles, GzipThatInflatesPastItsHeaderIsALie) {
  // The header says 64 x 64 x 4 samples, the stream holds 64 x 64 x 5: refused, after inflating
  // one byte more than declared (not the rest).
  const std::vector<std::uint16_t> values(64 * 64 * 5, 3);
  write_bytes(path("m.nrrd"),
              "NRRD0004\ntype: ushort\ndimension: 3\nsizes: 64 64 4\n"
              "endian: little\nencoding: gzip\n\n" +
                  test::gzip(as_bytes(values)));
  expect_load_error("m.nrrd", "holds more than the 32768 bytes the header declares");
  // The same samples in two gzip members, the surplus in the second.
  const std::vector<std::uint16_t> four(64 * 64 * 4, 3), one(16, 3);
  write_bytes(path("n.nrrd"),
              "NRRD0004\ntype: ushort\ndimension: 3\nsizes: 64 64 4\n"
              "endian: little\nencoding: gzip\n\n" +
                  test::gzip(as_bytes(four)) + test::gzip(as_bytes(one)));
  expect_load_error("n.nrrd", "holds more than");
  // Padding after the last member is not gzip data: still a good file.
  write_bytes(path("p.nrrd"),
              "NRRD0004\ntype: ushort\ndimension: 3\nsizes: 64 64 4\n"
              "endian: little\nencoding: gzip\n\n" +
                  test::gzip(as_bytes(four)) + std::string(16, '\0'));
  EXPECT_EQ(load_volume(path("p.nrrd")).channel(0).at(63, 63, 3), 3.0);
}

TEST_F(BadFiles, GzipTooShortForItsHeaderIsRefusedBeforeAllocating) {
  // 1 GiB declared, 300 gzip bytes: deflate cannot inflate 300 bytes past ~310 KB (1032:1), so
  // this is refused before the 1 GiB buffer, within the default 8 GiB budget.
  write_bytes(path("b.nrrd"),
              "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 1024 1024 1024\n"
              "encoding: gzip\n\n" +
                  test::gzip(std::string(200000, 'a')));
  expect_load_error("b.nrrd", "can inflate to");
}

TEST_F(BadFiles, AGzipBombOverTheBudgetIsRefusedBeforeInflating) {
  // 1 GiB of zeros in ~1 MB of gzip, declared as what it is: under a 256 MiB budget the header's
  // size is refused before a buffer is allocated or a byte inflated. Had it been inflated, the
  // peak resident set would have grown by 1 GiB; 64 MiB is all the test may add.
  write_bytes(path("bomb.nrrd"),
              "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 1024 1024 1024\n"
              "encoding: gzip\n\n" +
                  test::gzip_zeros(std::size_t{1} << 30));
  ASSERT_LT(std::filesystem::file_size(path("bomb.nrrd")), std::uintmax_t{2} << 20);
  const std::size_t peak = test::peak_resident_bytes();
  LoadOptions o;
  o.memory_budget = std::size_t{256} << 20;
  try {
    load_volume(path("bomb.nrrd"), o);
    ADD_FAILURE() << "the bomb was loaded";
  } catch (const UserError& e) {
    EXPECT_EQ(e.code(), "too_large");
    EXPECT_NE(std::string(e.what()).find("more than the memory budget"), std::string::npos)
        << e.what();
  }
  EXPECT_LT(test::peak_resident_bytes(), peak + (std::size_t{64} << 20));
}

TEST_F(BadFiles, HeaderWithoutLineBreaksCostsNoMoreThanOneMegabyte) {
  // 8 MiB after the magic with no line break: the header reader stops at 1 MiB.
  write_bytes(path("h.nrrd"), "NRRD0004\n" + std::string(8 << 20, 'x'));
  const std::string p = path("h.nrrd");
  // 1 MiB of header text plus the string's growth slack.
  expect_error([&] { load_volume(p); }, p, "does not end within its first 1 MiB", 4 << 20);
  // "line skip" over a data file with no line breaks: skipped, not read into a string.
  write_bytes(path("data.bin"), std::string(8 << 20, 'y'));
  write_bytes(path("l.nhdr"), nrrd("uchar", "2 2 2", "data file: data.bin\nline skip: 1\n"));
  const std::string l = path("l.nhdr");
  expect_error([&] { load_volume(l); }, path("data.bin"), "line skip", 1 << 20);
}

TEST_F(BadFiles, PipesAndFoldersAreNotOpened) {
  // A FIFO would block a load (and its thread) forever; a folder is not a volume.
  ASSERT_EQ(::mkfifo(path("f.nrrd").c_str(), 0600), 0);
  expect_load_error("f.nrrd", "not a regular file");
  std::filesystem::create_directories(path("dir.tif"));
  expect_load_error("dir.tif", "not a regular file");
  for (const char* encoding : {"raw", "gzip"}) {
    write_bytes(path("g.nhdr"), "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: " +
                                    std::string(encoding) + "\ndata file: f.nrrd\n\n");
    const std::string g = path("g.nhdr");
    expect_error([&] { load_volume(g); }, path("f.nrrd"), "");
  }
}

TEST_F(BadFiles, OmeXmlIsParsedAsXml) {
  test::TiffSpec s;
  s.pages = 2;
  s.description = "<OME><Image><Pixels SizeX=\"8\" SizeY=\"6\" SizeZ=\"2\"></Image></OME>";
  test::write_tiff(path("m.ome.tif"), s);
  expect_load_error("m.ome.tif", "OME-XML is not well-formed");
  // A Pixels element outside an Image (or a "Pixels" word in a comment) is not the image's.
  s.description =
      "<OME><!-- <Pixels SizeX=\"8\" SizeY=\"6\" SizeZ=\"9\"/> --><Image>"
      "<Pixels SizeX=\"8\" SizeY=\"6\" SizeZ=\"2\" DimensionOrder=\"XYZCT\"/></Image></OME>";
  test::write_tiff(path("c.ome.tif"), s);
  EXPECT_EQ(load_volume(path("c.ome.tif")).dims()[2], 2);
  // Counts whose product overflows 64 bits are a corrupt file, not undefined behaviour.
  s.description =
      "<OME><Image><Pixels SizeX=\"8\" SizeY=\"6\" SizeZ=\"4294967296\" SizeC=\"4294967296\" "
      "SizeT=\"4\"/></Image></OME>";
  test::write_tiff(path("o.ome.tif"), s);
  expect_load_error("o.ome.tif", "overflows");
  s.description = "ImageJ=1.54f\nimages=2\nchannels=4294967296\nframes=4294967296\nslices=1\n";
  test::write_tiff(path("o.tif"), s);
  expect_load_error("o.tif", "overflows");
}

}  // namespace
