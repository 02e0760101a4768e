// bench_filters: every chain operator on 256x256x64 and 512x512x64 volumes cut from the shared
// embryo volume (the paper's sizes): median time and voxels per second, checked against the
// issue's targets; writes CSV for bench/scipy_compare.py. Depends on: renderer/filters,
// renderer/volume (loader).
#include <algorithm>
#include <chrono>
#include <ctime>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <iostream>
#include <string>
#include <vector>

#include "renderer/filters/evaluator.h"
#include "renderer/filters/parallel.h"
#include "renderer/volume/load.h"

namespace {

using namespace ivie;
using nlohmann::json;

struct Case {
  const char* label;
  const char* stage;   // the stage's JSON
  double target_ms;    // for 256x256x64 (0: none)
  bool small_only;     // too slow to repeat on 512x512x64
};

const Case kCases[] = {
    {"intensity_table", R"({"op":"intensity_table","points":[[0,0],[50,10],[120,200],[255,255]]})", 0, false},
    {"window", R"({"op":"window","center":80,"width":100})", 0, false},
    {"gamma 0.5", R"({"op":"gamma","gamma":0.5})", 0, false},
    {"equalize 256", R"({"op":"equalize","bins":256})", 0, false},
    {"convolve 3", R"({"op":"convolve","size":3,"mask":[1,2,1,2,4,2,1,2,1,2,4,2,4,8,4,2,4,2,1,2,1,2,4,2,1,2,1]})", 0, false},
    {"mean 3", R"({"op":"mean","size":3})", 0, false},
    {"mean 7", R"({"op":"mean","size":7})", 0, false},
    {"gaussian 1", R"({"op":"gaussian","sigma":1})", 0, false},
    {"gaussian 2", R"({"op":"gaussian","sigma":2})", 50, false},
    {"median 3", R"({"op":"median","size":3})", 200, false},
    {"median 5", R"({"op":"median","size":5})", 0, false},
    {"median 7", R"({"op":"median","size":7})", 0, true},
    {"laplacian", R"({"op":"laplacian"})", 0, false},
    {"sharpen", R"({"op":"sharpen"})", 0, false},
    {"unsharp 2 1", R"({"op":"unsharp","gamma":2,"sigma":1})", 0, false},
    {"gradient_magnitude", R"({"op":"gradient_magnitude"})", 50, false},
    {"gradient_threshold", R"({"op":"gradient_threshold","threshold":10})", 0, false},
    {"dilate 3", R"({"op":"dilate","size":3})", 0, false},
    {"erode 3", R"({"op":"erode","size":3})", 0, false},
    {"diffusion 5", R"({"op":"diffusion","kappa":20,"iterations":5,"step":0.15})", 0, false},
    {"bleach_correction", R"({"op":"bleach_correction"})", 0, false},
};

// nx x ny x 64 slab of the embryo (z 96..159), tiled by mirroring when larger than 256.
std::shared_ptr<const Field> make_input(const Field& embryo, std::int64_t nx, std::int64_t ny) {
  Field f = make_field({nx, ny, 64}, {1, 1, 1}, SampleType::float32);
  auto out = f.samples_mut<float>();
  for (std::int64_t z = 0; z < 64; ++z)
    for (std::int64_t y = 0; y < ny; ++y)
      for (std::int64_t x = 0; x < nx; ++x) {
        const std::int64_t sx = (x / 256) % 2 ? 255 - x % 256 : x % 256, sy = (y / 256) % 2 ? 255 - y % 256 : y % 256;
        out[static_cast<std::size_t>((z * ny + y) * nx + x)] = static_cast<float>(embryo.at(sx, sy, z + 96));
      }
  finish_field(f);
  return std::make_shared<const Field>(std::move(f));
}

double cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

// Median wall time and median CPU time (all threads) of `repeats` runs. On a shared machine
// the CPU time divided by the workers estimates the wall time the machine would give alone.
std::pair<double, double> median_ms(const filters::Stage& stage, const Field& input, int repeats) {
  std::vector<double> wall, cpu;
  for (int r = 0; r < repeats; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    const double c0 = cpu_ms();
    const auto out = filters::apply_stage(stage, input);
    cpu.push_back(cpu_ms() - c0);
    wall.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count());
  }
  std::sort(wall.begin(), wall.end());
  std::sort(cpu.begin(), cpu.end());
  return {wall[wall.size() / 2], cpu[cpu.size() / 2]};
}

