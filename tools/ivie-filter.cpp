// ivie-filter: applies a transfer-function chain to a volume and writes the float32 result as a
// TIFF with the input's spacing; optionally prints per-stage statistics and the boundary
// histogram as JSON. Depends on: renderer/filters, renderer/volume (loader).
#include <chrono>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "renderer/core/errors.h"
#include "renderer/filters/boundary.h"
#include "renderer/filters/evaluator.h"
#include "renderer/filters/export.h"
#include "renderer/volume/load.h"
#include "tools/cli.h"

namespace {

using namespace ivie;
using nlohmann::json;

constexpr const char* kUsage =
    "usage: ivie-filter --volume IN --chain chain.json [--out OUT.tif] [--channel C] [--stats]\n"
    "                   [--boundary-histogram [--boundary-options JSON] [--scales s1,s2,...]]\n"
    "  chain.json: the chain array, or an object with \"chain\" or {\"transfer\": {\"chain\": ...}}";

struct Options {
  std::string volume, chain, out, boundary_options = "{}";
  int channel = 0;
  bool stats = false, boundary = false;
  std::vector<double> scales;
};

UserError usage_error(const std::string& flag, const std::string& message) {
  return UserError("usage", flag, message + "\n" + kUsage);
}

Options parse_args(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string flag = argv[i];
    if (flag == "--help" || flag == "-h") throw usage_error(flag, "applies a chain to a volume");
    if (flag == "--stats") {
      o.stats = true;
      continue;
    }
    if (flag == "--boundary-histogram") {
      o.boundary = true;
      continue;
    }
    if (i + 1 >= argc) throw usage_error(flag, flag + " needs a value");
    const std::string value = argv[++i];
    if (flag == "--volume") o.volume = value;
    else if (flag == "--chain") o.chain = value;
    else if (flag == "--out") o.out = value;
    else if (flag == "--boundary-options") o.boundary_options = value;
    else if (flag == "--channel") {
      const double c = cli::parse_number(flag, value, kUsage);
      if (c < 0 || c > 1023 || c != static_cast<int>(c)) throw usage_error(flag, "--channel must be an integer >= 0");
      o.channel = static_cast<int>(c);
    } else if (flag == "--scales") {
      std::stringstream ss(value);
      for (std::string part; std::getline(ss, part, ',');) o.scales.push_back(cli::parse_number(flag, part, kUsage));
    } else {
      throw usage_error(flag, "unknown option " + flag);
    }
  }
  if (o.volume.empty()) throw usage_error("--volume", "--volume is required");
  if (o.chain.empty()) throw usage_error("--chain", "--chain is required");
  if (o.out.empty() && !o.stats && !o.boundary) throw usage_error("--out", "--out is required (or --stats / --boundary-histogram)");
  return o;
}

filters::Chain read_chain(const std::string& path) {
  const json j = cli::read_json_file(path);
  if (j.is_object() && j.contains("transfer") && j["transfer"].is_object() && j["transfer"].contains("chain"))
    return filters::parse_chain(j["transfer"]["chain"], "transfer.chain");
  if (j.is_object() && j.contains("chain")) return filters::parse_chain(j["chain"], "chain");
  return filters::parse_chain(j, "chain");
}

int run(const Options& o) {
  const auto t0 = std::chrono::steady_clock::now();
  const Volume volume = load_volume(o.volume);
  if (o.channel >= volume.channel_count())
    throw field_error("--channel", "the volume has " + std::to_string(volume.channel_count()) + " channel(s)");
  const auto input = volume.channels[static_cast<std::size_t>(o.channel)];
  const filters::Chain chain = read_chain(o.chain);
  std::vector<filters::StageResult> stages;
  const auto output = filters::apply_chain(chain, input, &stages);
  if (!o.out.empty()) filters::write_float_tiff(*output, volume.unit, o.out);
  json report = json::object();
  if (o.stats) {
    json js = json::array();
    for (const auto& s : stages)
      js.push_back({{"index", s.index}, {"op", s.op}, {"ms", s.ms}, {"min", s.min}, {"max", s.max}, {"mean", s.mean}});
    double sum = 0;
    for (float v : output->samples<float>()) sum += v;
    report["stats"] = {{"input", {{"dims", input->dims}, {"spacing", input->spacing}, {"type", to_string(input->type)},
                                  {"min", input->range[0]}, {"max", input->range[1]}}},
                       {"stages", js},
                       {"output", {{"min", output->range[0]}, {"max", output->range[1]},
                                   {"mean", sum / static_cast<double>(output->voxel_count())}}},
                       {"total_ms", std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count()}};
  }
  if (o.boundary) {
    json opts;
    try {
      opts = json::parse(o.boundary_options);
    } catch (const json::parse_error& e) {
      throw usage_error("--boundary-options", std::string("--boundary-options is not JSON: ") + e.what());
    }
    const auto bo = filters::parse_boundary_options(opts, "--boundary-options");
    json hs = json::array();
    for (const auto& h : filters::boundary_histograms(*output, bo, o.scales.empty() ? std::vector<double>{bo.presmooth} : o.scales))
      hs.push_back(filters::to_json(h));
    report["boundary_histograms"] = hs;
    report["boundary_options"] = filters::to_json(bo);
  }
  if (!report.empty()) std::cout << report.dump() << std::endl;
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  return ivie::cli::run("ivie-filter", [&] { return run(parse_args(argc, argv)); });
}
