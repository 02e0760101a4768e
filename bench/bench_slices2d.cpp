// slices2d benchmark (issue 2): median frame time and error against the reference ray caster for
// several slice counts, on embryo.nrrd (256^3) and a 256x256x64 synthetic fluorescence cell at
// 512^2. Prints a table and the GL renderer; writes CSV. Reference images are cached as PNGs keyed
// by a hash of the scene. Depends on: renderer/{slices2d,gl,reference,metrics,imageio,volume}.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "renderer/core/errors.h"
#include "renderer/gl/context.h"
#include "renderer/imageio/imageio.h"
#include "renderer/metrics/metrics.h"
#include "renderer/reference/reference.h"
#include "renderer/slices2d/slices2d.h"
#include "renderer/volume/demo.h"
#include "renderer/volume/load.h"

namespace fs = std::filesystem;
using namespace ivie;

namespace {

struct Options {
  std::string data = IVIE_SHARED_DATA;
  std::string cache = IVIE_BENCH_CACHE;
  std::string csv = "bench_slices2d.csv";
  std::string gl = "auto";
  int size = 512;
  int repeat = 7;
};

struct BenchScene {
  std::string name;
  std::shared_ptr<const Field> field;
  RenderParams params;
};

// FNV-1a over bytes: a content hash for the reference cache (not cryptographic, not needed).
struct Hash {
  std::uint64_t h = 1469598103934665603ull;
  void bytes(const void* p, std::size_t n) {
    for (std::size_t i = 0; i < n; ++i) h = (h ^ static_cast<const std::uint8_t*>(p)[i]) * 1099511628211ull;
  }
  template <class T>
  void value(const T& v) {
    bytes(&v, sizeof v);
  }
};

// Everything the reference image depends on: the samples, the grid, the view and the transfer.
std::string scene_key(const BenchScene& s) {
  Hash h;
  const Field& f = *s.field;
  h.bytes(f.bytes.data(), f.bytes.size());
  h.value(f.dims);
  h.value(f.spacing);
  h.value(f.type);
  const RenderParams& p = s.params;
  h.value(p.camera.eye), h.value(p.camera.center), h.value(p.camera.up), h.value(p.camera.projection);
  h.value(p.camera.fov_y_deg), h.value(p.camera.parallel_scale);
  for (const auto& pt : p.colormap.points) h.value(pt);
  h.value(p.mode), h.value(p.step), h.value(p.background), h.value(p.width), h.value(p.height);
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h.h));
  return s.name + "_" + buf;
}

// The reference image of a scene: from the cache, or rendered (slow) and cached.
Image reference_image(const BenchScene& s, const Options& o, double& ms) {
  const fs::path png = fs::path(o.cache) / (scene_key(s) + ".png");
  ms = 0;
  if (fs::exists(png)) return imageio::read_image(png.string());
  std::printf("# rendering the reference of %s (cached as %s)...\n", s.name.c_str(), png.c_str());
  std::fflush(stdout);
  const RenderResult r = ReferenceRenderer().render({s.field, nullptr}, s.params);
  ms = r.render_ms;
  fs::create_directories(o.cache);
  imageio::write_image(png.string(), r.image);
  return r.image;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::vector<BenchScene> scenes(const Options& o) {
  std::vector<BenchScene> out;
  auto params = [&](const Field& f, double az, double el, double zoom, ColorMap map) {
    RenderParams p;
    p.camera = orbit_camera(f.box(), az, el, zoom);
    p.width = p.height = o.size;
    p.colormap = std::move(map);
    return p;
  };
  const auto embryo = load_volume(o.data + "/embryo.nrrd").channels.at(0);
  out.push_back({"embryo_256^3", embryo,
                 params(*embryo, 30, 20, 1.3,
                        ColorMap{{{30, 0, 0, 0, 0}, {60, 0.9, 0.5, 0.3, 0.02}, {120, 1, 0.9, 0.8, 0.2},
                                  {197, 1, 1, 1, 0.6}}})});
  DemoOptions demo;
  demo.dims = {256, 256, 64};
  const auto cell = make_demo_volume(demo).channels.at(1);
  out.push_back({"cell_256x256x64", cell,
                 params(*cell, 25, 35, 1.5,
                        ColorMap{{{160, 0, 0, 0, 0}, {250, 0.6, 0.1, 0, 0.08}, {450, 1, 0.6, 0.1, 0.4},
                                  {900, 1, 1, 0.7, 0.9}}})});
  return out;
}

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) throw UserError("usage", a, "usage: bench_slices2d [--data DIR] [--cache DIR] [--csv FILE] "
                                                   "[--gl NAME] [--size N] [--repeat N]");
    const std::string v = argv[++i];
    if (a == "--data") o.data = v;
    else if (a == "--cache") o.cache = v;
    else if (a == "--csv") o.csv = v;
    else if (a == "--gl") o.gl = v;
    else if (a == "--size") o.size = std::stoi(v);
    else if (a == "--repeat") o.repeat = std::max(1, std::stoi(v));
    else throw UserError("usage", a, "unknown option " + a);
  }
  return o;
}

int run(const Options& o) {
  gl::Context context = gl::Context::create(gl::parse_backend(o.gl));
  Slices2dRenderer renderer(context);
  std::printf("# GL renderer: %s (%s)\n", context.renderer().c_str(), gl::to_string(context.backend()));
  std::printf("# image %dx%d, median of %d frames after one warm-up (stack upload)\n", o.size, o.size, o.repeat);
  std::ofstream csv(o.csv);
  csv << "volume,slices,axis,median_ms,first_ms,psnr_db,ssim,max_err,gl_renderer\n";
  std::printf("%-18s %7s %5s %10s %10s %9s %7s %7s\n", "volume", "slices", "axis", "median ms", "first ms",
              "PSNR dB", "SSIM", "maxerr");
  for (const BenchScene& s : scenes(o)) {
    double ref_ms = 0;
    const Image ref = reference_image(s, o, ref_ms);
    if (ref_ms > 0) std::printf("# reference %s: %.0f ms\n", s.name.c_str(), ref_ms);
    for (int slices : {16, 32, 64, 128, 256, 512}) {
      RenderParams p = s.params;
      p.slices = slices;
      const RenderResult first = renderer.render({s.field, nullptr}, p);
      std::vector<double> times;
      RenderResult r;
      for (int i = 0; i < o.repeat; ++i) {
        r = renderer.render({s.field, nullptr}, p);
        times.push_back(r.render_ms);
      }
      const double psnr = metrics::psnr(ref, r.image), ssim = metrics::ssim(ref, r.image);
      const int maxerr = metrics::max_abs_error(ref, r.image);
      const int axis = renderer.stats().axis;
      std::printf("%-18s %7d %5d %10.2f %10.2f %9.2f %7.4f %7d\n", s.name.c_str(), r.slices, axis, median(times),
                  first.render_ms, psnr, ssim, maxerr);
      csv << s.name << ',' << r.slices << ',' << axis << ',' << median(times) << ',' << first.render_ms << ','
          << psnr << ',' << ssim << ',' << maxerr << ",\"" << context.renderer() << "\"\n";
    }
  }
  std::printf("# CSV: %s\n", o.csv.c_str());
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(parse(argc, argv));
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_slices2d: %s\n", e.what());
    return 2;
  }
}
