// ivie-convert's library: TIFF (multi-page, ImageJ hyperstacks, OME-TIFF), NRRD (raw and gzip)
// and raw files converted to OME-Zarr v0.5 and read back at every level by IVIE's reader and by
// zarrita (npm): level 0 is the input voxel for voxel, each coarser level the mean of the finer
// one computed here by brute force; the level plan; failures that leave no store behind; peak
// memory far below the input. Depends on: renderer/volume (convert.h, load.h), renderer/zarr,
// tests/zarr/stores.h, server/memory/memory.h (its sanitizer flag), GoogleTest; Node.js with
// zarrita where installed.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <cmath>
#include <functional>
#include <nlohmann/json.hpp>

#include "renderer/core/errors.h"
#include "renderer/volume/convert.h"
#include "renderer/volume/load.h"
#include "renderer/zarr/writer.h"
#include "renderer/zarr/zarr.h"
#include "server/memory/memory.h"  // kSanitizerMalloc only (a constant: nothing linked)
#include "tests/zarr/stores.h"

namespace ivie {
namespace {

namespace fs = std::filesystem;
using zarr::DType;
using zarr::Index3;

// ---------------------------------------------------------------------------------------------
// The level plan, with the numbers worked out by hand.

zarr::PyramidSpec spec_of(Index3 dims, std::array<double, 3> spacing, DType type = DType::uint16,
                          std::int64_t top = 256) {
  zarr::PyramidSpec s;
  s.dims = dims;
  s.spacing = spacing;
  s.type = type;
  s.top = top;
  return s;
}

TEST(ZarrPlan, DefaultChunksAreAboutOneMebibyte) {
  EXPECT_EQ(zarr::default_chunk(DType::uint8), (Index3{128, 128, 64}));  // 1 MiB
  EXPECT_EQ(zarr::default_chunk(DType::uint16), (Index3{64, 64, 64}));   // 512 KiB
  EXPECT_EQ(zarr::default_chunk(DType::int16), (Index3{64, 64, 64}));    // 512 KiB
  EXPECT_EQ(zarr::default_chunk(DType::float32), (Index3{64, 64, 64}));  // 1 MiB
}

TEST(ZarrPlan, WidePlanesGetThinnerChunksWithinTheSlabBudget) {
  // 4 channels of 4096 x 4096 uint16: 128 MiB a plane, 8 GiB for 64 planes; 16 planes make the
  // 2 GiB budget, and x and y double once each for the two halvings (512 KiB chunks still).
  auto s = spec_of({4096, 4096, 100}, {1, 1, 1});
  s.channels = 4;
  EXPECT_EQ(zarr::plan_pyramid(s)[0].chunk, (Index3{128, 128, 16}));
  s.channels = 1;  // 8 GiB / 4: within it
  EXPECT_EQ(zarr::plan_pyramid(s)[0].chunk, (Index3{64, 64, 64}));
  // A chunk given is kept as given.
  s.channels = 4;
  s.chunk = {32, 32, 32};
  EXPECT_EQ(zarr::plan_pyramid(s)[0].chunk, (Index3{32, 32, 32}));
}

TEST(ZarrPlan, IsotropicHalvesEveryAxisUntilTheLargestIsAtMost256) {
  const auto levels = zarr::plan_pyramid(spec_of({1000, 600, 40}, {1, 1, 1}));
  ASSERT_EQ(levels.size(), 3u);
  EXPECT_EQ(levels[0].dims, (Index3{1000, 600, 40}));
  EXPECT_EQ(levels[1].dims, (Index3{500, 300, 20}));
  EXPECT_EQ(levels[2].dims, (Index3{250, 150, 10}));  // 250 <= 256: the top
  EXPECT_EQ(levels[2].spacing, (std::array<double, 3>{4, 4, 4}));
  // The centre of a pair is half a finer voxel on: 0.5, then 0.5 + 1.
  EXPECT_EQ(levels[2].origin, (std::array<double, 3>{1.5, 1.5, 1.5}));
  EXPECT_EQ(levels[0].chunk, (Index3{64, 64, 40}));  // clamped to the level's 40 planes
  EXPECT_EQ(levels[2].chunk, (Index3{64, 64, 10}));
  EXPECT_EQ(levels[1].path, "1");
  // Already small: one level.
  EXPECT_EQ(zarr::plan_pyramid(spec_of({256, 200, 10}, {1, 1, 1})).size(), 1u);
  // Odd sizes round up.
  EXPECT_EQ(zarr::plan_pyramid(spec_of({257, 3, 1}, {1, 1, 1}))[1].dims, (Index3{129, 2, 1}));
}

TEST(ZarrPlan, AnisotropicHalvesTheFineAxesUntilTheyCatchUp) {
  // 0.1 x 0.1 x 0.5: x and y halve alone while z's 0.5 exceeds 1.5 times their spacing
  // (0.15, 0.3), together with z from 0.4 (0.5 <= 0.6).
  const auto levels = zarr::plan_pyramid(spec_of({2048, 2048, 100}, {0.1, 0.1, 0.5}));
  ASSERT_EQ(levels.size(), 4u);
  EXPECT_EQ(levels[1].dims, (Index3{1024, 1024, 100}));
  EXPECT_EQ(levels[2].dims, (Index3{512, 512, 100}));
  EXPECT_EQ(levels[3].dims, (Index3{256, 256, 50}));
  const std::array<std::array<double, 3>, 4> spacing = {
      {{0.1, 0.1, 0.5}, {0.2, 0.2, 0.5}, {0.4, 0.4, 0.5}, {0.8, 0.8, 1.0}}};
  const std::array<std::array<double, 3>, 4> origin = {
      {{0, 0, 0}, {0.05, 0.05, 0}, {0.15, 0.15, 0}, {0.35, 0.35, 0.25}}};
  for (std::size_t k = 0; k < 4; ++k)
    for (std::size_t a = 0; a < 3; ++a) {
      EXPECT_DOUBLE_EQ(levels[k].spacing[a], spacing[k][a]) << "level " << k << " axis " << a;
      EXPECT_DOUBLE_EQ(levels[k].origin[a], origin[k][a]) << "level " << k << " axis " << a;
    }
  // 1.5 times exactly (0.2 vs 0.3) counts as fine enough: all three halve.
  EXPECT_EQ(zarr::plan_pyramid(spec_of({600, 600, 600}, {0.2, 0.2, 0.3}))[1].dims,
            (Index3{300, 300, 300}));
}

TEST(ZarrPlan, AxesOfOneVoxelNeverHalveAndTheRestStillDo) {
  // A 2-D image: z stays 1.
  const auto flat = zarr::plan_pyramid(spec_of({1000, 1000, 1}, {1, 1, 1}));
  ASSERT_EQ(flat.size(), 3u);
  EXPECT_EQ(flat[2].dims, (Index3{250, 250, 1}));
  EXPECT_EQ(flat[2].spacing[2], 1);
  // Fine x and y run out of voxels before the coarse z is small: z halves once they are 1.
  const auto thin = zarr::plan_pyramid(spec_of({3, 3, 2000}, {0.1, 0.1, 1}));
  ASSERT_EQ(thin.size(), 6u);
  EXPECT_EQ(thin[1].dims, (Index3{2, 2, 2000}));
  EXPECT_EQ(thin[2].dims, (Index3{1, 1, 2000}));
  EXPECT_EQ(thin[3].dims, (Index3{1, 1, 1000}));
  EXPECT_EQ(thin[5].dims, (Index3{1, 1, 250}));
}

// ---------------------------------------------------------------------------------------------
// Inputs: every sample a function of (t, c, x, y, z), written as TIFF, NRRD or raw.

struct Input {
  Index3 dims{1, 1, 1};
  int channels = 1, times = 1;
  DType type = DType::uint16;
  std::array<double, 3> spacing{1, 1, 1};
  std::function<double(int t, int c, std::int64_t x, std::int64_t y, std::int64_t z)> value;
};

// A voxel grid of doubles (one channel, one time point).
struct Grid {
  Index3 dims{0, 0, 0};
  std::vector<double> v;
  double at(std::int64_t x, std::int64_t y, std::int64_t z) const {
    return v[static_cast<std::size_t>((z * dims[1] + y) * dims[0] + x)];
  }
};

// The input's samples as the file holds them (float32 rounded to float).
Grid level0(const Input& in, int t, int c) {
  Grid g{in.dims, {}};
  for (std::int64_t z = 0; z < in.dims[2]; ++z)
    for (std::int64_t y = 0; y < in.dims[1]; ++y)
      for (std::int64_t x = 0; x < in.dims[0]; ++x) {
        const double v = in.value(t, c, x, y, z);
        g.v.push_back(in.type == DType::float32 ? static_cast<double>(static_cast<float>(v)) : v);
      }
  return g;
}

// The brute-force mean of each block of up to 2 voxels along each halved axis (fewer at an odd
// edge); integers rounded half away from zero, as the writer documents.
Grid mean_level(const Grid& fine, std::array<bool, 3> halve, DType type) {
  Grid g;
  for (std::size_t a = 0; a < 3; ++a) g.dims[a] = halve[a] ? (fine.dims[a] + 1) / 2 : fine.dims[a];
  for (std::int64_t z = 0; z < g.dims[2]; ++z)
    for (std::int64_t y = 0; y < g.dims[1]; ++y)
      for (std::int64_t x = 0; x < g.dims[0]; ++x) {
        double sum = 0;
        int n = 0;
        const Index3 at{x, y, z};
        Index3 lo{}, hi{};
        for (std::size_t a = 0; a < 3; ++a) {
          lo[a] = halve[a] ? 2 * at[a] : at[a];
          hi[a] = std::min(fine.dims[a], halve[a] ? 2 * at[a] + 2 : at[a] + 1);
        }
        for (std::int64_t k = lo[2]; k < hi[2]; ++k)
          for (std::int64_t j = lo[1]; j < hi[1]; ++j)
            for (std::int64_t i = lo[0]; i < hi[0]; ++i) {
              sum += fine.at(i, j, k);
              ++n;
            }
        const double mean = sum / n;
        g.v.push_back(type == DType::float32 ? static_cast<double>(static_cast<float>(mean))
                                             : std::round(mean));
      }
  return g;
}

// The samples of a grid as the type's bytes (the machine's order, as read_region gives them).
std::string bytes_of(const Grid& g, DType type) {
  std::string out;
  auto put = [&](auto sample) {
    for (double v : g.v) {
      const auto x = static_cast<decltype(sample)>(v);
      out.append(reinterpret_cast<const char*>(&x), sizeof x);
    }
  };
  if (type == DType::uint8) put(std::uint8_t{});
  if (type == DType::int8) put(std::int8_t{});
  if (type == DType::uint16) put(std::uint16_t{});
  if (type == DType::int16) put(std::int16_t{});
  if (type == DType::float32) put(float{});
  return out;
}

// Raw bytes: channel blocks, each x fastest (RawSpec's layout).
std::string raw_bytes(const Input& in) {
  std::string out;
  for (int t = 0; t < in.times; ++t)
    for (int c = 0; c < in.channels; ++c) out += bytes_of(level0(in, t, c), in.type);
  return out;
}

// A NRRD: sizes [C] X Y Z [T] (channels interleaved, time slowest), little-endian, raw or gzip.
void write_nrrd(const std::string& path, const Input& in, bool gzip) {
  std::string data;
  for (int t = 0; t < in.times; ++t) {
    std::vector<std::string> ch;
    for (int c = 0; c < in.channels; ++c) ch.push_back(bytes_of(level0(in, t, c), in.type));
    const std::size_t w = zarr::dtype_size(in.type);
    for (std::size_t i = 0; i < ch[0].size(); i += w)
      for (const auto& s : ch) data += s.substr(i, w);
  }
  const bool channelled = in.channels > 1, timed = in.times > 1;
  const int dimension = 3 + channelled + timed;
  std::string sizes, spacings, kinds;
  auto axis = [&](std::int64_t size, const std::string& spacing, const char* kind) {
    sizes += " " + std::to_string(size);
    spacings += " " + spacing;
    kinds += std::string(" ") + kind;
  };
  if (channelled) axis(in.channels, "nan", "list");
  for (std::size_t a = 0; a < 3; ++a) axis(in.dims[a], std::to_string(in.spacing[a]), "space");
  if (timed) axis(in.times, "nan", "time");
  const std::string header = std::string("NRRD0004\ntype: ") +
                             (in.type == DType::float32 ? "float" : zarr::to_string(in.type)) +
                             "\ndimension: " + std::to_string(dimension) + "\nsizes:" + sizes +
                             "\nspacings:" + spacings + "\nkinds:" + kinds +
                             "\nspace units: \"microns\" \"microns\" \"microns\"" +
                             "\nendian: little\nencoding: " + (gzip ? "gzip" : "raw") + "\n\n";
  test::write_bytes(path, header + (gzip ? test::gzip(data) : data));
}

// A TIFF of 8- or 16-bit pages; `page_order` maps a page to (t, c, z).
void write_tiff(const std::string& path, const Input& in, const std::string& description,
                const std::function<std::array<std::int64_t, 3>(std::uint32_t)>& page_order,
                bool signed_samples = false) {
  test::TiffSpec s;
  s.width = static_cast<std::uint32_t>(in.dims[0]);
  s.height = static_cast<std::uint32_t>(in.dims[1]);
  s.pages = static_cast<std::uint32_t>(in.dims[2] * in.channels * in.times);
  s.bits = static_cast<std::uint16_t>(8 * zarr::dtype_size(in.type));
  s.format = signed_samples ? SAMPLEFORMAT_INT : SAMPLEFORMAT_UINT;
  s.rows_per_strip = 3;
  s.compression = COMPRESSION_ADOBE_DEFLATE;
  s.description = description;
  s.value = [&](std::uint32_t p, std::uint32_t x, std::uint32_t y) {
    const auto tcz = page_order(p);
    return in.value(static_cast<int>(tcz[0]), static_cast<int>(tcz[1]), x, y, tcz[2]);
  };
  test::write_tiff(path, s);
}

// Which axes the rule halves from a level of these dims and spacing (the rule restated here).
std::array<bool, 3> rule(const Index3& dims, const std::array<double, 3>& spacing) {
  double finest = 1e300;
  for (std::size_t a = 0; a < 3; ++a)
    if (dims[a] > 1) finest = std::min(finest, spacing[a]);
  std::array<bool, 3> h{};
  for (std::size_t a = 0; a < 3; ++a) h[a] = dims[a] > 1 && spacing[a] <= 1.5 * finest * 1.000001;
  return h;
}

class ZarrConvert : public test::ZarrDir {
 protected:
  // Converts `file` to NAME.zarr and checks every level of every channel and time point as read
  // by IVIE's reader against the brute-force pyramid of `in`; writes what zarrita must read.
  zarr::Store convert_and_check(const std::string& file, const std::string& name, const Input& in,
                                ConvertOptions options = {}) {
    const std::string out = path(name + ".zarr");
    const ConvertReport report = convert_to_ome_zarr(file, out, options);
    EXPECT_FALSE(fs::exists(out + ".partial"));
    auto store = zarr::Store::open(out);
    const auto& info = store.info();
    EXPECT_EQ(info.zarr_format, 3);
    EXPECT_EQ(info.ngff_version, "0.5");
    EXPECT_EQ(info.type, in.type);
    EXPECT_EQ(info.channels, in.channels);
    EXPECT_EQ(info.times, in.times);
    EXPECT_EQ(info.levels.size(), report.levels.size());
    const std::size_t w = zarr::dtype_size(in.type);
    for (int t = 0; t < in.times; ++t)
      for (int c = 0; c < in.channels; ++c) {
        Grid want = level0(in, t, c);
        for (std::size_t k = 0; k < info.levels.size(); ++k) {
          SCOPED_TRACE(name + " level " + std::to_string(k) + " t " + std::to_string(t) + " c " +
                       std::to_string(c));
          const auto& l = info.levels[k];
          if (k > 0) {
            const auto& f = info.levels[k - 1];
            const auto h = rule(f.dims, f.spacing);
            want = mean_level(want, h, in.type);
            for (std::size_t a = 0; a < 3; ++a) {
              EXPECT_DOUBLE_EQ(l.spacing[a], f.spacing[a] * (h[a] ? 2 : 1));
              EXPECT_DOUBLE_EQ(l.origin[a], f.origin[a] + (h[a] ? f.spacing[a] / 2 : 0));
            }
          } else {
            for (std::size_t a = 0; a < 3; ++a) EXPECT_DOUBLE_EQ(l.spacing[a], in.spacing[a]);
          }
          EXPECT_EQ(l.dims, want.dims);
          if (l.dims != want.dims) break;
          std::string got(static_cast<std::size_t>(zarr::full_region(l).voxels()) * w, '\0');
          store.read_region(static_cast<int>(k), c, t, zarr::full_region(l),
                            std::span(reinterpret_cast<std::byte*>(got.data()), got.size()));
          const std::string expected = bytes_of(want, in.type);
          EXPECT_TRUE(got == expected) << "the samples differ";
          test::put(path(name + ".expected/" + std::to_string(k) + "_" + std::to_string(t) + "_" +
                         std::to_string(c) + ".raw"),
                    expected);
        }
        // The coarsest level is the first whose largest axis is at most the top.
        const auto& top = info.levels.back().dims;
        EXPECT_LE(std::max({top[0], top[1], top[2]}), options.top);
        if (info.levels.size() > 1) {
          const auto& below = info.levels[info.levels.size() - 2].dims;
          EXPECT_GT(std::max({below[0], below[1], below[2]}), options.top);
        }
      }
    names_.push_back(name);
    return store;
  }

