// bench_target (issue 19): stills drawn to an error target (renderer/target) against the oracle,
// the cheapest (method, rung, classification) meeting the target found by a search against the
// full reference image, per scene and target (30, 40, 50 dB). Prints a table and writes a CSV
// (time against error per setting, for bench/plot_target.py). Depends on: renderer/{target,
// autoselect,methods,reference,metrics,imageio,volume,gl}.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "renderer/autoselect/autoselect.h"
#include "renderer/core/clock.h"
#include "renderer/core/errors.h"
#include "renderer/gl/context.h"
#include "renderer/imageio/imageio.h"
#include "renderer/methods/methods.h"
#include "renderer/metrics/metrics.h"
#include "renderer/reference/reference.h"
#include "renderer/target/target.h"
#include "renderer/volume/load.h"
#include "renderer/volume/synthetic.h"

namespace {

using namespace ivie;
namespace fs = std::filesystem;

struct Options {
  std::string data = IVIE_SHARED_DATA;
  std::string csv = "bench_target.csv";
  std::string only;  // --scene: names containing it
  std::vector<double> targets{30, 40, 50};
  int reps = 3;
  bool quick = false;  // --quick: the 512^2 scenes only
};

struct Scene {
  std::string name;
  std::shared_ptr<const Field> field;
  RenderParams params;
};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0 : v[v.size() / 2];
}

// 256x256x64 uint8: a few balls blurred by a Gaussian profile (the first scene).
std::shared_ptr<const Field> blurred_spheres() {
  const std::vector<glm::dvec4> balls{{70, 80, 30, 28}, {170, 120, 34, 36}, {120, 190, 28, 24},
                                      {200, 200, 40, 18}, {60, 180, 20, 14}};
  return sampled_field({256, 256, 64}, {1, 1, 1}, SampleType::uint8, [&](const glm::dvec3& x) {
    double v = 0;
    for (const glm::dvec4& b : balls) {
      const double d = glm::length(x - glm::dvec3(b)) - b.w;
      v = std::max(v, 255.0 / (1.0 + std::exp(d / 3.0)));
    }
    return v;
  });
}

ColorMap ramp(double lo, double hi, double alpha) {
  ColorMap m;
  m.points = {{lo, 0, 0, 0, 0}, {hi, 1, 1, 1, alpha}};
  return m;
}

RenderParams view(const Field& f, const ColorMap& map, int w, int h, double az, double el,
                  double zoom) {
  RenderParams p;
  p.camera = orbit_camera(render_box(f), az, el, zoom, Projection::perspective);
  p.colormap = map;
  p.width = w, p.height = h;
  return p;
}

std::vector<Scene> make_scenes(const Options& o) {
  std::vector<Scene> s;
  const auto spheres = blurred_spheres();
  s.push_back({"spheres_512", spheres, view(*spheres, ramp(40, 255, 0.2), 512, 512, 30, 20, 1.0)});
  const auto fluo = synthetic_fluorescence({256, 256, 64}, {1, 1, 2}, 2000.0, 7);
  s.push_back({"fluo_512", fluo, view(*fluo, ramp(600, 2000, 0.3), 512, 512, 37, 28, 1.0)});
  const auto skeleton = binary_skeleton({128, 128, 128});
  s.push_back({"skeleton_512", skeleton, view(*skeleton, ramp(0, 255, 0.8), 512, 512, 30, 20, 1.0)});
  auto file = [&](const std::string& name) -> std::shared_ptr<const Field> {
    const fs::path path = fs::path(o.data) / name;
    if (!fs::exists(path)) {
      std::fprintf(stderr, "skipping %s: not found\n", path.c_str());
      return nullptr;
    }
    return load_volume(path.string()).channels.at(0);
  };
  if (const auto embryo = file("embryo.nrrd")) {
    s.push_back({"embryo_512", embryo, view(*embryo, ramp(40, 197, 0.1), 512, 512, 30, 20, 1.3)});
    if (!o.quick)
      s.push_back(
          {"embryo_1280x800", embryo, view(*embryo, ramp(40, 197, 0.1), 1280, 800, 30, 20, 1.3)});
  }
  if (const auto golgi = file("xyz_calibrated_16bit__golgi_bfa.tif"); golgi && !o.quick)
    s.push_back({"golgi_1280x800", golgi,
                 view(*golgi, ramp(1500, 9000, 0.4), 1280, 800, 20, 30, 1.2)});
  if (const auto mri = file("xyz_8bit_calibrated_anisotropic__mri_head.tif"))
    s.push_back({"mri_512", mri, view(*mri, ramp(30, 200, 0.05), 512, 512, 60, 10, 1.0)});
  return s;
}

