// slices3d against slices2d at 512x512 on a 256x256x64 synthetic fluorescence volume: median
// frame time (wall and process CPU) over views and PSNR against the reference; prints a table
// and CSV. Depends on: renderer/{slices3d,slices2d,reference,metrics,gl,volume}.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "renderer/core/errors.h"
#include "renderer/metrics/metrics.h"
#include "renderer/reference/reference.h"
#include "renderer/slices2d/slices2d.h"
#include "renderer/slices3d/slices3d.h"
#include "renderer/volume/synthetic.h"

namespace {

using namespace ivie;

// CPU time of the whole process (llvmpipe's threads included), in ms: on a shared machine wall
// time also measures the neighbours.
double cpu_ms() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) * 1e3 + static_cast<double>(t.tv_nsec) * 1e-6;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  const int frames = argc > 1 ? std::max(1, std::atoi(argv[1])) : 7;
  try {
    gl::Context context = gl::Context::create();
    const auto field = synthetic_fluorescence({256, 256, 64}, {1, 1, 1}, 4000.0);
    const RenderInput in{field, nullptr};
    Slices3dRenderer s3(context);
    Slices2dRenderer s2(context);
    ReferenceRenderer ref;
    std::printf("512x512, synthetic fluorescence 256x256x64 uint16, %s, median of %d frames\n",
                context.renderer().c_str(), frames);
    std::printf("%-9s %5s %7s %8s %8s %8s\n", "method", "view", "slices", "wall_ms", "cpu_ms",
                "psnr_dB");
    std::string csv = "method,view,slices,wall_ms,cpu_ms,psnr_db\n";
    for (double az : {0.0, 30.0, 45.0}) {
      RenderParams p;
      p.camera =
          orbit_camera(render_box(*field), az, az == 0 ? 0 : 20, 1.0, Projection::perspective);
      p.colormap.points = {
          {400, 0, 0, 0, 0}, {2000, 1.0, 0.6, 0.2, 0.15}, {4000, 0.3, 0.8, 1.0, 0.5}};
      const Image truth = ref.render(in, p).image;
      // slices3d at its default (one plane per unit of depth) and at slices2d's plane count.
      const std::pair<Renderer*, int> runs[] = {{&s3, 0}, {&s3, 64}, {&s2, 0}};
      for (const auto& [r, slices] : runs) {
        p.slices = slices;
        RenderResult last = r->render(in, p);  // uploads the field's textures once
        std::vector<double> wall, cpu;
        for (int i = 0; i < frames; ++i) {
          const double c0 = cpu_ms();
          const auto t0 = std::chrono::steady_clock::now();
          last = r->render(in, p);
          wall.push_back(
              std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0)
                  .count());
          cpu.push_back(cpu_ms() - c0);
        }
        const double db = metrics::psnr(last.image, truth);
        std::printf("%-9s %5.0f %7d %8.1f %8.1f %8.2f\n", r->method().c_str(), az, last.slices,
                    median(wall), median(cpu), db);
        char line[160];
        std::snprintf(line, sizeof line, "%s,%.0f,%d,%.2f,%.2f,%.2f\n", r->method().c_str(), az,
                      last.slices, median(wall), median(cpu), db);
        csv += line;
      }
    }
    std::printf("\n%s", csv.c_str());
  } catch (const UserError& e) {
    std::fprintf(stderr, "bench_slices3d: %s\n", e.what());
    return 1;
  }
  return 0;
}
