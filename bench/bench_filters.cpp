// bench_filters: Google Benchmark cases for every chain operator on 256x256x64 and 512x512x64 cut
// from the shared embryo volume (the paper's sizes), the issue's targets checked on the medians,
// and what an edit costs through the cached ChainEvaluator. Depends on: renderer/filters,
// renderer/volume (loader), Google Benchmark.
#include <benchmark/benchmark.h>

#include <cstdio>
#include <map>
#include <memory>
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
  const char* stage;  // the stage's JSON
  double target_ms;   // the issue's target for 256x256x64 (0: none)
  bool small_only;    // too slow to repeat on 512x512x64
};

const Case kCases[] = {
    {"intensity_table", R"({"op":"intensity_table","points":[[0,0],[50,10],[120,200],[255,255]]})",
     0, false},
    {"window", R"({"op":"window","center":80,"width":100})", 0, false},
    {"gamma 0.5", R"({"op":"gamma","gamma":0.5})", 0, false},
    {"equalize 256", R"({"op":"equalize","bins":256})", 0, false},
    {"convolve 3",
     R"({"op":"convolve","size":3,"mask":[1,2,1,2,4,2,1,2,1,2,4,2,4,8,4,2,4,2,1,2,1,2,4,2,1,2,1]})",
     0, false},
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
        const std::int64_t sx = (x / 256) % 2 ? 255 - x % 256 : x % 256,
                           sy = (y / 256) % 2 ? 255 - y % 256 : y % 256;
        out[static_cast<std::size_t>((z * ny + y) * nx + x)] =
            static_cast<float>(embryo.at(sx, sy, z + 96));
      }
  finish_field(f);
  return std::make_shared<const Field>(std::move(f));
}

// "256x256x64": the size part of a benchmark's name.
std::string dims_name(const Field& f) {
  return std::to_string(f.dims[0]) + "x" + std::to_string(f.dims[1]) + "x" +
         std::to_string(f.dims[2]);
}

// Wall time is what a user waits for; the process CPU time (all worker threads) shows how much
// of it the shared 2-core machine gave us.
benchmark::internal::Benchmark* configure(benchmark::internal::Benchmark* b,
                                          benchmark::TimeUnit unit) {
  return b->UseRealTime()->MeasureProcessCPUTime()->DisplayAggregatesOnly(true)->Unit(unit);
}

// Medians of 5 repetitions after a warm-up (first-touch page faults and worker start stay out of
// the samples); flags given on the command line come later and win.
std::vector<char*> with_default_flags(int argc, char** argv) {
  static char repetitions[] = "--benchmark_repetitions=5",
              warm_up[] = "--benchmark_min_warmup_time=0.05";
  std::vector<char*> args{argv[0], repetitions, warm_up};
  args.insert(args.end(), argv + 1, argv + argc);
  args.push_back(nullptr);
  return args;
}

// Forwards to the default display reporter (so --benchmark_format still works) and keeps each
// benchmark's median wall time in ms, so the targets are checked on the numbers printed.
class MedianRecorder : public benchmark::BenchmarkReporter {
 public:
  MedianRecorder() : display_(benchmark::CreateDefaultDisplayReporter()) {}
  bool ReportContext(const Context& context) override { return display_->ReportContext(context); }
  void ReportRuns(const std::vector<Run>& runs) override {
    for (const Run& r : runs)
      if (r.repetitions <= 1 || (r.run_type == Run::RT_Aggregate && r.aggregate_name == "median"))
        median_ms[r.run_name.function_name] =
            r.GetAdjustedRealTime() * 1e3 / benchmark::GetTimeUnitMultiplier(r.time_unit);
    display_->ReportRuns(runs);
  }
  void Finalize() override { display_->Finalize(); }

  std::map<std::string, double> median_ms;  // by registered name

 private:
  benchmark::BenchmarkReporter* display_;  // owned by Google Benchmark (a process-wide static)
};

struct Target {
  std::string label, name;  // the operator, the registered benchmark
  double ms;
};

// One benchmark per operator and size; returns those that carry a target.
std::vector<Target> register_operators(const std::shared_ptr<const Field>& input) {
  std::vector<Target> targets;
  const bool small = input->dims[0] == 256;
  const auto voxels = input->voxel_count();
  for (const Case& c : kCases) {
    if (!small && c.small_only) continue;
    const auto stage = filters::parse_chain(json::array({json::parse(c.stage)}))[0];
    const double target = small ? c.target_ms : 0;
    const std::string name = std::string("filters/") + c.label + "/" + dims_name(*input);
    auto* b = benchmark::RegisterBenchmark(
        name.c_str(), [stage, input, voxels, target](benchmark::State& state) {
          for (auto _ : state) benchmark::DoNotOptimize(filters::apply_stage(stage, *input));
          state.SetItemsProcessed(state.iterations() * voxels);
          if (target > 0)
            state.SetLabel("target " + std::to_string(static_cast<int>(target)) + " ms");
        });
    configure(b, benchmark::kMillisecond);
    if (target > 0) targets.push_back({c.label, name, target});
  }
  return targets;
}

