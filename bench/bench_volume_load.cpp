// bench_volume_load: Google Benchmark cases for probing and loading every volume in the shared
// data folder (or --data DIR) and for making the demo volume. Depends on: renderer/volume,
// Google Benchmark.
#include <benchmark/benchmark.h>

#include <algorithm>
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

// "nrrd 256x256x256 1ch uint8": what was read, beside the times.
std::string describe(const ivie::VolumeInfo& info) {
  return info.format + " " + std::to_string(info.dims[0]) + "x" + std::to_string(info.dims[1]) +
         "x" + std::to_string(info.dims[2]) + " " + std::to_string(info.channels) + "ch " +
         ivie::to_string(info.type);
}

// Registers `name` timing `fn`, labelled with `info`'s volume; with `per_voxel`, also voxels and
// bytes per second (a probe reads the header only, so a rate would mean nothing). A file the
// loader refuses is reported as that benchmark's error (the loader's message), not a crash.
void add(const std::string& name, benchmark::TimeUnit unit, const ivie::VolumeInfo& info,
         bool per_voxel, std::function<void()> fn) {
  benchmark::RegisterBenchmark(
      name.c_str(),
      [info, per_voxel, fn](benchmark::State& state) {
        try {
          for (auto _ : state) fn();
        } catch (const ivie::UserError& e) {
          state.SkipWithError(e.what());
          return;
        }
        if (per_voxel) {
          state.SetItemsProcessed(state.iterations() * info.dims[0] * info.dims[1] * info.dims[2] *
                                  info.channels);
          state.SetBytesProcessed(state.iterations() * static_cast<std::int64_t>(info.bytes()));
        }
        state.SetLabel(describe(info));
      })
      ->UseRealTime()
      ->DisplayAggregatesOnly(true)
      ->Unit(unit);
}

// Medians of 5 repetitions (page cache warm after the first); flags given on the command line
// come later and win. Takes --data DIR out of the arguments.
std::vector<char*> with_default_flags(int argc, char** argv, std::string& dir) {
  static char repetitions[] = "--benchmark_repetitions=5";
  std::vector<char*> args{argv[0], repetitions};
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--data") && i + 1 < argc)
      dir = argv[++i];
    else
      args.push_back(argv[i]);
  }
  args.push_back(nullptr);
  return args;
}

}  // namespace

int main(int argc, char** argv) {
  std::string dir = IVIE_SHARED_DATA;
  std::vector<char*> args = with_default_flags(argc, argv, dir);
  int count = static_cast<int>(args.size()) - 1;
  benchmark::Initialize(&count, args.data());
  if (benchmark::ReportUnrecognizedArguments(count, args.data())) return 1;

  std::vector<std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(dir)) files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  for (const auto& f : files) {
    const std::string file = std::filesystem::path(f).filename().string();
    try {
      const ivie::VolumeInfo info = ivie::probe_volume(f);
      add("volume_load/probe/" + file, benchmark::kMicrosecond, info, false,
          [f] { benchmark::DoNotOptimize(ivie::probe_volume(f)); });
      add("volume_load/load/" + file, benchmark::kMillisecond, info, true,
          [f] { benchmark::DoNotOptimize(ivie::load_volume(f)); });
    } catch (const ivie::UserError& e) {
      // Not a volume the loader reads (README, checksums, .slc, .npz): stderr, so that
      // --benchmark_format=json on stdout stays valid.
      std::fprintf(stderr, "skipped %s: %s\n", file.c_str(), e.what());
    }
  }
  add("volume_load/make_demo_volume", benchmark::kMillisecond,
      ivie::describe_volume(ivie::make_demo_volume(), "demo"), true,
      [] { benchmark::DoNotOptimize(ivie::make_demo_volume()); });
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
