// The float32 TIFF round-trips through the volume loader (values, spacing, unit), and the real
// ivie-filter program writes the chain's exact output and its JSON report.
// Depends on: renderer/filters (export, evaluator), renderer/volume (loader), GoogleTest.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "renderer/filters/evaluator.h"
#include "renderer/filters/export.h"
#include "renderer/volume/load.h"
#include "tests/filters/reference.h"

using namespace ivie;
using namespace ivie::test;
using nlohmann::json;

namespace {
std::filesystem::path temp_dir() {
  auto d = std::filesystem::temp_directory_path() / ("ivie_filters_test_" + std::to_string(::getpid()));
  std::filesystem::create_directories(d);
  return d;
}
}  // namespace

TEST(Export, FloatTiffRoundTripsThroughTheLoader) {
  const Field f = random_field({13, 7, 5}, {0.3, 0.4, 1.7}, SampleType::float32, -50, 5000, 8);
  const auto path = (temp_dir() / "roundtrip.tif").string();
  filters::write_float_tiff(f, "µm", path);
  const Volume v = load_volume(path);
  ASSERT_EQ(v.channel_count(), 1);
  const Field& g = v.channel(0);
  EXPECT_EQ(g.type, SampleType::float32);
  EXPECT_EQ(g.dims, f.dims);
  EXPECT_EQ(v.unit, "µm");
  // x/y spacing travels as a 32-bit float resolution (1/s): relative error ~1e-7.
  for (std::size_t a = 0; a < 3; ++a) EXPECT_NEAR(g.spacing[a], f.spacing[a], 1e-6 * f.spacing[a]) << a;
  EXPECT_EQ(max_abs_diff(g, Ref(f)), 0.0);  // samples are stored bit for bit
}

TEST(Export, IvieFilterWritesTheChainOutputAndStats) {
  const auto dir = temp_dir();
  const Field f = random_field({16, 12, 6}, {0.5, 0.5, 2}, SampleType::uint16, 0, 3000, 3);
  filters::write_float_tiff(f, "µm", (dir / "in.tif").string());
  const json chain = json::parse(R"([{"op": "median", "size": 3}, {"op": "window", "center": 1500, "width": 1000}])");
  std::ofstream(dir / "chain.json") << chain.dump();
  const std::string cmd = std::string(IVIE_FILTER_EXE) + " --volume " + (dir / "in.tif").string() + " --chain " +
                          (dir / "chain.json").string() + " --out " + (dir / "out.tif").string() +
                          " --stats --boundary-histogram > " + (dir / "report.json").string();
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  // The file is the exact (unfolded) chain output.
  const auto expect = filters::apply_chain(filters::parse_chain(chain), std::make_shared<const Field>(f));
  const Volume out = load_volume((dir / "out.tif").string());
  EXPECT_EQ(max_abs_diff(out.channel(0), Ref(*expect)), 0.0);
  std::ifstream in(dir / "report.json");
  const json report = json::parse(in);
  ASSERT_EQ(report["stats"]["stages"].size(), 2u);
  EXPECT_EQ(report["stats"]["stages"][0]["op"], "median");
  EXPECT_EQ(report["stats"]["output"]["max"].get<double>(), expect->range[1]);
  EXPECT_EQ(report["boundary_histograms"].size(), 1u);
  // A bad chain is the user's error: exit status 2, and the message names the field.
  std::ofstream(dir / "bad.json") << R"([{"op": "median", "size": 4}])";
  const std::string bad = std::string(IVIE_FILTER_EXE) + " --volume " + (dir / "in.tif").string() + " --chain " +
                          (dir / "bad.json").string() + " --stats 2> " + (dir / "err.txt").string();
  const int status = std::system(bad.c_str());
  EXPECT_EQ(WEXITSTATUS(status), 2);
  std::ifstream err(dir / "err.txt");
  const std::string message((std::istreambuf_iterator<char>(err)), std::istreambuf_iterator<char>());
  EXPECT_NE(message.find("chain[0].size"), std::string::npos) << message;
  std::filesystem::remove_all(dir);
}