// Stage results computed so far (whole-volume and slab): what the cache did not save.
std::uint64_t computations(const filters::ChainEvaluator& ev) {
  const auto s = ev.stats();
  return s.computations + s.slab_computations;
}

// Times `edit(ev, chain, i)` for each iteration i on an evaluator that holds the unedited chain's
// results or, when `cold`, an empty cache (emptying it is not timed). `voxels` computed per
// iteration give the rate (0: none, only cached results are read).
template <class Edit>
void time_edits(benchmark::State& state, filters::Chain chain,
                const std::shared_ptr<const Field>& input, bool cold, std::int64_t voxels,
                const Edit& edit) {
  filters::ChainEvaluator ev(std::size_t{1} << 30);
  if (!cold) ev.evaluate(chain, input);
  const auto before = computations(ev);
  int i = 0;
  for (auto _ : state) {
    if (cold) {
      state.PauseTiming();
      ev.clear();
      state.ResumeTiming();
    }
    edit(ev, chain, ++i);
  }
  state.counters["stages_computed"] = benchmark::Counter(
      static_cast<double>(computations(ev) - before), benchmark::Counter::kAvgIterations);
  if (voxels > 0) state.SetItemsProcessed(state.iterations() * voxels);
}

// What an edit costs through the cached evaluator on 256x256x64 with the chain gaussian 2,
// median 3, unsharp, window: a cold chain, the same chain again (a colour-map-only edit), a
// trailing point-operation edit, a late-stage edit, and a 16-slice slab of the cold chain (a
// motion frame's slices). Each reports the stage results it computed per iteration.
void register_integration(const std::shared_ptr<const Field>& input) {
  using filters::Chain;
  using filters::ChainEvaluator;
  const auto chain =
      filters::parse_chain(json::parse(R"([{"op":"gaussian","sigma":2},{"op":"median","size":3},
      {"op":"unsharp","gamma":2,"sigma":1},{"op":"window","center":60,"width":120}])"));
  const auto add = [&](const char* label, benchmark::TimeUnit unit, bool cold, std::int64_t voxels,
                       auto edit) {
    const std::string name = std::string("integration/") + label + "/" + dims_name(*input);
    auto* b = benchmark::RegisterBenchmark(name.c_str(), [=](benchmark::State& state) {
      time_edits(state, chain, input, cold, voxels, edit);
    });
    configure(b, unit);
  };
  const auto evaluate = [input](ChainEvaluator& ev, const Chain& c) {
    benchmark::DoNotOptimize(ev.evaluate(c, input));
  };
  add("cold evaluate", benchmark::kMillisecond, true, input->voxel_count(),
      [=](ChainEvaluator& ev, Chain& c, int) { evaluate(ev, c); });
  add("colour-map edit (same chain again)", benchmark::kMicrosecond, false, 0,
      [=](ChainEvaluator& ev, Chain& c, int) { evaluate(ev, c); });
  add("trailing point-op edit (window width)", benchmark::kMicrosecond, false, 0,
      [=](ChainEvaluator& ev, Chain& c, int i) {
        c[3].params["width"] = i % 2 ? 80 : 120;  // an edit every iteration
        evaluate(ev, c);
      });
  add("late-stage edit (unsharp gamma)", benchmark::kMillisecond, false, input->voxel_count(),
      [=](ChainEvaluator& ev, Chain& c, int i) {
        c[2].params["gamma"] = 2 + 0.001 * i;  // a value never cached before
        evaluate(ev, c);
      });
  add("slices 24..40 of the cold chain (z)", benchmark::kMillisecond, true,
      input->dims[0] * input->dims[1] * 16, [input](ChainEvaluator& ev, const Chain& c, int) {
        benchmark::DoNotOptimize(ev.evaluate_slices(c, input, 2, 24, 40));
      });
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<char*> args = with_default_flags(argc, argv);
  int count = static_cast<int>(args.size()) - 1;
  benchmark::Initialize(&count, args.data());
  if (benchmark::ReportUnrecognizedArguments(count, args.data())) return 1;
  const Volume embryo = load_volume(std::string(IVIE_SHARED_DATA) + "/embryo.nrrd");
  const auto small = make_input(embryo.channel(0), 256, 256);
  std::vector<Target> targets = register_operators(small);
  register_operators(make_input(embryo.channel(0), 512, 512));
  register_integration(small);
  benchmark::AddCustomContext("filters::worker_count", std::to_string(filters::worker_count()));

  MedianRecorder reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  benchmark::Shutdown();
  bool header = false;
  for (const Target& t : targets) {
    const auto it = reporter.median_ms.find(t.name);
    if (it == reporter.median_ms.end()) continue;  // filtered out
    if (!header) std::printf("\ntargets (256x256x64, median wall time)\n");
    header = true;
    std::printf("  %-20s %8.1f ms  target %4.0f ms  %s\n", t.label.c_str(), it->second, t.ms,
                it->second <= t.ms ? "ok" : "MISSED");
  }
  return 0;
}