double ms_of(const std::function<void()>& fn) {
  const auto t0 = std::chrono::steady_clock::now();
  fn();
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

// What an edit costs through the cached evaluator on 256x256x64: a cold chain, the same chain
// again (a colour-map-only edit), a trailing point-operation edit, a late-stage edit, and a
// 16-slice slab of the cold chain (a motion frame's slices).
void integration(const std::shared_ptr<const Field>& input) {
  auto chain = filters::parse_chain(json::parse(R"([{"op":"gaussian","sigma":2},{"op":"median","size":3},
      {"op":"unsharp","gamma":2,"sigma":1},{"op":"window","center":60,"width":120}])"));
  filters::ChainEvaluator ev(std::size_t{1} << 30);
  std::printf("\nintegration (256x256x64; chain gaussian 2, median 3, unsharp, window)\n");
  std::printf("  %-44s %8.1f ms\n", "cold evaluate", ms_of([&] { ev.evaluate(chain, input); }));
  std::printf("  %-44s %8.3f ms\n", "colour-map edit (same chain again)", ms_of([&] { ev.evaluate(chain, input); }));
  chain[3].params["width"] = 80;
  std::printf("  %-44s %8.3f ms\n", "trailing point-op edit (window width)", ms_of([&] { ev.evaluate(chain, input); }));
  chain[2].params["gamma"] = 3;
  std::printf("  %-44s %8.1f ms\n", "late-stage edit (unsharp gamma)", ms_of([&] { ev.evaluate(chain, input); }));
  filters::ChainEvaluator cold(std::size_t{1} << 30);
  std::printf("  %-44s %8.1f ms\n", "slices 24..40 of the cold chain (z)",
              ms_of([&] { cold.evaluate_slices(chain, input, 2, 24, 40); }));
  std::printf("  cache: %zu entries, %.0f MB, %llu computations, %llu slab computations\n", ev.stats().entries,
              static_cast<double>(ev.stats().bytes) / (1 << 20), static_cast<unsigned long long>(ev.stats().computations),
              static_cast<unsigned long long>(cold.stats().slab_computations));
}

}  // namespace

int main(int argc, char** argv) {
  std::string csv_path = "bench_filters.csv", only;
  int repeats = 7;
  for (int i = 1; i + 1 < argc; i += 2) {
    if (!std::strcmp(argv[i], "--csv")) csv_path = argv[i + 1];
    else if (!std::strcmp(argv[i], "--repeats")) repeats = std::max(1, std::atoi(argv[i + 1]));
    else if (!std::strcmp(argv[i], "--only")) only = argv[i + 1];
  }
  const Volume embryo = load_volume(std::string(IVIE_SHARED_DATA) + "/embryo.nrrd");
  std::ofstream csv(csv_path);
  csv << "op,nx,ny,nz,median_ms,cpu_ms,mvoxels_per_s,target_ms\n";
  std::printf("bench_filters: %d worker thread(s), median of %d runs (3 for the slowest)\n", filters::worker_count(), repeats);
  std::printf("%-20s %-12s %10s %10s %10s %10s %s\n", "op", "volume", "ms", "cpu ms", "Mvox/s", "target", "");
  for (const auto size : {256, 512}) {
    const auto input = make_input(embryo.channel(0), size, size);
    for (const Case& c : kCases) {
      if (!only.empty() && std::string(c.label).find(only) == std::string::npos) continue;
      if (size == 512 && c.small_only) continue;
      const auto stage = filters::parse_chain(json::array({json::parse(c.stage)}))[0];
      filters::apply_stage(stage, *input);  // warm-up: page faults, thread start
      const bool slow = std::string(c.label).starts_with("median 5") || std::string(c.label).starts_with("median 7");
      const auto [ms, cpu] = median_ms(stage, *input, slow ? std::min(repeats, 3) : repeats);
      const double mvox = static_cast<double>(input->voxel_count()) / (ms * 1e3);
      const double target = size == 256 ? c.target_ms : 0;
      std::printf("%-20s %4dx%dx64 %10.1f %10.1f %10.1f %10s %s\n", c.label, size, size, ms, cpu, mvox,
                  target > 0 ? std::to_string(static_cast<int>(target)).c_str() : "-",
                  target > 0 ? (ms <= target ? "ok" : "MISSED") : "");
      csv << '"' << c.label << "\"," << size << ',' << size << ",64," << ms << ',' << cpu << ',' << mvox << ',' << target
          << "\n";
    }
  }
  integration(make_input(embryo.channel(0), 256, 256));
  std::printf("CSV: %s\n", csv_path.c_str());
  return 0;
}
