// The methods benchmark (issue 6): every method x quality setting on real and synthetic
// fluorescence scenes, median render and frame (render + JPEG) times against the error to the
// cached reference image; a table on stdout and a CSV for bench/plot_methods.py; --export-peer
// writes each scene for bench/vtk_peer.py. Depends on: renderer/{reference,shearwarp,slices2d,raycast,gl,
// metrics,imageio,volume}, nlohmann-json.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "renderer/autoselect/autoselect.h"
#include "renderer/core/errors.h"
#include "renderer/gl/context.h"
#include "renderer/imageio/imageio.h"
#include "renderer/metrics/metrics.h"
#include "renderer/raycast/raycast.h"
#include "renderer/reference/reference.h"
#include "renderer/reference/synthetic.h"
#include "renderer/shearwarp/shearwarp.h"
#include "renderer/slices2d/slices2d.h"
#include "renderer/volume/load.h"

namespace fs = std::filesystem;
using namespace ivie;

namespace {

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

struct Options {
  std::string data = IVIE_SHARED_DATA;
  std::string cache;
  std::string csv = "bench_methods.csv";
  std::string only_scene, only_method, only_look;
  std::string peer_dir;  // --export-peer: volumes, scenes and reference images for vtk_peer.py
  int size = 512;
  int reps = 5;
  bool quick = false;
  bool no_gl = false;
  bool calibrate = false;  // --calibrate: only render.method "auto"'s calibration, printed
  bool skipping = false;   // --skipping: each skipping technique on and off, sparse map
};

struct Scene {
  std::string name;
  std::shared_ptr<const Field> field;
};

// The synthetic fluorescence stack of reference/synthetic.h, in 8 bits (values 0..255).
std::shared_ptr<const Field> fluorescence8(Dims dims) {
  const auto f16 = synthetic_fluorescence(dims, {1, 1, 2}, 250.0, 7);
  Field f = make_field(dims, f16->spacing, SampleType::uint8);
  const auto in = f16->samples<std::uint16_t>();
  auto out = f.samples_mut<std::uint8_t>();
  for (std::size_t i = 0; i < in.size(); ++i) out[i] = static_cast<std::uint8_t>(std::min<int>(in[i], 255));
  finish_field(f);
  return std::make_shared<const Field>(std::move(f));
}

std::vector<Scene> make_scenes(const Options& o) {
  std::vector<Scene> s;
  s.push_back({"fluo256x256x64", fluorescence8({256, 256, 64})});
  if (!o.quick) s.push_back({"fluo512x512x64", fluorescence8({512, 512, 64})});
  const std::vector<std::string> files =
      o.quick ? std::vector<std::string>{"nuclear_envelope_drosophila.nrrd"}
              : std::vector<std::string>{"dna_confocal.nrrd", "nuclear_envelope_drosophila.nrrd",
                                         "xyz_calibrated_16bit__golgi_bfa.tif",
                                         "xyz_8bit_calibrated_anisotropic__mri_head.tif", "embryo.nrrd"};
  for (const auto& name : files) {
    const fs::path path = fs::path(o.data) / name;
    if (!fs::exists(path)) {
      std::fprintf(stderr, "skipping %s: not found\n", path.c_str());
      continue;
    }
    Volume v = load_volume(path.string());
    s.push_back({fs::path(name).stem().string(), v.channels.at(0)});
  }
  return s;
}

// The value below which a fraction q of the samples lie.
double quantile(const Field& f, double q) {
  std::vector<double> v;
  const std::int64_t n = f.voxel_count(), stride = std::max<std::int64_t>(1, n / 200000);
  for (std::int64_t i = 0; i < n; i += stride) {
    const std::int64_t x = i % f.dims[0], y = (i / f.dims[0]) % f.dims[1], z = i / (f.dims[0] * f.dims[1]);
    v.push_back(f.at(x, y, z));
  }
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

struct Look {
  std::string name;
  ColorMap map;
};

// Sparse: only the brightest few percent of voxels are visible (fluorescence as usually viewed);
// dense: nearly everything is semi-transparent (the worst case for skipping).
std::vector<Look> make_looks(const Field& f) {
  const double top = f.range[1];
  const double p95 = quantile(f, 0.95), p30 = quantile(f, 0.30), p70 = quantile(f, 0.70);
  const double hi = std::max(p95 + 1, 0.5 * (p95 + top));
  std::vector<Look> looks(2);
  looks[0].name = "sparse";
  looks[0].map.points = {{p95, 0, 0, 0, 0}, {hi, 1.0, 0.7, 0.2, 0.3}, {std::max(top, hi + 1), 1, 1, 0.8, 0.8}};
  looks[1].name = "dense";
  looks[1].map.points = {{p30, 0, 0, 0, 0}, {std::max(p70, p30 + 1), 0.2, 0.5, 1.0, 0.03},
                         {std::max(top, p70 + 2), 1, 1, 1, 0.3}};
  return looks;
}

struct ViewSpec {
  std::string name;
  double az, el;
  Projection proj;
};

std::vector<ViewSpec> make_views(bool quick) {
  if (quick) return {{"axis", 0, 0, Projection::orthographic}, {"persp", 30, 20, Projection::perspective}};
  return {{"axis", 0, 0, Projection::orthographic},
          {"az30", 30, 0, Projection::orthographic},
          {"az45", 45, 0, Projection::orthographic},
          {"oblique", 37, 28, Projection::orthographic},
          {"persp", 30, 20, Projection::perspective}};
}

// One method at one quality setting.
struct Setting {
  std::string method, quality;
  bool motion = false;  // a motion-frame setting (judged against the 30 dB target)
  std::function<RenderResult(const RenderInput&, RenderParams)> render;
};

std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ull;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ull;
  return h;
}

// The reference image of a scene, from the cache when it was made before.
Image reference_image(const Options& o, const std::string& key, const RenderInput& in, const RenderParams& p,
                      double& ms) {
  fs::create_directories(o.cache);
  char name[32];
  std::snprintf(name, sizeof name, "%016llx", static_cast<unsigned long long>(fnv1a(key)));
  const fs::path png = fs::path(o.cache) / (std::string(name) + ".png");
  const fs::path txt = fs::path(o.cache) / (std::string(name) + ".txt");
  if (fs::exists(png) && fs::exists(txt)) {
    std::ifstream t(txt);
    std::string stored;
    std::getline(t, stored);
    double stored_ms = 0;
    t >> stored_ms;
    if (stored == key) {
      ms = stored_ms;
      return imageio::read_image(png.string());
    }
  }
  ReferenceRenderer ref;
  const auto t0 = Clock::now();
  Image img = ref.render(in, p).image;
  ms = ms_since(t0);
  imageio::write_image(png.string(), img);
  std::ofstream(txt) << key << "\n" << ms << "\n";
  return img;
}

std::vector<Setting> make_settings(gl::Context* gl, std::unique_ptr<Slices2dRenderer>& s2d,
                                   std::unique_ptr<RaycastRenderer>& rc) {
  std::vector<Setting> s;
  auto sw = std::make_shared<ShearWarpRenderer>();
  struct Q {
    const char* name;
    double oversample;
    double planes;  // planes per unit distance along the principal axis
    bool motion;
  };
  for (const Q& q : {Q{"auto-p2", 0.0, 2, false}, Q{"auto-p1", 0.0, 1, false}, Q{"f2-p2", 2.0, 2, false},
                     Q{"f1.5-p2", 1.5, 2, false}, Q{"f1-p2", 1.0, 2, false},
                     Q{"f1-p1", 1.0, 1, false}, Q{"f1-p0.5", 1.0, 0.5, true}, Q{"f0.75-p0.5", 0.75, 0.5, true},
                     Q{"f0.5-p0.5", 0.5, 0.5, true}, Q{"f1-p0.75", 1.0, 0.75, true},
                     Q{"f0.5-p0.75", 0.5, 0.75, true}}) {
    s.push_back({"shearwarp", q.name, q.motion, [sw, q](const RenderInput& in, const RenderParams& p) {
                   ShearWarpOptions opt;
                   opt.oversample = q.oversample;
                   opt.plane_factor = q.planes;
                   sw->set_options(opt);
                   return sw->render(in, p);
                 }});
  }
  for (double step : {1.0, 2.0}) {
    auto ref = std::make_shared<ReferenceRenderer>();
    s.push_back({"reference", "step" + std::to_string(static_cast<int>(step)), false,
                 [ref, step](const RenderInput& in, RenderParams p) {
                   p.step = step;
                   return ref->render(in, p);
                 }});
  }
  if (gl) {
    s2d = std::make_unique<Slices2dRenderer>(*gl);
    Slices2dRenderer* r = s2d.get();
    s.push_back({"slices2d", "default", false, [r](const RenderInput& in, const RenderParams& p) { return r->render(in, p); }});
    rc = std::make_unique<RaycastRenderer>(*gl);
    RaycastRenderer* c = rc.get();
    for (double step : {0.5, 1.0, 2.0})  // sample distance in units; 0.5 is the default
      s.push_back({"raycast", "step" + std::to_string(step).substr(0, 3), step > 0.5,
                   [c, step](const RenderInput& in, RenderParams p) {
                     p.step = step;
                     return c->render(in, p);
                   }});
  }
  return s;
}

// The field as NRRD (raw, little-endian, x fastest: CONTRACT.md's layout) for a peer renderer.
void write_nrrd(const fs::path& path, const Field& f) {
  const char* type = f.type == SampleType::uint8 ? "uint8" : f.type == SampleType::uint16 ? "uint16" : "float";
  std::ofstream out(path, std::ios::binary);
  out << "NRRD0004\ntype: " << type << "\ndimension: 3\nsizes: " << f.dims[0] << " " << f.dims[1] << " "
      << f.dims[2] << "\nspacings: " << f.spacing[0] << " " << f.spacing[1] << " " << f.spacing[2]
      << "\nendian: little\nencoding: raw\n\n";
  out.write(reinterpret_cast<const char*>(f.bytes.data()), static_cast<std::streamsize>(f.bytes.size()));
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

// One case for bench/vtk_peer.py: the volume, the orbit view, the colour map and the reference.
void export_peer_case(const Options& o, const std::string& scene, const Field& f, const std::string& look,
                      const ViewSpec& vs, const ColorMap& map, const Image& ref) {
  fs::create_directories(o.peer_dir);
  const fs::path volume = fs::path(o.peer_dir) / (scene + ".nrrd");
  if (!fs::exists(volume)) write_nrrd(volume, f);
  const std::string name = scene + "_" + look + "_" + vs.name;
  imageio::write_image((fs::path(o.peer_dir) / (name + "_reference.png")).string(), ref);
  nlohmann::json j;
  j["case"] = name;
  j["scene"] = scene, j["look"] = look, j["view"] = vs.name;
  j["volume"] = volume.filename().string();
  j["dims"] = f.dims, j["spacing"] = f.spacing, j["unit"] = f.unit();
  j["camera"] = {{"azimuth_deg", vs.az}, {"elevation_deg", vs.el}, {"zoom", 1.0},
                 {"projection", vs.proj == Projection::perspective ? "perspective" : "orthographic"}};
  j["colormap"] = map.points;
  j["width"] = o.size, j["height"] = o.size;
  j["reference"] = name + "_reference.png";
  std::ofstream(fs::path(o.peer_dir) / (name + ".json")) << j.dump(1) << "\n";
}

// render.method "auto": a fresh calibration with the default options, as a table; the choice.
int print_calibration(gl::Context* gl) {
  const auto t0 = Clock::now();
  autoselect::CalibrationOptions options;
  if (gl) options.methods.push_back("raycast");  // the library's default leaves it to the caller
  const autoselect::Calibration c = autoselect::calibrate(options, gl);
  std::printf("# auto calibration on: %s (%.1f s)\n", c.machine.c_str(), ms_since(t0) / 1e3);
  std::printf("%-10s %8s %10s %8s\n", "method", "factor", "ms(views)", "psnr");
  for (const auto& m : c.measurements)
    std::printf("%-10s %8.2f %10.2f %8.2f\n", m.setting.method.c_str(), m.setting.slice_factor, m.ms, m.psnr_db);
  std::printf("# still (>= %g dB): %s x%.2f; motion (>= %g dB): %s x%.2f\n", c.targets.still_db,
              c.still.method.c_str(), c.still.slice_factor, c.targets.motion_db, c.motion.method.c_str(),
              c.motion.slice_factor);
  return 0;
}

// Median render ms of `render` over o.reps after a warm-up.
double median_ms(const Options& o, const std::function<void()>& render) {
  render();
  std::vector<double> ms;
  for (int i = 0; i < o.reps; ++i) {
    const auto t0 = Clock::now();
    render();
    ms.push_back(ms_since(t0));
  }
  return median(ms);
}

// Empty-space skipping and early termination, each on and off, for shear-warp and the ray caster
// on every scene under the sparse map, perspective view: the speed-up of each.
int print_skipping(const Options& o, gl::Context* gl) {
  std::printf("%-30s %-10s %9s %9s %9s %9s %7s %7s %7s\n", "scene", "method", "none_ms", "skip_ms", "term_ms",
              "both_ms", "x_skip", "x_term", "x_both");
  for (const Scene& sc : make_scenes(o)) {
    if (!o.only_scene.empty() && sc.name.find(o.only_scene) == std::string::npos) continue;
    const Field& f = *sc.field;
    const RenderInput in{sc.field, nullptr};
    RenderParams p;
    p.camera = orbit_camera(render_box(f), 30, 20, 1.0, Projection::perspective);
    p.colormap = make_looks(f).front().map;
    p.width = p.height = o.size;
    for (const char* method : {"shearwarp", "raycast"}) {
      if (std::string(method) == "raycast" && !gl) continue;
      double ms[4];
      for (int k = 0; k < 4; ++k) {
        const bool skip = k & 1, term = k & 2;
        if (std::string(method) == "shearwarp") {
          ShearWarpOptions opt;
          opt.skip_empty = skip, opt.early_termination = term;
          ShearWarpRenderer r(opt);
          ms[k] = median_ms(o, [&] { r.render(in, p); });
        } else {
          RaycastOptions opt;
          opt.skip_empty = skip, opt.early_termination = term;
          RaycastRenderer r(*gl, opt);
          ms[k] = median_ms(o, [&] { r.render(in, p); });
        }
      }
      std::printf("%-30s %-10s %9.2f %9.2f %9.2f %9.2f %7.2f %7.2f %7.2f\n", sc.name.c_str(), method, ms[0], ms[1],
                  ms[2], ms[3], ms[0] / ms[1], ms[0] / ms[2], ms[0] / ms[3]);
      std::fflush(stdout);
    }
  }
  return 0;
}

Options parse(int argc, char** argv) {
  Options o;
  const char* home = std::getenv("HOME");
  o.cache = std::string(home ? home : "/tmp") + "/.cache/ivie/bench_methods";
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) throw std::runtime_error(a + " needs a value");
      return argv[++i];
    };
    if (a == "--data") o.data = next();
    else if (a == "--cache") o.cache = next();
    else if (a == "--csv") o.csv = next();
    else if (a == "--size") o.size = std::stoi(next());
    else if (a == "--reps") o.reps = std::stoi(next());
    else if (a == "--scene") o.only_scene = next();
    else if (a == "--method") o.only_method = next();
    else if (a == "--look") o.only_look = next();
    else if (a == "--export-peer") o.peer_dir = next();
    else if (a == "--quick") o.quick = true;
    else if (a == "--no-gl") o.no_gl = true;
    else if (a == "--calibrate") o.calibrate = true;
    else if (a == "--skipping") o.skipping = true;
    else {
      std::printf(
          "usage: bench_methods [--quick] [--size N] [--reps N] [--scene SUBSTR] [--method NAME]\n"
          "                     [--look sparse|dense] [--data DIR] [--cache DIR] [--csv FILE] [--no-gl]\n"
          "                     [--export-peer DIR] [--calibrate] [--skipping]\n");
      std::exit(a == "--help" ? 0 : 2);
    }
  }
  return o;
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  std::optional<gl::Context> gl;
  if (!o.no_gl) {
    try {
      gl.emplace(gl::Context::create());
    } catch (const UserError& e) {
      std::fprintf(stderr, "no GL context, GL methods skipped: %s\n", e.what());
    }
  }
  if (o.calibrate) return print_calibration(gl ? &*gl : nullptr);
  if (o.skipping) return print_skipping(o, gl ? &*gl : nullptr);
  std::unique_ptr<Slices2dRenderer> s2d;
  std::unique_ptr<RaycastRenderer> rc;
  const std::vector<Setting> settings = make_settings(gl ? &*gl : nullptr, s2d, rc);
  std::printf("# GL renderer: %s\n", gl ? gl->renderer().c_str() : "none");
  std::printf("# image %dx%d, %d repetitions, reference cache %s\n", o.size, o.size, o.reps, o.cache.c_str());

  std::ofstream csv(o.csv);
  csv << "scene,dims,type,view,look,method,quality,motion,render_ms,frame_ms,rmse,psnr,ssim,max_abs,"
         "slices,reference_ms\n";
  std::printf("%-30s %-8s %-6s %-10s %-13s %9s %9s %7s %7s %6s %4s\n", "scene", "view", "look", "method",
              "quality", "render_ms", "frame_ms", "rmse", "psnr", "ssim", "max");
  for (const Scene& sc : make_scenes(o)) {
    if (!o.only_scene.empty() && sc.name.find(o.only_scene) == std::string::npos) continue;
    const Field& f = *sc.field;
    const RenderInput in{sc.field, nullptr};
    const std::string dims = std::to_string(f.dims[0]) + "x" + std::to_string(f.dims[1]) + "x" + std::to_string(f.dims[2]);
    for (const Look& look : make_looks(f)) {
      if (!o.only_look.empty() && look.name != o.only_look) continue;
      for (const ViewSpec& vs : make_views(o.quick)) {
        RenderParams p;
        p.camera = orbit_camera(render_box(f), vs.az, vs.el, 1.0, vs.proj);
        p.colormap = look.map;
        p.width = p.height = o.size;
        std::ostringstream key;
        key << "v1 " << sc.name << " " << dims << " " << look.name << " " << vs.name << " " << o.size;
        double ref_ms = 0;
        const Image ref = reference_image(o, key.str(), in, p, ref_ms);
        if (!o.peer_dir.empty()) export_peer_case(o, sc.name, f, look.name, vs, look.map, ref);
        for (const Setting& s : settings) {
          if (!o.only_method.empty() && s.method != o.only_method) continue;
          RenderResult r = s.render(in, p);  // warm-up: caches, uploads
          std::vector<double> render_ms, frame_ms;
          for (int i = 0; i < o.reps; ++i) {
            const auto t0 = Clock::now();
            r = s.render(in, p);
            render_ms.push_back(ms_since(t0));
            const auto jpeg = imageio::encode_jpeg(r.image, 90);
            frame_ms.push_back(ms_since(t0));
            if (jpeg.empty()) return 1;
          }
          const double rmse = metrics::rmse(r.image, ref), psnr = metrics::psnr(r.image, ref);
          const double ssim = metrics::ssim(r.image, ref);
          const int maxabs = metrics::max_abs_error(r.image, ref);
          std::printf("%-30s %-8s %-6s %-10s %-13s %9.2f %9.2f %7.3f %7.2f %6.4f %4d\n", (sc.name).c_str(),
                      vs.name.c_str(), look.name.c_str(), s.method.c_str(), s.quality.c_str(), median(render_ms),
                      median(frame_ms), rmse, psnr, ssim, maxabs);
          csv << sc.name << "," << dims << "," << to_string(f.type) << "," << vs.name << "," << look.name << ","
              << s.method << "," << s.quality << "," << (s.motion ? 1 : 0) << "," << median(render_ms) << ","
              << median(frame_ms) << "," << rmse << "," << psnr << "," << ssim << "," << maxabs << "," << r.slices
              << "," << ref_ms << "\n";
          std::fflush(stdout);
        }
      }
    }
  }
  std::printf("# CSV: %s\n", o.csv.c_str());
  return 0;
}
