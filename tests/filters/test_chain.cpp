// Chain validation: every error names "transfer.chain[i].field"; normalisation round-trips.
// Depends on: renderer/filters (chain), GoogleTest.
#include <gtest/gtest.h>

#include "renderer/core/errors.h"
#include "renderer/filters/chain.h"

using namespace ivie;
using nlohmann::json;

namespace {
std::string rejected(const std::string& stage_json) {
  try {
    filters::parse_chain(json::array({json::parse(stage_json)}));
  } catch (const UserError& e) {
    return e.field();
  }
  return "(accepted)";
}
}  // namespace

TEST(Chain, EveryOperatorParsesWithValidParameters) {
  const json ok = json::parse(R"([
    {"op": "intensity_table", "points": [[0, 0], [10, 1]]}, {"op": "window", "center": 5, "width": 2},
    {"op": "gamma", "gamma": 0.5}, {"op": "equalize"}, {"op": "convolve", "size": 1, "mask": [2]},
    {"op": "mean", "size": 3}, {"op": "gaussian", "sigma": [1, 1, 0.5], "units": "physical"},
    {"op": "median", "size": 7}, {"op": "laplacian"}, {"op": "sharpen"}, {"op": "unsharp", "gamma": 3, "sigma": 2},
    {"op": "gradient_magnitude"}, {"op": "gradient_threshold", "threshold": 5}, {"op": "dilate", "size": 5},
    {"op": "erode", "size": 3}, {"op": "diffusion", "kappa": 10, "iterations": 5, "step": 0.1},
    {"op": "bleach_correction", "enabled": false}])");
  const auto c = filters::parse_chain(ok);
  ASSERT_EQ(c.size(), filters::known_ops().size());
  EXPECT_EQ(c[3].params["bins"], 256);                                 // default filled in
  EXPECT_EQ(c[10].params["sigma"], json::parse("[2.0, 2.0, 2.0]"));     // scalar sigma normalised
  EXPECT_EQ(c[6].params["units"], "physical");
  EXPECT_FALSE(c[16].enabled);
  EXPECT_EQ(filters::parse_chain(filters::to_json(c)), c);
}

TEST(Chain, ErrorsNameTheStageAndField) {
  EXPECT_EQ(rejected(R"({"op": "blur"})"), "transfer.chain[0].op");
  EXPECT_EQ(rejected(R"({"op": "gaussian"})"), "transfer.chain[0].sigma");                          // missing
  EXPECT_EQ(rejected(R"({"op": "gaussian", "sigma": 1, "radius": 3})"), "transfer.chain[0].radius");  // extra
  EXPECT_EQ(rejected(R"({"op": "gaussian", "sigma": "big"})"), "transfer.chain[0].sigma");            // type
  EXPECT_EQ(rejected(R"({"op": "gaussian", "sigma": [1, 40, 1]})"), "transfer.chain[0].sigma[1]");    // range
  EXPECT_EQ(rejected(R"({"op": "gaussian", "sigma": 0})"), "transfer.chain[0].sigma");
  EXPECT_EQ(rejected(R"({"op": "gaussian", "sigma": 1, "units": "mm"})"), "transfer.chain[0].units");
  EXPECT_EQ(rejected(R"({"op": "median", "size": 9})"), "transfer.chain[0].size");
  EXPECT_EQ(rejected(R"({"op": "median", "size": 4})"), "transfer.chain[0].size");
  EXPECT_EQ(rejected(R"({"op": "mean", "size": 17})"), "transfer.chain[0].size");
  EXPECT_EQ(rejected(R"({"op": "mean", "size": 2.5})"), "transfer.chain[0].size");
  EXPECT_EQ(rejected(R"({"op": "convolve", "size": 3, "mask": [1, 2]})"), "transfer.chain[0].mask");
  EXPECT_EQ(rejected(R"({"op": "convolve", "size": 1, "mask": ["x"]})"), "transfer.chain[0].mask[0]");
  EXPECT_EQ(rejected(R"({"op": "window", "center": 1, "width": 0})"), "transfer.chain[0].width");
  EXPECT_EQ(rejected(R"({"op": "gamma", "gamma": -1})"), "transfer.chain[0].gamma");
  EXPECT_EQ(rejected(R"({"op": "equalize", "bins": 1})"), "transfer.chain[0].bins");
  EXPECT_EQ(rejected(R"({"op": "intensity_table", "points": [[0, 0]]})"), "transfer.chain[0].points");
  EXPECT_EQ(rejected(R"({"op": "intensity_table", "points": [[5, 0], [5, 1]]})"), "transfer.chain[0].points[1][0]");
  EXPECT_EQ(rejected(R"({"op": "diffusion", "kappa": 1, "iterations": 5, "step": 0.2})"), "transfer.chain[0].step");
  EXPECT_EQ(rejected(R"({"op": "diffusion", "kappa": 1, "iterations": 0, "step": 0.1})"), "transfer.chain[0].iterations");
  EXPECT_EQ(rejected(R"({"op": "gradient_threshold", "threshold": -1})"), "transfer.chain[0].threshold");
  EXPECT_EQ(rejected(R"({"op": "laplacian", "size": 3})"), "transfer.chain[0].size");
  EXPECT_EQ(rejected(R"({"op": "sharpen", "enabled": 1})"), "transfer.chain[0].enabled");
  // The index counts every stage, disabled ones included.
  try {
    filters::parse_chain(json::parse(R"([{"op": "laplacian", "enabled": false}, {"op": "mean", "size": 4}])"));
    FAIL();
  } catch (const UserError& e) {
    EXPECT_EQ(e.field(), "transfer.chain[1].size");
    EXPECT_NE(std::string(e.what()).find("odd"), std::string::npos);
  }
}
