// Frame times of slices2d at 512x512 on embryo.nrrd (256^3) and on its central 64 slices
// (256x256x64), full quality and fewer slices; prints a table and CSV. Depends on: slices2d,
// renderer/volume (loader), renderer/imageio (optional PNGs).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <string>
#include <vector>

#include "renderer/imageio/imageio.h"
#include "renderer/slices2d/slices2d.h"
#include "renderer/volume/load.h"

namespace {

using namespace ivie;

// CPU time of the whole process (llvmpipe's render threads included), in ms: on a shared machine
// wall time measures the neighbours too, this measures the frame's work.
double cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e3 + static_cast<double>(t.tv_nsec) * 1e-6;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

// Layers [first, first + count) of z.
std::shared_ptr<const Field> crop_z(const Field& f, std::int64_t first, std::int64_t count) {
  Field out = make_field({f.dims[0], f.dims[1], count}, f.spacing, f.type);
  const auto layer = static_cast<std::size_t>(f.dims[0] * f.dims[1]) * sample_size(f.type);
  std::memcpy(out.bytes.data(), f.bytes.data() + static_cast<std::size_t>(first) * layer,
              out.bytes.size());
  finish_field(out);
  return std::make_shared<const Field>(std::move(out));
}

// RGBA32F against RGBA16F accumulation: the centre pixel of a constant slab 256 units thick seen
// along its axis, against the exact 255 (1 - (1 - a)^256).
void precision_table(gl::Context& context) {
  Field f = make_field({32, 32, 257}, {1, 1, 1}, SampleType::uint8);
  std::fill(f.bytes.begin(), f.bytes.end(), std::byte{100});
  finish_field(f);
  const auto slab = std::make_shared<const Field>(std::move(f));
  RenderParams p;
  p.width = p.height = 32;
  p.camera.center = {15.5, 15.5, 128};
  p.camera.eye = {15.5, 15.5, 1000};
  p.camera.projection = Projection::orthographic;
  p.camera.parallel_scale = 10;
  std::printf("\nprecision: centre pixel of a constant slab 256 units thick (8-bit)\n");
  std::printf("%10s %7s %8s %8s %8s\n", "a/unit", "slices", "exact", "RGBA32F", "RGBA16F");
  for (double a : {1e-4, 1e-3, 1e-2})
    for (int slices : {256, 1024, 4096}) {
      p.colormap.points = {{0, 1, 1, 1, a}};
      p.slices = slices;
      int got[2];
      for (int half = 0; half < 2; ++half) {
        Slices2dOptions options;
        options.half_float = half == 1;
        Slices2dRenderer renderer(context, options);
        got[half] = renderer.render({slab, nullptr}, p).image.pixel(16, 16)[0];
      }
      std::printf("%10g %7d %8.2f %8d %8d\n", a, slices, 255.0 * (1 - std::pow(1 - a, 256.0)),
                  got[0], got[1]);
    }
}

struct Args {
  std::string data = IVIE_SHARED_DATA;
  std::string gl = "auto";
  int frames = 9;
  int size = 512;
  bool quick = false;   // only the 256x256x64 composite cases in RGBA32F
  std::string png_dir;  // empty: no images
};

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string k = argv[i], v = argv[i + 1];
    if (k == "--data")
      a.data = v;
    else if (k == "--gl")
      a.gl = v;
    else if (k == "--frames")
      a.frames = std::stoi(v);
    else if (k == "--size")
      a.size = std::stoi(v);
    else if (k == "--png")
      a.png_dir = v;
    else if (k == "--quick")
      a.quick = v == "1";
    else
      std::fprintf(stderr, "unknown flag %s\n", k.c_str()), std::exit(2);
  }
  return a;
}

}  // namespace

