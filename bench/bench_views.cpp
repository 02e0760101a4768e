// bench_views: Google Benchmark cases for what issue 11's views cost per frame or request: the
// burned-in overlay (scale bar, axes, box) at 512^2, a 512^2 slice view of the embryo, the
// default channels (percentile contrast) of the two-channel dna stack, and the boundary
// histogram's proposals on the embryo and the MRI head. Depends on: renderer/{overlay,slice,
// display,filters,volume}, Google Benchmark; the shared data (cases without it are skipped).
#include <benchmark/benchmark.h>

#include <filesystem>
#include <map>
#include <optional>
#include <string>

#include "protocol/display/defaults.h"
#include "renderer/filters/boundary.h"
#include "renderer/orthoview/orthoview.h"
#include "renderer/overlay/overlay.h"
#include "renderer/volume/load.h"

namespace {

using namespace ivie;

// A shared-data volume loaded once, or nothing when the file is absent.
const Volume* shared(const std::string& name) {
  static std::map<std::string, std::optional<Volume>> cache;
  auto [it, fresh] = cache.try_emplace(name);
  const std::string path = std::string(IVIE_SHARED_DATA) + "/" + name;
  if (fresh && std::filesystem::exists(path)) it->second = load_volume(path);
  return it->second ? &*it->second : nullptr;
}

void overlay_512(benchmark::State& state) {
  Image image(512, 512);
  const Box box{{0, 0, 0}, {67, 66, 22}};
  const Camera camera = orbit_camera(box, 30, 20, 1);
  for (auto _ : state) overlay::draw(image, camera, box, "µm", {true, true, true});
}

void slice_512(benchmark::State& state) {
  const Volume* v = shared("embryo.nrrd");
  if (!v) return state.SkipWithError("embryo.nrrd absent");
  const ColorMap map{{{0, 1, 1, 1, 0}, {100, 1, 1, 1, 1}}};
  const PointMap identity;
  const std::vector<ChannelView> views{{&v->channel(0), &map, &identity}};
  for (auto _ : state) benchmark::DoNotOptimize(orthoview::render_slice(views, 2, 128, 512, 512));
}

void default_channels_dna(benchmark::State& state) {
  const Volume* v = shared("xyzc_16bit__dna_conf_wf.tif");
  if (!v) return state.SkipWithError("dna stack absent");
  // percentile_range itself: default_channels() remembers it per field.
  for (auto _ : state)
    for (int c = 0; c < 2; ++c) benchmark::DoNotOptimize(display::percentile_range(v->channel(c)));
}

void boundary(benchmark::State& state, const char* name) {
  const Volume* v = shared(name);
  if (!v) return state.SkipWithError("volume absent");
  filters::BoundaryHistogram h;
  for (auto _ : state) h = filters::boundary_histogram(v->channel(0), {});
  std::string top;
  for (std::size_t i = 0; i < std::min<std::size_t>(3, h.iso_values.size()); ++i)
    top += (i ? ", " : "iso ") + std::to_string(h.iso_values[i].value).substr(0, 5);
  state.SetLabel(top);
}

}  // namespace

BENCHMARK(overlay_512)->Unit(benchmark::kMillisecond);
BENCHMARK(slice_512)->Unit(benchmark::kMillisecond);
BENCHMARK(default_channels_dna)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(boundary, embryo, "embryo.nrrd")->Unit(benchmark::kMillisecond)->Iterations(1);
BENCHMARK_CAPTURE(boundary, mri_head, "xyz_8bit_calibrated_anisotropic__mri_head.tif")
    ->Unit(benchmark::kMillisecond)
    ->Iterations(3);
BENCHMARK_MAIN();
