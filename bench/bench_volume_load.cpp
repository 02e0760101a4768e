// Benchmark: probe and load times of every volume in the shared data folder and of the demo
// volume (medians of N runs), as a table and optionally CSV. Depends on: renderer/volume.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "renderer/core/errors.h"
#include "renderer/volume/demo.h"
#include "renderer/volume/load.h"

namespace {

double median_ms(int runs, const std::function<void()>& f) {
  std::vector<double> ms;
  for (int r = 0; r < runs; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    ms.push_back(
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  return ms[ms.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  std::string dir = IVIE_SHARED_DATA, csv;
  int runs = 9;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--data"))
      dir = argv[i + 1];
    else if (!std::strcmp(argv[i], "--runs"))
      runs = std::max(1, std::atoi(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--csv"))
      csv = argv[i + 1];
  }
  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(dir)) files.push_back(e.path().string());
  std::sort(files.begin(), files.end());

  std::FILE* out = csv.empty() ? nullptr : std::fopen(csv.c_str(), "w");
  if (out) std::fprintf(out, "name,format,nx,ny,nz,channels,type,mbytes,probe_ms,load_ms\n");
  std::printf("%-48s %-11s %-16s %3s %-7s %8s %9s %9s %8s\n", "volume", "format", "dims", "ch",
              "type", "MB", "probe ms", "load ms", "MB/s");
  auto row = [&](const ivie::VolumeInfo& info, double probe, double load) {
    const double mb = static_cast<double>(info.bytes()) / 1e6;
    const std::string dims = std::to_string(info.dims[0]) + "x" + std::to_string(info.dims[1]) +
                             "x" + std::to_string(info.dims[2]);
    std::printf("%-48s %-11s %-16s %3d %-7s %8.2f %9.2f %9.2f %8.0f\n", info.name.c_str(),
                info.format.c_str(), dims.c_str(), info.channels, ivie::to_string(info.type), mb,
                probe, load, mb / (load / 1e3));
    if (out)
      std::fprintf(out, "%s,%s,%lld,%lld,%lld,%d,%s,%.3f,%.3f,%.3f\n", info.name.c_str(),
                   info.format.c_str(), static_cast<long long>(info.dims[0]),
                   static_cast<long long>(info.dims[1]), static_cast<long long>(info.dims[2]),
                   info.channels, ivie::to_string(info.type), mb, probe, load);
  };
  for (const auto& f : files) {
    try {
      const ivie::VolumeInfo info = ivie::probe_volume(f);
      const double probe = median_ms(runs, [&] { ivie::probe_volume(f); });
      const double load = median_ms(runs, [&] { ivie::load_volume(f); });
      row(ivie::describe_volume(ivie::load_volume(f), info.format), probe, load);
    } catch (const ivie::UserError& e) {
      std::printf("%-48s skipped: %s\n", std::filesystem::path(f).filename().c_str(), e.what());
    }
  }
  const double demo = median_ms(runs, [] { ivie::make_demo_volume(); });
  row(ivie::describe_volume(ivie::make_demo_volume(), "demo"), 0, demo);
  if (out) std::fclose(out);
  return 0;
}