  // zarrita (npm), an independent reader, must read every converted store as IVIE did.
  void TearDown() override {
    const std::string node = IVIE_NODE;
    if (!names_.empty() && !node.empty() && !HasFailure()) {
      std::string cmd =
          node + " " + IVIE_SOURCE_ROOT + "/tests/zarr/zarrita/check.mjs " + path("") + " ";
      for (const auto& n : names_) cmd += n + " ";
      cmd += "> " + path("zarrita.log") + " 2>&1";
      const int rc = std::system(cmd.c_str());
      const int status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
      if (status != 77) {
        EXPECT_EQ(status, 0) << test::slurp(path("zarrita.log"));
      }
    }
    test::ZarrDir::TearDown();
  }

 private:
  std::vector<std::string> names_;
};

// Values that change with every coordinate, wrapped to the type's range.
Input pattern(Index3 dims, DType type, int channels = 1, int times = 1) {
  Input in;
  in.dims = dims;
  in.type = type;
  in.channels = channels;
  in.times = times;
  in.value = [type](int t, int c, std::int64_t x, std::int64_t y, std::int64_t z) {
    const auto n = static_cast<double>((x * 7 + y * 13 + z * 29 + c * 101 + t * 53) % 251);
    switch (type) {
      case DType::uint8:
        return n;
      case DType::int8:
        return n - 125;
      case DType::uint16:
        return n * 250 + static_cast<double>(x % 3);
      case DType::int16:
        return n * 250 - 30000 + static_cast<double>(x % 3);
      case DType::float32:
        return n / 7.0 - 10;
    }
    return n;
  };
  return in;
}

TEST_F(ZarrConvert, MultiPageTiff16And8Bit) {
  // Odd sizes, several chunks and slabs per level (chunk 8), four levels (top 12).
  ConvertOptions o;
  o.chunk = 8;
  o.top = 12;
  Input in16 = pattern({37, 29, 21}, DType::uint16);
  write_tiff(path("a16.tif"), in16, "", [](std::uint32_t p) {
    return std::array<std::int64_t, 3>{0, 0, p};
  });
  const auto s16 = convert_and_check(path("a16.tif"), "tiff16", in16, o);
  EXPECT_EQ(s16.info().levels.size(), 3u);  // 37 -> 19 -> 10
  EXPECT_EQ(s16.info().levels[0].chunk, (Index3{8, 8, 8}));
  Input in8 = pattern({40, 17, 30}, DType::uint8);
  write_tiff(path("a8.tif"), in8, "", [](std::uint32_t p) {
    return std::array<std::int64_t, 3>{0, 0, p};
  });
  convert_and_check(path("a8.tif"), "tiff8", in8, o);
  // The default chunks and top: one level, one chunk of the whole stack.
  const auto one = convert_and_check(path("a8.tif"), "tiff8_default", in8);
  EXPECT_EQ(one.info().levels.size(), 1u);
  EXPECT_EQ(one.info().levels[0].chunk, (Index3{40, 17, 30}));
}

TEST_F(ZarrConvert, ImageJHyperstackWithChannelsAndTimePoints) {
  // ImageJ's order: channel fastest, then slice, then frame; signed 16-bit with negatives.
  Input in = pattern({20, 14, 9}, DType::int16, 2, 2);
  in.spacing = {0.25, 0.25, 0.5};
  write_tiff(
      path("h.tif"), in,
      "ImageJ=1.54f\nimages=36\nchannels=2\nslices=9\nframes=2\nhyperstack=true\n"
      "unit=micron\nspacing=0.5\n",
      [](std::uint32_t p) {
        return std::array<std::int64_t, 3>{p / 18, p % 2, (p / 2) % 9};
      },
      true);
  // ImageJ stores x/y spacing as resolution: without it the loader assumes 1, so it is given.
  ConvertOptions o;
  o.chunk = 4;
  o.top = 5;
  o.spacing = in.spacing;
  const auto s = convert_and_check(path("h.tif"), "hyperstack", in, o);
  EXPECT_EQ(s.info().unit, "micrometer");
  // Axes t, c, z, y, x and the dimension names of every array.
  const auto group = nlohmann::json::parse(test::slurp(path("hyperstack.zarr/zarr.json")));
  const auto& axes = group["attributes"]["ome"]["multiscales"][0]["axes"];
  ASSERT_EQ(axes.size(), 5u);
  EXPECT_EQ(axes[0]["type"], "time");
  EXPECT_EQ(axes[1]["type"], "channel");
  EXPECT_EQ(axes[4]["unit"], "micrometer");
  EXPECT_FALSE(axes[1].contains("unit"));
  const auto array = nlohmann::json::parse(test::slurp(path("hyperstack.zarr/1/zarr.json")));
  EXPECT_EQ(array["dimension_names"], nlohmann::json({"t", "c", "z", "y", "x"}));
  EXPECT_EQ(array["chunk_grid"]["configuration"]["chunk_shape"], nlohmann::json({1, 1, 4, 4, 4}));
  EXPECT_EQ(array["data_type"], "int16");
}

// ImageJ's layout of stacks over 4 GB: one directory, every plane back to back after it, read
// from the planes' offsets.
TEST_F(ZarrConvert, ImageJContiguousStack) {
  std::string planes;
  for (int i = 0; i < 12 * 16 * 16; ++i) planes += static_cast<char>((i * 7 + i / 256) % 251);
  test::write_bytes(path("c.tif"), test::tiny_tiff(16, 16, 256,
                                                   "ImageJ=1.54f\nimages=12\nchannels=2\n"
                                                   "slices=3\nframes=2\nhyperstack=true\n") +
                                       planes);
  Input in;
  in.dims = {16, 16, 3};
  in.type = DType::uint8;
  in.channels = 2;
  in.times = 2;
  in.value = [&](int t, int c, std::int64_t x, std::int64_t y, std::int64_t z) {
    return static_cast<double>(static_cast<unsigned char>(
        planes[static_cast<std::size_t>(((t * 3 + z) * 2 + c) * 256 + y * 16 + x)]));
  };
  ConvertOptions o;
  o.chunk = 4;
  o.top = 4;
  convert_and_check(path("c.tif"), "contiguous", in, o);
}

TEST_F(ZarrConvert, OmeTiffInZctOrderWithColours) {
  // XYZCT: a channel's planes are all before the next channel's, so each plane of the output
  // reads pages far apart.
  Input in = pattern({24, 16, 7}, DType::uint16, 3);
  in.spacing = {0.2, 0.2, 0.9};
  const std::string xml =
      "<OME><Image><Pixels DimensionOrder=\"XYZCT\" SizeX=\"24\" SizeY=\"16\" SizeZ=\"7\" "
      "SizeC=\"3\" SizeT=\"1\" PhysicalSizeX=\"0.2\" PhysicalSizeY=\"0.2\" PhysicalSizeZ=\"0.9\" "
      "Type=\"uint16\"><Channel Color=\"-16776961\"/><Channel Color=\"16711935\"/>"
      "<Channel Color=\"65535\"/></Pixels></Image></OME>";
  write_tiff(path("o.ome.tif"), in, xml, [](std::uint32_t p) {
    return std::array<std::int64_t, 3>{0, p / 7, p % 7};
  });
  ConvertOptions o;
  o.chunk = 4;
  o.top = 4;
  const auto s = convert_and_check(path("o.ome.tif"), "ometiff", in, o);
  // 0.2 x 0.2 x 0.9: x and y halve alone until 0.8 (0.9 <= 1.2), then all three.
  EXPECT_EQ(s.info().levels[1].dims, (Index3{12, 8, 7}));
  EXPECT_EQ(s.info().levels[2].dims, (Index3{6, 4, 7}));
  EXPECT_EQ(s.info().levels[3].dims, (Index3{3, 2, 4}));
  // The colours round-trip through the omero metadata; the windows are the channels' ranges.
  const Volume original = load_volume(path("o.ome.tif"));
  const Volume converted = load_volume(path("ometiff.zarr"));
  EXPECT_EQ(converted.channel_colors, original.channel_colors);
  ASSERT_EQ(converted.channel_windows.size(), 3u);
  for (int c = 0; c < 3; ++c)
    EXPECT_EQ(converted.channel_windows[static_cast<std::size_t>(c)],
              (std::array<double, 2>{original.channel(c).range[0], original.channel(c).range[1]}));
}

TEST_F(ZarrConvert, NrrdRawAndGzip) {
  ConvertOptions o;
  o.chunk = 6;
  o.top = 7;
  Input two = pattern({19, 13, 11}, DType::uint16, 2);
  two.spacing = {0.5, 0.5, 0.5};
  write_nrrd(path("c.nrrd"), two, false);
  const auto s = convert_and_check(path("c.nrrd"), "nrrd_raw", two, o);
  EXPECT_EQ(s.info().unit, "micrometer");
  Input timed = pattern({15, 9, 8}, DType::float32, 1, 3);
  timed.spacing = {1, 1, 2};
  write_nrrd(path("t.nrrd"), timed, true);
  convert_and_check(path("t.nrrd"), "nrrd_gzip", timed, o);
  Input bytes = pattern({30, 8, 5}, DType::int8);
  write_nrrd(path("b.nrrd"), bytes, true);
  convert_and_check(path("b.nrrd"), "nrrd_int8", bytes, o);
}

TEST_F(ZarrConvert, RawWithEveryCodec) {
  Input in = pattern({33, 21, 17}, DType::float32, 2);
  in.spacing = {0.3, 0.3, 1.2};
  test::write_bytes(path("f.raw"), std::string(7, 'h') + raw_bytes(in));
  ConvertOptions o;
  o.raw = RawSpec{in.dims, SampleType::float32, in.spacing, false, 2, 7};
  o.chunk = 8;
  o.top = 8;
  for (auto codec : {zarr::Codec::zstd, zarr::Codec::blosc, zarr::Codec::none}) {
    o.codec = codec;
    convert_and_check(path("f.raw"), std::string("raw_") + zarr::to_string(codec), in, o);
  }
  const auto meta = nlohmann::json::parse(test::slurp(path("raw_blosc.zarr/0/zarr.json")));
  EXPECT_EQ(meta["codecs"][1]["name"], "blosc");
  EXPECT_EQ(meta["codecs"][1]["configuration"]["typesize"], 4);
  EXPECT_EQ(meta["codecs"].size(), 2u);
  EXPECT_EQ(nlohmann::json::parse(test::slurp(path("raw_none.zarr/0/zarr.json")))["codecs"].size(),
            1u);
  // Big-endian uint16.
  Input be = pattern({9, 10, 11}, DType::uint16);
  std::string bytes = raw_bytes(be);
  for (std::size_t i = 0; i < bytes.size(); i += 2) std::swap(bytes[i], bytes[i + 1]);
  test::write_bytes(path("be.raw"), bytes);
  ConvertOptions b;
  b.raw = RawSpec{be.dims, SampleType::uint16, be.spacing, true, 1, 0};
  b.top = 4;
  convert_and_check(path("be.raw"), "raw_big_endian", be, b);
}

TEST_F(ZarrConvert, AllZeroChunksAreNotWritten) {
  // A bright box in one corner of an empty stack: only the chunks it touches are files.
  Input in;
  in.dims = {32, 32, 32};
  in.type = DType::uint8;
  in.value = [](int, int, std::int64_t x, std::int64_t y, std::int64_t z) {
    return x < 5 && y < 5 && z < 5 ? 200.0 : 0.0;
  };
  test::write_bytes(path("z.raw"), raw_bytes(in));
  ConvertOptions o;
  o.raw = RawSpec{in.dims, SampleType::uint8, {1, 1, 1}, false, 1, 0};
  o.chunk = 8;
  o.top = 8;
  const auto report = convert_to_ome_zarr(path("z.raw"), path("z.zarr"), o);
  // Level 0: 64 chunks, 1 touched; level 1 (16^3): 8, 1 touched; level 2 (8^3): 1.
  EXPECT_EQ(report.stats.chunks, 3u);
  EXPECT_EQ(report.stats.empty_chunks, 63u + 7u);
  std::uint64_t files = 0;
  for (const auto& e : fs::recursive_directory_iterator(path("z.zarr")))
    files += e.is_regular_file() && e.path().filename() != "zarr.json";
  EXPECT_EQ(files, 3u);
  const auto store = zarr::Store::open(path("z.zarr"));
  std::vector<std::byte> box(8 * 8 * 8);
  store.read_region(0, 0, 0, {{8, 8, 8}, {16, 16, 16}}, box);
  EXPECT_TRUE(std::all_of(box.begin(), box.end(), [](std::byte b) { return b == std::byte{0}; }));
}

// The converted store loads through load_volume() as the original file does: the same
// dims, spacing, unit, type, channels and samples (so it renders the same).
TEST_F(ZarrConvert, LoadsLikeTheOriginal) {
  Input in = pattern({70, 40, 12}, DType::uint16, 2);
  in.spacing = {0.5, 0.5, 1.5};
  write_nrrd(path("v.nrrd"), in, true);
  ConvertOptions o;
  o.top = 16;
  convert_to_ome_zarr(path("v.nrrd"), path("v.ome.zarr"), o);
  const Volume a = load_volume(path("v.nrrd"));
  const Volume b = load_volume(path("v.ome.zarr"));
  EXPECT_EQ(b.level, 0);
  EXPECT_EQ(b.level_count(), 4);  // 70 -> 35 -> 18 -> 9 in x
  EXPECT_EQ(b.dims(), a.dims());
  EXPECT_EQ(b.spacing(), a.spacing());
  EXPECT_EQ(b.unit, a.unit);
  EXPECT_EQ(b.type(), a.type());
  ASSERT_EQ(b.channel_count(), a.channel_count());
  for (int c = 0; c < a.channel_count(); ++c) {
    EXPECT_TRUE(b.channel(c).bytes == a.channel(c).bytes) << "channel " << c;
    EXPECT_EQ(b.channel(c).range, a.channel(c).range);
  }
  // The listing's levels are the plan's.
  const VolumeInfo info = probe_volume(path("v.ome.zarr"));
  ASSERT_EQ(info.levels.size(), 4u);
  EXPECT_EQ(info.levels[1].dims, (Dims{35, 20, 12}));
  EXPECT_EQ(info.levels[2].spacing, (Spacing{2, 2, 3}));  // z joins once it is within 1.5x
  EXPECT_EQ(info.levels[3].spacing, (Spacing{4, 4, 6}));
}

// ---------------------------------------------------------------------------------------------
// Failures: a clear error naming the file, and nothing at OUT (nor a leftover OUT.partial).

class ZarrConvertErrors : public test::ZarrDir {
 protected:
  std::string fails(const std::string& in, const ConvertOptions& o = {},
                    const std::string& out_name = "out.zarr") {
    const std::string out = path(out_name);
    const auto c = test::caught([&] { convert_to_ome_zarr(in, out, o); });
    EXPECT_NE(c.code, "(no error)");
    EXPECT_FALSE(fs::exists(out + ".partial")) << "the partial store is left behind";
    return c.message;
  }
  static bool has(const std::string& message, const std::string& part) {
    return message.find(part) != std::string::npos;
  }
};

TEST_F(ZarrConvertErrors, TruncatedInputsLeaveNoStore) {
  // Raw: refused from its size, before anything is written.
  test::write_bytes(path("t.raw"), std::string(1000, 'x'));
  ConvertOptions o;
  o.raw = RawSpec{{10, 10, 11}, SampleType::uint8, {1, 1, 1}, false, 1, 0};
  EXPECT_TRUE(has(fails(path("t.raw"), o), "truncated")) << fails(path("t.raw"), o);
  EXPECT_FALSE(fs::exists(path("out.zarr")));
  // Gzip NRRD: found part way through the stream, after chunks were written.
  Input in = pattern({40, 40, 40}, DType::uint8);
  write_nrrd(path("g.nrrd"), in, true);
  std::string bytes = test::slurp(path("g.nrrd"));
  test::write_bytes(path("g.nrrd"), bytes.substr(0, bytes.size() * 2 / 3));
  ConvertOptions small;
  small.chunk = 4;
  const std::string m = fails(path("g.nrrd"), small);
  EXPECT_TRUE(has(m, "g.nrrd") && (has(m, "truncated") || has(m, "corrupt"))) << m;
  EXPECT_FALSE(fs::exists(path("out.zarr")));
  // TIFF cut after its third page: the chain of page directories breaks there.
  Input t = pattern({30, 30, 6}, DType::uint16);
  write_tiff(path("c.tif"), t, "", [](std::uint32_t p) {
    return std::array<std::int64_t, 3>{0, 0, p};
  });
  bytes = test::slurp(path("c.tif"));
  test::write_bytes(path("c.tif"), bytes.substr(0, bytes.size() / 2));
  const std::string tm = fails(path("c.tif"));
  EXPECT_TRUE(has(tm, "c.tif") && has(tm, "truncated")) << tm;
  EXPECT_FALSE(fs::exists(path("out.zarr")));
}

TEST_F(ZarrConvertErrors, AnExistingOutputIsNeverTouched) {
  Input in = pattern({8, 8, 8}, DType::uint8);
  test::write_bytes(path("i.raw"), raw_bytes(in));
  ConvertOptions o;
  o.raw = RawSpec{in.dims, SampleType::uint8, {1, 1, 1}, false, 1, 0};
  test::put(path("out.zarr/keep"), "mine");
  EXPECT_TRUE(has(fails(path("i.raw"), o), "already exists"));
  EXPECT_EQ(test::slurp(path("out.zarr/keep")), "mine");
  // A partial store of an interrupted conversion is not taken over either.
  test::put(path("b.zarr.partial/x"), "left");
  const auto c = test::caught([&] { convert_to_ome_zarr(path("i.raw"), path("b.zarr"), o); });
  EXPECT_TRUE(has(c.message, "did not finish")) << c.message;
  EXPECT_EQ(test::slurp(path("b.zarr.partial/x")), "left");
  EXPECT_FALSE(fs::exists(path("b.zarr")));
  // The output's folder must exist.
  EXPECT_TRUE(has(fails(path("i.raw"), o, "no/such/out.zarr"), "does not exist"));
}

TEST_F(ZarrConvertErrors, UnreadableAndUnsupportedInputs) {
  EXPECT_TRUE(has(fails(path("missing.tif")), "no such file"));
  test::write_bytes(path("x.png"), "\x89PNG\r\n\x1a\n....");
  EXPECT_TRUE(has(fails(path("x.png")), "unsupported format"));
  test::TiffSpec s;
  s.bits = 32;
  s.format = SAMPLEFORMAT_INT;
  test::write_tiff(path("i32.tif"), s);
  EXPECT_TRUE(has(fails(path("i32.tif")), "unsupported sample format"));
  test::hand_shard_store(path("in.zarr"));
  EXPECT_TRUE(has(fails(path("in.zarr")), "already an OME-Zarr store"));
  Input in = pattern({8, 8, 8}, DType::uint8);
  test::write_bytes(path("i.raw"), raw_bytes(in));
  ConvertOptions o;
  o.raw = RawSpec{in.dims, SampleType::uint8, {1, 1, 1}, false, 1, 0};
  o.unit = "parsec";
  EXPECT_TRUE(has(fails(path("i.raw"), o), "not a length unit"));
  o.unit.reset();
  o.spacing = Spacing{1, 0, 1};
  EXPECT_TRUE(has(fails(path("i.raw"), o), "positive"));
}

// The conversion streams: its peak memory grows by a small part of the input (a slab of 64
// planes and the coarser levels' slabs), not by the input. 32 MiB of uint8 in 512 planes of
// 256 x 256; a slab is 4 MiB, level 1's 1 MiB (its chunk is 128 x 128 x 64 on 128 x 128); each of
// the two compressing threads holds a 1 MiB chunk, its encoding and zstd's context (about 1.3 MiB
// at level 3). The bound of 16 MiB, half the input, leaves room for the allocator's slack.
TEST_F(ZarrConvert, PeakMemoryIsFarBelowTheInput) {
  // ASan's allocator keeps freed blocks in quarantine: its peak says nothing about the writer's.
  if (memory::kSanitizerMalloc) GTEST_SKIP() << "a sanitizer's allocator moves the peak";
  // Resets the peak resident set (Linux 4.0 on); without it the peak of earlier tests counts.
  {
    std::ofstream reset("/proc/self/clear_refs");
    reset << "5";
    reset.close();
    if (!reset) GTEST_SKIP() << "/proc/self/clear_refs cannot reset the peak resident set";
  }
  const Index3 dims{256, 256, 512};
  {
    std::ofstream out(path("big.raw"), std::ios::binary);
    std::string plane(256 * 256, '\0');
    for (std::int64_t z = 0; z < dims[2]; ++z) {
      for (std::size_t i = 0; i < plane.size(); ++i)
        plane[i] = static_cast<char>((i * 7 + static_cast<std::size_t>(z) * 13) % 251);
      out.write(plane.data(), static_cast<std::streamsize>(plane.size()));
    }
  }
  std::ofstream("/proc/self/clear_refs") << "5";
  const std::size_t before = test::peak_resident_bytes();
  ConvertOptions o;
  o.raw = RawSpec{dims, SampleType::uint8, {1, 1, 1}, false, 1, 0};
  o.threads = 2;  // each compressing thread holds a chunk, its encoding and a zstd context
  const auto report = convert_to_ome_zarr(path("big.raw"), path("big.zarr"), o);
  const std::size_t grew = test::peak_resident_bytes() - before;
  RecordProperty("peak_growth_bytes", std::to_string(grew));
  EXPECT_EQ(report.bytes_read, 32u << 20);
  EXPECT_EQ(report.levels.size(), 2u);  // 512 -> 256 planes
  EXPECT_LT(grew, std::size_t{16} << 20) << "the peak grew by " << grew << " bytes";
  fs::remove(path("big.raw"));
  fs::remove_all(path("big.zarr"));
}

}  // namespace
}  // namespace ivie