struct Point {
  std::string method, classification;
  int level;
  double ms, db;
};

// What a rung is called in the table: its samples, -1 for the method's full quality, -2 and
// -4 for twice and four times its planes.
int rung(const std::string& method, int level, const Field& field) {
  const target::Ladder l = target::ladder(method, field);
  return level < l.top ? target::samples(level) : -(1 << (level - l.top));
}

const char* name_of(Classification c) {
  return c == Classification::post ? "post" : c == Classification::preintegrated ? "pre" : "default";
}

}  // namespace

int main(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&] { return i + 1 < argc ? std::string(argv[++i]) : std::string(); };
    if (a == "--csv") o.csv = next();
    else if (a == "--scene") o.only = next();
    else if (a == "--reps") o.reps = std::stoi(next());
    else if (a == "--quick") o.quick = true;
    else if (a == "--data") o.data = next();
    else {
      std::fprintf(stderr,
                   "usage: bench_target [--quick] [--scene NAME] [--reps N] [--csv FILE] "
                   "[--data DIR]\n");
      return 2;
    }
  }
  std::optional<gl::Context> gl;
  try {
    gl.emplace(gl::Context::create());
  } catch (const UserError& e) {
    std::fprintf(stderr, "no GL context, GL methods skipped: %s\n", e.what());
  }
  std::map<std::string, std::unique_ptr<Renderer>> renderers;
  auto renderer = [&](const std::string& m) -> Renderer& {
    auto& r = renderers[m];
    if (!r) r = autoselect::make_renderer(m, gl ? &*gl : nullptr);
    if (!r) throw UserError("unavailable", "render.method", m + " cannot run here");
    return *r;
  };
  ReferenceRenderer reference;
  const std::vector<std::string> candidates{"slices2d", "shearwarp", "raycast", "slices3d"};
  const double top_target = *std::max_element(o.targets.begin(), o.targets.end());

  std::ofstream csv(o.csv);
  csv << "scene,kind,method,classification,level,target,ms,psnr,estimate\n";
  std::printf("# GL renderer: %s; %d repetitions (medians)\n",
              gl ? gl->renderer().c_str() : "none", o.reps);
  std::printf("%-16s %6s %-10s %28s %34s %8s\n", "scene", "target", "method",
              "oracle (setting ms dB)", "target::draw (ms dB est rung)", "ratio");
  for (const Scene& sc : make_scenes(o)) {
    if (!o.only.empty() && sc.name.find(o.only) == std::string::npos) continue;
    const RenderInput in{sc.field, nullptr};
    const auto t0 = std::chrono::steady_clock::now();
    const Image ref = reference.render(in, sc.params).image;
    std::fprintf(stderr, "%s: reference %.0f ms\n", sc.name.c_str(), ms_since(t0));
    auto timed = [&](Renderer& r, const RenderParams& p, Image& image) {
      r.render(in, p);  // warm-up: uploads, tables
      std::vector<double> ms;
      for (int k = 0; k < o.reps; ++k) {
        const auto t = std::chrono::steady_clock::now();
        image = r.render(in, p).image;
        ms.push_back(ms_since(t));
      }
      return median(ms);
    };
    // The oracle's points: every rung of every method and classification up to the first that
    // meets the highest target (PSNR rises with the rung; the rungs above cost more).
    std::vector<Point> points;
    for (const std::string& m : candidates) {
      if (!methods::supported(m, sc.params)) continue;
      Renderer* r = nullptr;
      try {
        r = &renderer(m);
      } catch (const UserError&) {
        continue;
      }
      for (Classification c : {Classification::post, Classification::preintegrated}) {
        const target::Ladder rungs = target::ladder(m, *sc.field);
        for (int l = 0; l <= rungs.last; ++l) {
          RenderParams p = sc.params;
          p.classification = c;
          target::apply_level(m, l, in, p);
          Image image;
          const double ms = timed(*r, p, image);
          const double db = std::min(metrics::psnr(image, ref), target::kExactDb);
          points.push_back({m, name_of(c), l, ms, db});
          csv << sc.name << ",grid," << m << "," << name_of(c) << "," << l << ",," << ms << ","
              << db << ",\n";
          if (db >= top_target + 1) break;
        }
      }
    }
    for (double t : o.targets) {
      auto best = [&](const std::string& m) -> const Point* {
        const Point* b = nullptr;
        for (const Point& pt : points)
          if ((m.empty() || pt.method == m) && pt.db >= t && (!b || pt.ms < b->ms)) b = &pt;
        return b;
      };
      double fastest_ms = HUGE_VAL, fastest_db = 0;
      bool fastest_meets = false;
      std::string fastest;
      for (const std::string& m : candidates) {
        const Point* orc = best(m);
        if (!orc) continue;
        // The method's stills drawn to the target as a session draws them: a fresh search, a
        // first still that climbs, then the settled ones (timed: render and estimate).
        target::Search search;
        const target::Methods ms{renderer, [&](const std::string& x) { return sc.name + x; }};
        RenderParams p = sc.params;
        target::Drawn d;
        for (int k = 0; k < 3; ++k) d = target::draw(ms, m, reference, in, p, t, search);
        std::vector<double> times, dbs, ests, est_ms, attempts;
        for (int k = 0; k < o.reps; ++k) {
          d = target::draw(ms, m, reference, in, p, t, search);
          times.push_back(d.total_ms);
          dbs.push_back(std::min(metrics::psnr(d.result.image, ref), target::kExactDb));
          ests.push_back(d.estimate.db);
          est_ms.push_back(d.estimate.ms);
          attempts.push_back(d.attempts);
        }
        const double tm = median(times), db = *std::min_element(dbs.begin(), dbs.end());
        char setting[64];
        std::snprintf(setting, sizeof setting, "%s/%d/%s", orc->method.c_str(),
                      rung(orc->method, orc->level, *sc.field),
                      orc->classification.c_str());
        std::printf("%-16s %6.0f %-10s %18s %6.1f %5.1f %12.1f %5.1f %5.1f %s/%d %6.2f"
                    "  (estimate %.1f ms, %.0f renders)\n",
                    sc.name.c_str(), t, m.c_str(), setting, orc->ms, orc->db, tm, db, median(ests),
                    d.method.c_str(), rung(d.method, d.level, *sc.field),
                    tm / orc->ms, median(est_ms), median(attempts));
        std::fflush(stdout);
        csv << sc.name << ",target," << m << ",default," << d.level << "," << t << "," << tm
            << "," << db << "," << median(ests) << "\n";
        // auto: the fastest method whose stills meet the target (as the server's chooser
        // keeps), else the fastest.
        const bool meets = median(ests) >= t - target::Search::kGuardDb;
        if ((meets && (!fastest_meets || tm < fastest_ms)) || (!fastest_meets && tm < fastest_ms))
          fastest_ms = tm, fastest_db = db, fastest = m, fastest_meets = meets;
      }
      if (const Point* orc = best("")) {
        std::printf("%-16s %6.0f %-10s %18s %6.1f %5.1f %12.1f %5.1f %11s %6.2f\n",
                    sc.name.c_str(), t, "auto", orc->method.c_str(), orc->ms, orc->db, fastest_ms,
                    fastest_db, fastest.c_str(), fastest_ms / orc->ms);
        csv << sc.name << ",auto," << fastest << ",default,," << t << "," << fastest_ms << ","
            << fastest_db << ",\n";
      }
    }
  }
  std::printf("# CSV: %s\n", o.csv.c_str());
  return 0;
}
