// Default channel colours (palette, ImageJ LUTs, OME colours, the shared two-channel stacks) and
// the automatic contrast against percentiles computed here by sorting. Depends on:
// protocol/display, renderer/volume, GoogleTest.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <random>

#include "protocol/display/defaults.h"
#include "renderer/volume/channel_colors.h"
#include "renderer/volume/load.h"

using namespace ivie;
using Rgb = display::Rgb;

namespace {

std::string data(const std::string& name) { return std::string(IVIE_SHARED_DATA) + "/" + name; }

// Nearest-rank percentile by sorting (numpy's "inverted_cdf").
double sorted_percentile(std::vector<double> v, double p) {
  std::sort(v.begin(), v.end());
  const auto rank = static_cast<std::size_t>(std::ceil(p / 100 * static_cast<double>(v.size())));
  return v[std::clamp<std::size_t>(rank, 1, v.size()) - 1];
}

// An ImageJ IJMetadata blob with `luts` LUTs after one "info" block, in either byte order.
std::pair<std::vector<std::uint8_t>, std::vector<std::uint32_t>> imagej_blob(
    const std::vector<Rgb>& tops, bool big) {
  std::vector<std::uint8_t> blob = big ? std::vector<std::uint8_t>{'I', 'J', 'I', 'J'}
                                       : std::vector<std::uint8_t>{'J', 'I', 'J', 'I'};
  auto put = [&](std::uint32_t v) {
    for (int k = 0; k < 4; ++k)
      blob.push_back(static_cast<std::uint8_t>(v >> (8 * (big ? 3 - k : k))));
  };
  put(0x696E666F), put(1);                                        // "info", one block
  put(0x6C757473), put(static_cast<std::uint32_t>(tops.size()));  // "luts"
  std::vector<std::uint32_t> counts{static_cast<std::uint32_t>(blob.size()), 6};
  for (int i = 0; i < 6; ++i) blob.push_back('x');
  for (const Rgb& top : tops) {
    // A ramp from black to `top`, as ImageJ's Green/Magenta LUTs are.
    for (int c = 0; c < 3; ++c)
      for (int e = 0; e < 256; ++e)
        blob.push_back(static_cast<std::uint8_t>(std::lround(top[c] * e)));
    counts.push_back(768);
  }
  return {blob, counts};
}

}  // namespace

TEST(Display, PaletteStartsGreenMagentaCyanYellow) {
  EXPECT_EQ(display::palette_color(0), (Rgb{0, 1, 0}));
  EXPECT_EQ(display::palette_color(1), (Rgb{1, 0, 1}));
  EXPECT_EQ(display::palette_color(2), (Rgb{0, 1, 1}));
  EXPECT_EQ(display::palette_color(3), (Rgb{1, 1, 0}));
  EXPECT_EQ(display::palette_color(8), display::palette_color(0));
  // The file's colours first, the palette after them.
  const auto c = display::channel_colors({{1, 0, 0}}, 3);
  EXPECT_EQ(c, (std::vector<Rgb>{{1, 0, 0}, {1, 0, 1}, {0, 1, 1}}));
}

TEST(Display, PercentilesMatchSortingForEveryType) {
  std::mt19937 rng(3);
  std::gamma_distribution<double> bright(2.0, 300.0);  // a skewed, microscopy-like histogram
  for (const SampleType type : {SampleType::uint8, SampleType::uint16, SampleType::float32}) {
    Field f = make_field({37, 23, 11}, {1, 1, 1}, type);
    std::vector<double> v;
    for (std::int64_t i = 0; i < f.voxel_count(); ++i) {
      const auto u = static_cast<std::size_t>(i);
      double x = bright(rng);
      if (type == SampleType::uint8)
        f.samples_mut<std::uint8_t>()[u] =
            static_cast<std::uint8_t>(x = std::min(255.0, std::floor(x / 8)));
      if (type == SampleType::uint16)
        f.samples_mut<std::uint16_t>()[u] = static_cast<std::uint16_t>(x = std::floor(x));
      if (type == SampleType::float32)
        f.samples_mut<float>()[u] = static_cast<float>(x), x = static_cast<float>(x);
      v.push_back(x);
    }
    finish_field(f);
    const auto [lo, hi] = display::percentile_range(f);
    EXPECT_EQ(lo, sorted_percentile(v, 0.1)) << to_string(type);
    EXPECT_EQ(hi, sorted_percentile(v, 99.9)) << to_string(type);
  }
}

TEST(Display, ImageJLutsGiveTheirTopColourInEitherByteOrder) {
  for (const bool big : {true, false}) {
    const auto [blob, counts] = imagej_blob({{1, 0, 1}, {0, 1, 0}}, big);
    const auto colors = volume::imagej_lut_colors(blob, counts);
    ASSERT_EQ(colors.size(), 2u) << big;
    EXPECT_EQ(colors[0], (Rgb{1, 0, 1}));
    EXPECT_EQ(colors[1], (Rgb{0, 1, 0}));
  }
  // Truncated: nothing rather than garbage.
  auto [blob, counts] = imagej_blob({{1, 0, 1}}, true);
  blob.resize(blob.size() - 10);
  EXPECT_TRUE(volume::imagej_lut_colors(blob, counts).empty());
  EXPECT_EQ(volume::ome_color("-16776961"), (Rgb{1, 0, 0}));  // 0xFF0000FF
  EXPECT_EQ(volume::ome_color("65535"), (Rgb{0, 0, 1}));      // 0x0000FFFF
  EXPECT_FALSE(volume::ome_color("blue"));
}

TEST(Display, SharedTwoChannelStacksOpenInTheirFilesColours) {
  const std::string spots = data("xyzc_16bit__spots.tif"),
                    dna = data("xyzc_16bit__dna_conf_wf.tif");
  if (!std::filesystem::exists(spots) || !std::filesystem::exists(dna))
    GTEST_SKIP() << "no shared data";
  // Both carry ImageJ LUTs: spots green and blue, dna magenta and green (read with a Python
  // script from their IJMetadata tags).
  EXPECT_EQ(probe_volume(spots).channel_colors, (std::vector<Rgb>{{0, 1, 0}, {0, 0, 1}}));
  const Volume v = load_volume(dna);
  EXPECT_EQ(v.channel_colors, (std::vector<Rgb>{{1, 0, 1}, {0, 1, 0}}));
  const auto channels = display::default_channels(v);
  ASSERT_EQ(channels.size(), 2u);
  for (int c = 0; c < 2; ++c) {
    const auto& map = channels[static_cast<std::size_t>(c)]["colormap"];
    const auto [lo, hi] = display::percentile_range(v.channel(c));
    ASSERT_EQ(map.size(), 4u);
    EXPECT_EQ(map[0][0], lo);
    EXPECT_EQ(map[3][0], hi);
    EXPECT_EQ(map[0][4], 0.0);
    EXPECT_EQ(map[3][4], display::kDefaultOpacity);
    // Opacity as the cube of the position in the window: half way, an eighth of the top.
    EXPECT_EQ(map[1][0], 0.5 * (lo + hi));
    EXPECT_DOUBLE_EQ(map[1][4].get<double>(), display::kDefaultOpacity / 8);
    EXPECT_EQ(map[3][1], v.channel_colors[static_cast<std::size_t>(c)][0]);
    // Contrast inside the channel's range and not the whole of it (README: ch1 0..61711,
    // ch2 608..7480): the percentiles clip the few extreme voxels.
    EXPECT_GE(lo, v.channel(c).range[0]);
    EXPECT_LT(hi, v.channel(c).range[1]);
  }
}
