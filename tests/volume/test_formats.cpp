// The loaders on files written by the test: NRRD (gzip, detached, 4-D, types, directions), raw,
// TIFF (byte orders, tiles, compression, ImageJ hyperstacks, resolution units) and OME-TIFF.
// Depends on: renderer/volume (load.h), tests/volume/files.h (libtiff, zlib), GoogleTest.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>

#include "renderer/core/errors.h"
#include "renderer/volume/load.h"
#include "tests/volume/files.h"

using namespace ivie;
using ivie::test::as_bytes;
using ivie::test::write_bytes;

namespace {

class Formats : public test::TempDir {};

// A NRRD header with the given extra lines, ended by the blank line.
std::string nrrd_header(const std::string& type, const std::string& sizes, const std::string& extra,
                        int dimension = 3) {
  return "NRRD0004\n# written by the IVIE volume tests\ntype: " + type +
         "\ndimension: " + std::to_string(dimension) + "\nsizes: " + sizes + "\n" + extra + "\n\n";
}

// 0, 1, 2, ... (mod 60000): every voxel distinct within a small volume.
std::vector<std::uint16_t> ramp16(std::size_t n) {
  std::vector<std::uint16_t> v(n);
  for (std::size_t i = 0; i < n; ++i) v[i] = static_cast<std::uint16_t>((i * 7 + 3) % 60000);
  return v;
}

void expect_samples(const Field& f, const std::vector<std::uint16_t>& want) {
  ASSERT_EQ(f.type, SampleType::uint16);
  const auto got = f.samples<std::uint16_t>();
  ASSERT_EQ(got.size(), want.size());
  for (std::size_t i = 0; i < want.size(); ++i) ASSERT_EQ(got[i], want[i]) << "sample " << i;
}

constexpr bool big_host = std::endian::native == std::endian::big;

TEST_F(Formats, NrrdGzipRoundTrip) {
  const auto values = ramp16(8 * 6 * 5);
  write_bytes(path("g.nrrd"), nrrd_header("ushort", "8 6 5",
                                          "spacings: 0.5 0.5 2\nendian: little\nencoding: gzip") +
                                  test::gzip(as_bytes(values, big_host)));
  const Volume v = load_volume(path("g.nrrd"));
  EXPECT_EQ(v.dims(), (Dims{8, 6, 5}));
  EXPECT_EQ(v.spacing(), (Spacing{0.5, 0.5, 2}));
  expect_samples(v.channel(0), values);
  EXPECT_EQ(v.channel(0).range[0], 3);
  EXPECT_EQ(v.channel(0).range[1], (239 * 7 + 3) % 60000);
}

TEST_F(Formats, NrrdGzipConcatenatedMembersAreOneStream) {
  // `cat a.gz b.gz` is a valid gzip file; some tools write NRRD data that way.
  const auto values = ramp16(4 * 4 * 4);
  const std::string bytes = as_bytes(values, big_host);
  write_bytes(path("c.nrrd"), nrrd_header("uint16", "4 4 4", "endian: little\nencoding: gz") +
                                  test::gzip(bytes.substr(0, 50)) + test::gzip(bytes.substr(50)));
  expect_samples(load_volume(path("c.nrrd")).channel(0), values);
}

TEST_F(Formats, NrrdDetachedHeaderBigEndian) {
  const auto values = ramp16(5 * 4 * 3);
  write_bytes(path("d.raw"), as_bytes(values, !big_host));
  write_bytes(path("d.nhdr"),
              "NRRD0004\ntype: unsigned short\ndimension: 3\nsizes: 5 4 3\n"
              "spacings: 1 2 3\nendian: big\nencoding: raw\ndata file: d.raw\n");
  const Volume v = load_volume(path("d.nhdr"));
  expect_samples(v.channel(0), values);
  EXPECT_EQ(v.spacing(), (Spacing{1, 2, 3}));
  EXPECT_EQ(probe_volume(path("d.nhdr")).name, "d.nhdr");
}

TEST_F(Formats, NrrdDetachedGzipWithByteSkip) {
  // byte skip applies to the decompressed stream's start in the file: here 0, gzip after.
  const auto values = ramp16(3 * 3 * 3);
  write_bytes(path("e.raw.gz"), test::gzip(as_bytes(values, big_host)));
  write_bytes(path("e.nhdr"),
              "NRRD0005\ntype: uint16\ndimension: 3\nsizes: 3 3 3\n"
              "endian: little\nencoding: gzip\ndatafile: e.raw.gz\n");
  expect_samples(load_volume(path("e.nhdr")).channel(0), values);

  write_bytes(path("f.raw"), std::string(16, 'x') + as_bytes(values, big_host));
  write_bytes(path("f.nhdr"),
              "NRRD0004\ntype: uint16\ndimension: 3\nsizes: 3 3 3\n"
              "endian: little\nencoding: raw\nbyte skip: 16\ndata file: f.raw\n");
  expect_samples(load_volume(path("f.nhdr")).channel(0), values);

  write_bytes(path("g.raw"), std::string(9, 'y') + as_bytes(values, big_host));
  write_bytes(path("g.nhdr"),
              "NRRD0004\ntype: uint16\ndimension: 3\nsizes: 3 3 3\n"
              "endian: little\nencoding: raw\nbyte skip: -1\ndata file: g.raw\n");
  expect_samples(load_volume(path("g.nhdr")).channel(0), values);
}

TEST_F(Formats, NrrdFourDimensionalChannelsAreDeinterleaved) {
  const std::int64_t c = 3, nx = 4, ny = 5, nz = 6;
  std::vector<float> values(static_cast<std::size_t>(c * nx * ny * nz));
  for (std::size_t i = 0; i < values.size(); ++i) values[i] = static_cast<float>(i) * 0.5f - 7.f;
  write_bytes(path("c.nrrd"),
              nrrd_header("float", "3 4 5 6",
                          "spacings: nan 0.1 0.2 0.3\nendian: little\nencoding: raw", 4) +
                  as_bytes(values, big_host));
  const Volume v = load_volume(path("c.nrrd"));
  ASSERT_EQ(v.channel_count(), 3);
  EXPECT_EQ(v.type(), SampleType::float32);
  EXPECT_EQ(v.dims(), (Dims{4, 5, 6}));
  EXPECT_EQ(v.spacing(), (Spacing{0.1, 0.2, 0.3}));
  for (std::int64_t ch = 0; ch < c; ++ch)
    for (std::int64_t k = 0; k < nz; ++k)
      for (std::int64_t j = 0; j < ny; ++j)
        for (std::int64_t i = 0; i < nx; ++i)
          ASSERT_EQ(v.channel(static_cast<int>(ch)).at(i, j, k),
                    values[static_cast<std::size_t>(((k * ny + j) * nx + i) * c + ch)]);
}

// A trailing time axis: 4-D x y z t (kinds "... time", raw) and 5-D c x y z t (gzip). Every
// time point loads its own samples; the channel axis is still deinterleaved; one past the last
// is refused on volume.time. Without the time kind a 4-D file stays channels-first.
TEST_F(Formats, NrrdTimeAxesLoadTheChosenTimePoint) {
  const std::int64_t nx = 4, ny = 3, nz = 2, nt = 3;
  const auto values = ramp16(static_cast<std::size_t>(nx * ny * nz * nt));
  write_bytes(path("t.nrrd"),
              nrrd_header("uint16", "4 3 2 3",
                          "kinds: domain domain domain time\nspacings: 0.5 0.5 1 nan\n"
                          "endian: little\nencoding: raw",
                          4) +
                  as_bytes(values, big_host));
  EXPECT_EQ(probe_volume(path("t.nrrd")).times, nt);
  EXPECT_EQ(probe_volume(path("t.nrrd")).channels, 1);
  for (int t = 0; t < nt; ++t) {
    LoadOptions o;
    o.time = t;
    const Volume v = load_volume(path("t.nrrd"), o);
    EXPECT_EQ(v.dims(), (Dims{nx, ny, nz}));
    EXPECT_EQ(v.spacing(), (Spacing{0.5, 0.5, 1}));
    const auto block = static_cast<std::ptrdiff_t>(nx * ny * nz);
    expect_samples(v.channel(0), std::vector<std::uint16_t>(values.begin() + t * block,
                                                            values.begin() + (t + 1) * block));
  }
  LoadOptions past;
  past.time = nt;
  try {
    load_volume(path("t.nrrd"), past);
    ADD_FAILURE() << "time point 3 of 3 loaded";
  } catch (const UserError& e) {
    EXPECT_EQ(e.field(), "volume.time");
  }

  const std::int64_t c = 2;
  const auto five = ramp16(static_cast<std::size_t>(c * nx * ny * nz * nt));
  write_bytes(path("f.nrrd"),
              nrrd_header("uint16", "2 4 3 2 3", "endian: little\nencoding: gzip", 5) +
                  test::gzip(as_bytes(five, big_host)));
  EXPECT_EQ(probe_volume(path("f.nrrd")).times, nt);
  LoadOptions o;
  o.time = 2;
  const Volume v = load_volume(path("f.nrrd"), o);
  ASSERT_EQ(v.channel_count(), 2);
  for (std::int64_t ch = 0; ch < c; ++ch)
    for (std::int64_t k = 0; k < nz; ++k)
      EXPECT_EQ(v.channel(static_cast<int>(ch)).at(1, 2, k),
                five[static_cast<std::size_t>((((2 * nz + k) * ny + 2) * nx + 1) * c + ch)])
          << ch << " " << k;

  write_bytes(path("c.nrrd"), nrrd_header("uint16", "3 4 3 2", "endian: little\nencoding: raw", 4) +
                                  as_bytes(ramp16(3 * 4 * 3 * 2), big_host));
  EXPECT_EQ(probe_volume(path("c.nrrd")).channels, 3);
  EXPECT_EQ(probe_volume(path("c.nrrd")).times, 1);
}

TEST_F(Formats, NrrdTypeAliases) {
  const std::vector<std::pair<std::string, SampleType>> aliases = {
      {"uchar", SampleType::uint8},           {"unsigned char", SampleType::uint8},
      {"uint8", SampleType::uint8},           {"ushort", SampleType::uint16},
      {"unsigned short", SampleType::uint16}, {"uint16", SampleType::uint16},
      {"short", SampleType::uint16},          {"int16", SampleType::uint16},
      {"signed short", SampleType::uint16},   {"float", SampleType::float32}};
  for (const auto& [name, type] : aliases) {
    const std::size_t width = sample_size(type);
    // Sample i holds i (as the type's bits), small and non-negative so signed ones stay unsigned.
    std::string data(2 * 2 * 2 * width, '\0');
    for (std::size_t i = 0; i < 8; ++i) {
      if (type == SampleType::float32) {
        const float f = static_cast<float>(i);
        std::memcpy(&data[i * 4], &f, 4);
      } else {
        const auto w = static_cast<std::uint16_t>(i);
        std::memcpy(&data[i * width], &w, width);  // little-endian host: the low bytes first
      }
    }
    write_bytes(path("t.nrrd"), nrrd_header(name, "2 2 2", "endian: little\nencoding: raw") + data);
    const Volume v = load_volume(path("t.nrrd"));
    EXPECT_EQ(v.type(), type) << name;
    EXPECT_EQ(v.channel(0).at(1, 1, 1), 7.0) << name;
    EXPECT_EQ(v.channel(0).range[1], 7.0) << name;
  }
}

TEST_F(Formats, SignedNrrdWithNegativesBecomesExactFloat) {
  const std::vector<std::int16_t> values = {-32768, -1, 0, 1, 2000, 32767, -300, 5};
  write_bytes(path("s.nrrd"), nrrd_header("short", "2 2 2", "endian: little\nencoding: raw") +
                                  as_bytes(values, big_host));
  const Volume v = load_volume(path("s.nrrd"));
  EXPECT_EQ(v.type(), SampleType::float32);
  const auto f = v.channel(0).samples<float>();
  for (std::size_t i = 0; i < values.size(); ++i) EXPECT_EQ(f[i], values[i]);
  EXPECT_EQ(v.channel(0).range[0], -32768);
  EXPECT_EQ(v.channel(0).range[1], 32767);

  const std::vector<std::int8_t> bytes = {-128, 127, 0, 3, 4, 5, 6, 7};
  write_bytes(path("b.nrrd"), nrrd_header("int8", "2 2 2", "encoding: raw") + as_bytes(bytes));
  const Volume b = load_volume(path("b.nrrd"));
  EXPECT_EQ(b.type(), SampleType::float32);
  EXPECT_EQ(b.channel(0).range[0], -128);
  EXPECT_EQ(b.channel(0).at(1, 0, 0), 127);
}

TEST_F(Formats, NrrdSpaceDirectionsAndUnits) {
  write_bytes(path("s.nrrd"), nrrd_header("uchar", "2 2 2",
                                          "space: right-anterior-superior\n"
                                          "space directions: (0.5,0,0) (0,-0.25,0) (0,0,2)\n"
                                          "space units: \"um\" \"um\" \"um\"\nencoding: raw") +
                                  std::string(8, '\x01'));
  const VolumeInfo info = probe_volume(path("s.nrrd"));
  EXPECT_EQ(info.spacing, (Spacing{0.5, 0.25, 2}));
  EXPECT_EQ(info.unit, "µm");
  EXPECT_TRUE(info.notes.empty()) << info.notes.front();
}

TEST_F(Formats, ProbeReadsNoSamples) {
  // The header promises 1 MB the file does not have: probing must not notice, loading must.
  write_bytes(path("p.nrrd"), nrrd_header("ushort", "1000 500 1", "endian: little\nencoding: raw"));
  const VolumeInfo info = probe_volume(path("p.nrrd"));
  EXPECT_EQ(info.dims, (Dims{1000, 500, 1}));
  EXPECT_EQ(info.bytes(), 1000u * 500u * 2u);
  EXPECT_NE(test::caught([&] { load_volume(path("p.nrrd")); }).message.find("truncated"),
            std::string::npos);
}

class RawByteOrder : public test::TempDir, public ::testing::WithParamInterface<bool> {};

TEST_P(RawByteOrder, TwoChannelsOfFloatAndUint16) {
  const bool big = GetParam();
  const std::vector<float> f = {1.5f, -2.25f, 3e6f, 0.f,  7.f,  8.f,
                                9.f,  10.f,   11.f, 12.f, 13.f, 14.f};
  write_bytes(path("f.raw"), std::string(32, 'h') + as_bytes(f, big != big_host));
  RawSpec spec{{3, 2, 1}, SampleType::float32, {0.1, 0.2, 0.3}, big, 2, 32};
  const Volume v = load_raw(path("f.raw"), spec);
  ASSERT_EQ(v.channel_count(), 2);
  EXPECT_EQ(v.spacing(), (Spacing{0.1, 0.2, 0.3}));
  for (int c = 0; c < 2; ++c)
    for (int i = 0; i < 6; ++i)
      EXPECT_EQ(v.channel(c).samples<float>()[static_cast<std::size_t>(i)],
                f[static_cast<std::size_t>(c * 6 + i)]);

  const auto u = ramp16(4 * 3 * 2);
  write_bytes(path("u.raw"), as_bytes(u, big != big_host));
  expect_samples(
      load_raw(path("u.raw"), {{4, 3, 2}, SampleType::uint16, {1, 1, 1}, big, 1, 0}).channel(0), u);
}

INSTANTIATE_TEST_SUITE_P(Endian, RawByteOrder, ::testing::Values(false, true),
                         [](const auto& p) { return p.param ? "big" : "little"; });

// One TIFF configuration per case: type, byte order, strips or tiles, compression.
struct TiffCase {
  std::string name;
  test::TiffSpec spec;
  SampleType type;
};

class TiffVariants : public test::TempDir, public ::testing::WithParamInterface<TiffCase> {};

TEST_P(TiffVariants, SamplesRoundTrip) {
  const TiffCase& c = GetParam();
  test::write_tiff(path("v.tif"), c.spec);
  const Volume v = load_volume(path("v.tif"));
  const auto& s = c.spec;
  ASSERT_EQ(v.dims(), (Dims{s.width, s.height, s.pages}));
  EXPECT_EQ(v.type(), c.type);
  EXPECT_EQ(v.channel_count(), 1);
  for (std::uint32_t p = 0; p < s.pages; ++p)
    for (std::uint32_t y = 0; y < s.height; ++y)
      for (std::uint32_t x = 0; x < s.width; ++x)
        ASSERT_EQ(v.channel(0).at(x, y, p), s.value(p, x, y))
            << "page " << p << " x " << x << " y " << y;
}

test::TiffSpec tiff(std::uint16_t bits, std::uint16_t format, bool big, std::uint32_t tile = 0,
                    std::uint16_t compression = COMPRESSION_NONE) {
  test::TiffSpec s;
  s.width = 37;  // not a multiple of the tile size: edge tiles are partly padding
  s.height = 29;
  s.pages = 3;
  s.rows_per_strip = 4;  // 29 rows: a short last strip
  s.bits = bits;
  s.format = format;
  s.big_endian = big;
  s.tile = tile;
  s.compression = compression;
  if (bits == 8)
    s.value = [](std::uint32_t p, std::uint32_t x, std::uint32_t y) {
      return (p * 50 + x + y) % 256;
    };
  if (format == SAMPLEFORMAT_IEEEFP)
    s.value = [](std::uint32_t p, std::uint32_t x, std::uint32_t y) {
      return p - x * 0.25 + y * 1e3;
    };
  return s;
}

test::TiffSpec bigtiff(test::TiffSpec s) {
  s.big_tiff = true;
  return s;
}

INSTANTIATE_TEST_SUITE_P(
    Tiff, TiffVariants,
    ::testing::Values(
        TiffCase{"u8_little", tiff(8, SAMPLEFORMAT_UINT, false), SampleType::uint8},
        TiffCase{"u8_big", tiff(8, SAMPLEFORMAT_UINT, true), SampleType::uint8},
        TiffCase{"u16_little", tiff(16, SAMPLEFORMAT_UINT, false), SampleType::uint16},
        TiffCase{"u16_big", tiff(16, SAMPLEFORMAT_UINT, true), SampleType::uint16},
        TiffCase{"f32_little", tiff(32, SAMPLEFORMAT_IEEEFP, false), SampleType::float32},
        TiffCase{"f32_big", tiff(32, SAMPLEFORMAT_IEEEFP, true), SampleType::float32},
        TiffCase{"u16_big_tiled", tiff(16, SAMPLEFORMAT_UINT, true, 16), SampleType::uint16},
        TiffCase{"f32_tiled", tiff(32, SAMPLEFORMAT_IEEEFP, false, 16), SampleType::float32},
        TiffCase{"u16_lzw", tiff(16, SAMPLEFORMAT_UINT, true, 0, COMPRESSION_LZW),
                 SampleType::uint16},
        TiffCase{"u8_deflate_tiled",
                 tiff(8, SAMPLEFORMAT_UINT, false, 16, COMPRESSION_ADOBE_DEFLATE),
                 SampleType::uint8},
        TiffCase{"i16_nonnegative", tiff(16, SAMPLEFORMAT_INT, false), SampleType::uint16},
        TiffCase{"u16_bigtiff", bigtiff(tiff(16, SAMPLEFORMAT_UINT, true)), SampleType::uint16}),
    [](const auto& p) { return p.param.name; });

TEST_F(Formats, ImageJHyperstackInterleavesChannelsFastest) {
  test::TiffSpec s;
  s.pages = 12;  // 3 channels x 4 slices, c fastest
  s.description =
      "ImageJ=1.54f\nimages=12\nchannels=3\nslices=4\nhyperstack=true\nmode=composite\n"
      "unit=micron\nspacing=0.75\nloop=false\n";
  s.resolution = 5;  // pixels per micron
  test::write_tiff(path("h.tif"), s);
  const Volume v = load_volume(path("h.tif"));
  ASSERT_EQ(v.channel_count(), 3);
  EXPECT_EQ(v.dims(), (Dims{8, 6, 4}));
  EXPECT_NEAR(v.spacing()[0], 0.2, 1e-7);  // the rational 5/1 through libtiff's float
  EXPECT_NEAR(v.spacing()[1], 0.2, 1e-7);
  EXPECT_EQ(v.spacing()[2], 0.75);
  EXPECT_EQ(v.unit, "µm");
  EXPECT_EQ(probe_volume(path("h.tif")).format, "imagej-tiff");
  for (int c = 0; c < 3; ++c)
    for (std::uint32_t z = 0; z < 4; ++z)
      EXPECT_EQ(v.channel(c).at(3, 2, z), s.value(z * 3 + static_cast<std::uint32_t>(c), 3, 2));
}

TEST_F(Formats, ImageJContiguousStackInOneDirectory) {
  // ImageJ saves stacks over 4 GB with one directory and all planes back to back after it.
  std::string planes;
  for (int i = 0; i < 2 * 3 * 16 * 16; ++i) planes += static_cast<char>((i * 5) % 251);
  const std::string header =
      test::tiny_tiff(16, 16, 256, "ImageJ=1.54f\nimages=6\nchannels=2\nslices=3\nspacing=2.5\n");
  write_bytes(path("c.tif"), header + planes);
  const Volume v = load_volume(path("c.tif"));
  ASSERT_EQ(v.channel_count(), 2);
  EXPECT_EQ(v.dims(), (Dims{16, 16, 3}));
  EXPECT_EQ(v.spacing()[2], 2.5);
  for (int c = 0; c < 2; ++c)
    for (int z = 0; z < 3; ++z)
      EXPECT_EQ(v.channel(c).at(7, 9, z),
                static_cast<unsigned char>(
                    planes[static_cast<std::size_t>((z * 2 + c) * 256 + 9 * 16 + 7)]));
  // One plane short: refused (before allocating, as the size is known from the header).
  write_bytes(path("d.tif"), header + planes.substr(0, 5 * 256));
  EXPECT_NE(test::caught([&] { probe_volume(path("d.tif")); }).message.find("truncated"),
            std::string::npos);
}

// ImageJ frames are time points: probed as `times`, the first loaded by default, any other by
// LoadOptions::time, one past the last refused on volume.time.
TEST_F(Formats, ImageJFramesLoadTheChosenTimePoint) {
  test::TiffSpec s;
  s.pages = 12;  // 2 channels x 3 slices x 2 frames, ImageJ's order: channel fastest, time slowest
  s.description = "ImageJ=1.54f\nimages=12\nchannels=2\nslices=3\nframes=2\nhyperstack=true\n";
  test::write_tiff(path("t.tif"), s);
  EXPECT_EQ(probe_volume(path("t.tif")).times, 2);
  const Volume first = load_volume(path("t.tif"));
  ASSERT_EQ(first.channel_count(), 2);
  EXPECT_EQ(first.dims()[2], 3);
  EXPECT_EQ(first.channel(1).at(0, 0, 2), s.value(2 * 2 + 1, 0, 0));
  EXPECT_NE(first.notes.back().find("time points"), std::string::npos);
  LoadOptions o;
  o.time = 1;
  const Volume second = load_volume(path("t.tif"), o);
  ASSERT_EQ(second.channel_count(), 2);
  for (int c = 0; c < 2; ++c)
    for (int z = 0; z < 3; ++z)
      EXPECT_EQ(second.channel(c).at(3, 1, z), s.value(6 + z * 2 + c, 3, 1)) << c << " " << z;
  o.time = 2;
  try {
    load_volume(path("t.tif"), o);
    ADD_FAILURE() << "time point 2 of 2 loaded";
  } catch (const UserError& e) {
    EXPECT_EQ(e.field(), "volume.time");
    EXPECT_NE(std::string(e.what()).find("0 to 1"), std::string::npos) << e.what();
  }
}

// ImageJ's one-page layout of big stacks (every plane back to back after the first page's
// header): a later time point is read from its own offset.
TEST_F(Formats, ImageJContiguousFramesLoadTheChosenTimePoint) {
  std::string planes;
  for (int i = 0; i < 12 * 16 * 16; ++i) planes += static_cast<char>((i * 7 + i / 256) % 251);
  write_bytes(path("c.tif"), test::tiny_tiff(16, 16, 256,
                                             "ImageJ=1.54f\nimages=12\nchannels=2\nslices=3\n"
                                             "frames=2\nhyperstack=true\n") +
                                 planes);
  EXPECT_EQ(probe_volume(path("c.tif")).times, 2);
  for (int t = 0; t < 2; ++t) {
    LoadOptions o;
    o.time = t;
    const Volume v = load_volume(path("c.tif"), o);
    ASSERT_EQ(v.channel_count(), 2);
    for (int c = 0; c < 2; ++c)
      for (int z = 0; z < 3; ++z)
        EXPECT_EQ(v.channel(c).at(7, 9, z),
                  static_cast<unsigned char>(
                      planes[static_cast<std::size_t>(((t * 3 + z) * 2 + c) * 256 + 9 * 16 + 7)]))
            << t << " " << c << " " << z;
  }
}

TEST_F(Formats, TiffResolutionUnits) {
  // 10000 pixels per cm and 25400 per inch are both 1 µm pixels; "none" keeps the bare number.
  struct Case {
    std::uint16_t unit;
    float resolution;
    double spacing;
    const char* name;
  };
  for (const Case& c :
       {Case{RESUNIT_CENTIMETER, 10000.f, 1.0, "µm"}, Case{RESUNIT_INCH, 25400.f, 1.0, "µm"},
        Case{RESUNIT_NONE, 4.f, 0.25, ""}}) {
    test::TiffSpec s;
    s.resolution = c.resolution;
    s.resolution_unit = c.unit;
    test::write_tiff(path("r.tif"), s);
    const VolumeInfo info = probe_volume(path("r.tif"));
    EXPECT_NEAR(info.spacing[0], c.spacing, 1e-6 * c.spacing) << c.unit;
    EXPECT_EQ(info.spacing[2], info.spacing[0]) << "z defaults to x";
    EXPECT_EQ(info.unit, c.name);
  }
}

// An OME-TIFF with two channels and three slices in the given plane order.
struct OmeCase {
  std::string order;
  std::string pixels_extra;  // more attributes of <Pixels>
  Spacing spacing;
  std::string unit;
};

class OmeTiff : public test::TempDir, public ::testing::WithParamInterface<OmeCase> {};

TEST_P(OmeTiff, PlanesFollowDimensionOrder) {
  const OmeCase& c = GetParam();
  test::TiffSpec s;
  s.pages = 6;
  s.description =
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      "<OME xmlns=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\">"
      "<Image ID=\"Image:0\" Name=\"test\"><Pixels ID=\"Pixels:0\" DimensionOrder=\"" +
      c.order + "\" Type=\"uint16\" SizeX=\"8\" SizeY=\"6\" SizeZ=\"3\" SizeC=\"2\" " +
      "SizeT=\"1\" " + c.pixels_extra + ">" +
      "<Channel ID=\"Channel:0:0\" SamplesPerPixel=\"1\"/><TiffData/></Pixels></Image></OME>";
  test::write_tiff(path("o.ome.tif"), s);
  const Volume v = load_volume(path("o.ome.tif"));
  ASSERT_EQ(v.channel_count(), 2);
  EXPECT_EQ(v.dims(), (Dims{8, 6, 3}));
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(v.spacing()[a], c.spacing[a], 1e-12);
  EXPECT_EQ(v.unit, c.unit);
  EXPECT_EQ(probe_volume(path("o.ome.tif")).format, "ome-tiff");
  const bool z_fastest = c.order == "XYZCT";
  for (std::uint32_t ch = 0; ch < 2; ++ch)
    for (std::uint32_t z = 0; z < 3; ++z) {
      const std::uint32_t page = z_fastest ? ch * 3 + z : z * 2 + ch;
      EXPECT_EQ(v.channel(static_cast<int>(ch)).at(5, 4, z), s.value(page, 5, 4)) << c.order;
    }
}

// An OME-TIFF time series (SizeT 2, each time point 2 channels of 3 slices, XYCZT): every time
// point loads, each from its own planes, and the probe counts them.
TEST_F(Formats, OmeTimeSeriesLoadsTheTimePointAskedFor) {
  test::TiffSpec s;
  s.pages = 12;
  s.description =
      "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
      "<OME xmlns=\"http://www.openmicroscopy.org/Schemas/OME/2016-06\">"
      "<Image ID=\"Image:0\" Name=\"t\"><Pixels ID=\"Pixels:0\" DimensionOrder=\"XYCZT\" "
      "Type=\"uint16\" SizeX=\"8\" SizeY=\"6\" SizeZ=\"3\" SizeC=\"2\" SizeT=\"2\">"
      "<Channel ID=\"Channel:0:0\" SamplesPerPixel=\"1\"/><TiffData/></Pixels></Image></OME>";
  test::write_tiff(path("t.ome.tif"), s);
  EXPECT_EQ(probe_volume(path("t.ome.tif")).times, 2);
  for (int t = 0; t < 2; ++t) {
    LoadOptions o;
    o.time = t;
    const Volume v = load_volume(path("t.ome.tif"), o);
    ASSERT_EQ(v.channel_count(), 2);
    EXPECT_EQ(v.dims(), (Dims{8, 6, 3}));
    for (std::uint32_t ch = 0; ch < 2; ++ch)
      for (std::uint32_t z = 0; z < 3; ++z) {
        const std::uint32_t page = static_cast<std::uint32_t>(t) * 6 + z * 2 + ch;
        EXPECT_EQ(v.channel(static_cast<int>(ch)).at(5, 4, z), s.value(page, 5, 4)) << t;
      }
  }
  LoadOptions past;
  past.time = 2;
  EXPECT_THROW(load_volume(path("t.ome.tif"), past), UserError);
}

INSTANTIATE_TEST_SUITE_P(
    Orders, OmeTiff,
    ::testing::Values(
        OmeCase{"XYZCT",
                "PhysicalSizeX=\"0.1\" PhysicalSizeY=\"0.1\" PhysicalSizeZ=\"0.3\"",
                {0.1, 0.1, 0.3},
                "µm"},
        // Z in nanometres is brought into x's unit.
        OmeCase{"XYCZT",
                "PhysicalSizeX=\"0.065\" PhysicalSizeXUnit=\"&#181;m\" PhysicalSizeY=\"0.065\" "
                "PhysicalSizeZ=\"250\" PhysicalSizeZUnit=\"nm\"",
                {0.065, 0.065, 0.25},
                "µm"}),
    [](const auto& p) { return p.param.order; });

}  // namespace