int main(int argc, char** argv) {
  const Args args = parse(argc, argv);
  const Volume embryo = load_volume(args.data + "/embryo.nrrd");
  const auto full = embryo.channels.at(0);
  const auto slab = crop_z(*full, 96, 64);
  gl::Context context = gl::Context::create(gl::parse_backend(args.gl));
  std::printf("GL: %s | %s (%s)\n", context.renderer().c_str(), context.version().c_str(),
              gl::to_string(context.backend()));

  struct Case {
    const char* volume;
    std::shared_ptr<const Field> field;
    int slices;  // 0: full quality
    bool half_float;
    Mode mode;
  };
  std::vector<Case> cases;
  for (bool half : {false, true})
    for (auto [name, f] : {std::pair{"256x256x64", slab}, std::pair{"256^3", full}})
      for (int slices : {0, static_cast<int>(f->dims[2] / 4), static_cast<int>(f->dims[2] * 2)})
        cases.push_back({name, f, slices, half, Mode::composite});
  cases.push_back({"256x256x64", slab, 0, false, Mode::mip});
  cases.push_back({"256^3", full, 0, false, Mode::mip});
  if (args.quick)
    std::erase_if(cases, [&](const Case& c) {
      return c.half_float || c.field != slab || c.mode != Mode::composite;
    });

  RenderParams p;
  p.width = p.height = args.size;
  // A typical exploration map for this embryo (values 0..197): background transparent,
  // soft tissue faint, dense tissue bright.
  p.colormap.points = {{30, 0, 0, 0, 0}, {70, 0.9, 0.5, 0.3, 0.04}, {197, 1, 1, 0.9, 0.4}};
  std::printf("\n%-11s %-9s %6s %6s %6s %10s %10s %10s %10s %10s\n", "volume", "mode", "accum",
              "slices", "rects", "median ms", "min ms", "cpu ms", "readback", "first ms");
  std::vector<std::string> csv{
      "volume,mode,accumulation,slices,rectangles,median_ms,min_ms,cpu_ms,readback_ms,first_ms"};
  for (const Case& c : cases) {
    Slices2dOptions options;
    options.half_float = c.half_float;
    Slices2dRenderer renderer(context, options);
    p.slices = c.slices;
    p.mode = c.mode;
    std::vector<double> times, readback, cpu;
    double first = 0;
    int slices = 0, rectangles = 0;
    // An orbit, as a user drags: every frame a new view (azimuth 10..37 keeps the z stack).
    for (int i = 0; i <= args.frames; ++i) {
      p.camera = orbit_camera(c.field->box(), 10 + 3 * i, 20, 1.0);
      const double cpu_start = cpu_ms();
      const RenderResult r = renderer.render({c.field, nullptr}, p);
      const double cpu_used = cpu_ms() - cpu_start;
      slices = r.slices;
      rectangles = renderer.stats().rectangles;
      if (i == 0) {
        first = r.render_ms;  // uploads the stack and compiles the shaders
        if (!args.png_dir.empty())
          imageio::write_image(args.png_dir + "/slices2d_" + c.volume + "_" + to_string(c.mode) +
                                   "_" + std::to_string(slices) + ".png",
                               r.image);
        continue;
      }
      times.push_back(r.render_ms);
      cpu.push_back(cpu_used);
      readback.push_back(r.readback_ms);
    }
    const char* acc = c.half_float ? "16F" : "32F";
    const double fastest = *std::min_element(times.begin(), times.end());
    std::printf("%-11s %-9s %6s %6d %6d %10.1f %10.1f %10.1f %10.2f %10.1f\n", c.volume,
                to_string(c.mode), acc, slices, rectangles, median(times), fastest, median(cpu),
                median(readback), first);
    char line[256];
    std::snprintf(line, sizeof line, "%s,%s,%s,%d,%d,%.2f,%.2f,%.2f,%.3f,%.1f", c.volume,
                  to_string(c.mode), acc, slices, rectangles, median(times), fastest, median(cpu),
                  median(readback), first);
    csv.emplace_back(line);
  }
  std::printf("\nCSV\n");
  for (const std::string& l : csv) std::printf("%s\n", l.c_str());
  precision_table(context);
}
