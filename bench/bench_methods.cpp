// The methods benchmark (issue 6): every method x quality setting on real and synthetic
// fluorescence scenes, median render and frame (render + JPEG) times against the error to the
// cached reference image; a table on stdout and a CSV for bench/plot_methods.py; --export-peer
// writes each scene for bench/vtk_peer.py; --stability sweeps issue 6's stress cases against
// each method's stated bound; --suite renders issue 10's accuracy suite. Depends on: renderer/{reference,shearwarp,slices2d,slices3d,raycast,gl,
// metrics,imageio,volume}, nlohmann-json.
#include <algorithm>
#include <chrono>
#include <cmath>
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
#include "renderer/core/clock.h"
#include "renderer/core/errors.h"
#include "renderer/gl/context.h"
#include "renderer/imageio/imageio.h"
#include "renderer/methods/methods.h"
#include "renderer/metrics/metrics.h"
#include "renderer/raycast/raycast.h"
#include "renderer/reference/reference.h"
#include "renderer/shearwarp/shearwarp.h"
#include "renderer/slices2d/slices2d.h"
#include "renderer/slices3d/slices3d.h"
#include "renderer/volume/demo.h"
#include "renderer/volume/load.h"
#include "renderer/volume/synthetic.h"
#include "tests/common/accuracy_suite.h"

namespace fs = std::filesystem;
using namespace ivie;

namespace {

using Clock = std::chrono::steady_clock;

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
  bool stability = false;  // --stability: the stress cases of issue 6 against each method's bound
  bool features = false;   // --features: cost and accuracy per added channel and with shading
  bool suite = false;      // --suite: issue 10's accuracy suite, every method, against a fine reference
  std::string png_dir;     // --png DIR (with --stability): each case's reference and renders
};

struct Scene {
  std::string name;
  std::shared_ptr<const Field> field;
};

// The synthetic fluorescence stack of volume/synthetic.h, in 8 bits (values 0..255).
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
  // Issue 10's binary data: one-voxel lines of 0 and 255.
  s.push_back({"skeleton128", binary_skeleton({128, 128, 128})});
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
                                   std::unique_ptr<RaycastRenderer>& rc,
                                   std::unique_ptr<Slices3dRenderer>& s3d) {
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
  // Every method's default with the other classification (render.classification).
  auto classified = [](RenderParams p, Classification c) {
    p.classification = c;
    return p;
  };
  s.push_back({"shearwarp", "auto-p1-post", false, [sw, classified](const RenderInput& in, const RenderParams& p) {
                 sw->set_options({});
                 return sw->render(in, classified(p, Classification::post));
               }});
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
    s.push_back({"slices2d", "preintegrated", false, [r, classified](const RenderInput& in, const RenderParams& p) {
                   return r->render(in, classified(p, Classification::preintegrated));
                 }});
    s3d = std::make_unique<Slices3dRenderer>(*gl);
    Slices3dRenderer* r3 = s3d.get();
    s.push_back({"slices3d", "default", false, [r3](const RenderInput& in, const RenderParams& p) { return r3->render(in, p); }});
    rc = std::make_unique<RaycastRenderer>(*gl);
    RaycastRenderer* c = rc.get();
    for (double step : {0.5, 1.0, 2.0})  // sample distance in units; 0.5 is the default
      s.push_back({"raycast", "step" + std::to_string(step).substr(0, 3), step > 0.5,
                   [c, step](const RenderInput& in, RenderParams p) {
                     p.step = step;
                     return c->render(in, p);
                   }});
    s.push_back({"raycast", "step0.5-preintegrated", false, [c, classified](const RenderInput& in, const RenderParams& p) {
                   return c->render(in, classified(p, Classification::preintegrated));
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

// --features (issue 11): what each added channel and the headlight cost each method, and how close
// it stays to the reference, on the demo's two channels (four: each twice more, in cyan and
// yellow) at an oblique perspective view; each configuration's reference is rendered afresh.
int print_features(const Options& o, gl::Context* gl) {
  const Volume demo = make_demo_volume();
  const glm::dvec3 colours[] = {{0, 1, 0}, {1, 0, 1}, {0, 1, 1}, {1, 1, 0}};
  struct Config {
    const char* name;
    int channels;
    bool shading;
  };
  std::unique_ptr<Slices2dRenderer> s2d;
  std::unique_ptr<RaycastRenderer> rc;
  std::unique_ptr<Slices3dRenderer> s3d;
  std::vector<Setting> settings;
  for (Setting& s : make_settings(gl, s2d, rc, s3d))
    if (s.quality == "f1-p1" || s.quality == "default" || s.quality == "step0.5")
      settings.push_back(std::move(s));
  std::printf("# GL renderer: %s; demo %lldx%lldx%lld, image %dx%d, median of %d\n",
              gl ? gl->renderer().c_str() : "none", static_cast<long long>(demo.dims()[0]),
              static_cast<long long>(demo.dims()[1]), static_cast<long long>(demo.dims()[2]), o.size,
              o.size, o.reps);
  std::printf("%-20s %-10s %10s %10s %8s\n", "config", "method", "render_ms", "x_1channel", "psnr");
  std::map<std::string, double> one;  // each method's 1-channel unshaded time
  for (const Config& c : {Config{"1 channel", 1, false}, Config{"2 channels", 2, false},
                          Config{"4 channels", 4, false}, Config{"1 channel, shaded", 1, true},
                          Config{"2 channels, shaded", 2, true}}) {
    RenderInput in;
    RenderParams p;
    const Field& first = *demo.channels[0];
    p.camera = orbit_camera(render_box(first), 30, 20, 1.0, Projection::perspective);
    p.width = p.height = o.size;
    p.shading.enabled = c.shading;
    for (int k = 0; k < c.channels; ++k) {
      const auto& field = demo.channels[static_cast<std::size_t>(k % 2)];
      ChannelParams ch;
      ch.colormap = make_looks(*field).front().map;
      for (auto& point : ch.colormap.points)
        for (int j = 0; j < 3; ++j) point[1 + j] = point[4] > 0 ? colours[k][j] : 0.0;
      in.channels.push_back(field);
      p.channels.push_back(ch);
    }
    in.field = in.channels.front();
    p.colormap = p.channels.front().colormap;
    const Image ref = ReferenceRenderer().render(in, p).image;
    for (const Setting& s : settings) {
      if (!o.only_method.empty() && s.method != o.only_method) continue;
      Image image;
      double ms = 0;
      try {
        ms = median_ms(o, [&] { image = s.render(in, p).image; });
      } catch (const UserError& e) {
        std::printf("%-20s %-10s %10s (%s)\n", c.name, s.method.c_str(), "-", e.what());
        continue;
      }
      if (c.channels == 1 && !c.shading) one[s.method] = ms;
      std::printf("%-20s %-10s %10.2f %10.2f %8.2f\n", c.name, s.method.c_str(), ms,
                  ms / one[s.method], metrics::psnr(image, ref));
      std::fflush(stdout);
    }
  }
  return 0;
}

// --stability (issue 6): one stress case of the sweep, with the error bound each method states for
// it (tests/accuracy, tests/shearwarp, tests/raycast, docs/*.md); a bound < 0 = none stated.
struct StressBound {
  double min_psnr = -1;  // dB against the reference
  int max_abs = -1;      // 8-bit steps, where the test bounds the maximum instead
  const char* source = "none stated";
};

struct StressCase {
  std::string name;
  std::shared_ptr<const Field> field;
  RenderParams params;      // slices: what slices2d and shearwarp draw (0 = their default)
  double raycast_step = 0;  // the ray caster's step (0 = its default, 0.5 units)
  std::map<std::string, StressBound> bounds;  // by method
};

// Smooth Gaussian spots on a dim floor (the shape of tests/shearwarp's field), 8 bits.
std::shared_ptr<const Field> stress_spots(Dims dims) {
  const glm::dvec3 size(static_cast<double>(dims[0] - 1), static_cast<double>(dims[1] - 1),
                        static_cast<double>(std::max<std::int64_t>(dims[2] - 1, 1)));
  return sampled_field(dims, {1, 1, 1}, SampleType::uint8, [size](const glm::dvec3& x) {
    const double spots[3][4] = {
        {0.3, 0.4, 0.5, 0.18}, {0.7, 0.6, 0.4, 0.12}, {0.5, 0.25, 0.7, 0.1}};
    double v = 10;
    for (const auto& s : spots) {
      const glm::dvec3 d = x / size - glm::dvec3(s[0], s[1], s[2]);
      v += 225 * std::exp(-glm::dot(d, d) / (2 * s[3] * s[3]));
    }
    return std::min(v, 250.0);
  });
}

std::vector<StressCase> make_stress_cases(int size) {
  // A non-black background in every case: a NaN reads as 0 in the 8-bit image, so it shows as
  // black where the reference is not (the "finite" check of the methods without a float path).
  const glm::dvec3 background(0.1, 0.12, 0.16);
  const ColorMap spots_map{
      {{25, 0, 0, 0, 0}, {125, 1.0, 0.6, 0.2, 0.15}, {250, 0.3, 0.8, 1.0, 0.5}}};
  const auto spots = stress_spots({64, 56, 40});
  auto base = [&](const std::shared_ptr<const Field>& f, double az, double el, double zoom,
                  Projection proj, const ColorMap& map) {
    RenderParams p;
    p.camera = orbit_camera(f->box(), az, el, zoom, proj);
    p.colormap = map;
    p.background = background;
    p.width = p.height = size;
    return p;
  };
  // The bounds the tests state for the ordinary smooth cases: tests/accuracy AxisAndDiagonalViews
  // (slices2d 39 dB), tests/shearwarp MatchesReference* (30 dB), tests/raycast
  // MatchesReferenceOverViews (50 dB); the reference at twice its step is the ray caster's
  // sampling, so the same 50 dB.
  const std::map<std::string, StressBound> plain{
      {"slices2d", {39, -1, "accuracy AxisAndDiagonalViews"}},
      {"shearwarp", {30, -1, "shearwarp MatchesReference"}},
      {"raycast", {50, -1, "raycast MatchesReferenceOverViews"}},
      {"reference", {50, -1, "raycast's (same step 0.5)"}}};
  std::vector<StressCase> c;

  {  // Opacity 1e-4 per unit over 2048 units (tests/accuracy's field): 4096 slices, planes,
     // samples.
    const auto f = sampled_field(
        {32, 32, 2048}, {1, 1, 1}, SampleType::uint8,
        [](const glm::dvec3& x) { return 128 + 100 * std::sin(x.z / 300.0) * (x.x / 31.0); });
    RenderParams p = base(f, 0, 0, 1, Projection::orthographic,
                          {{{28, 0.2, 0.5, 1.0, 0.0}, {228, 1.0, 0.9, 0.5, 1e-4}}});
    p.camera.eye = p.camera.center + glm::dvec3(0.4, 0.3, 3000);  // nearly along z, as the test
    p.camera.parallel_scale = 15;
    p.slices = 4096;
    c.push_back({"opacity1e-4_4096",
                 f,
                 p,
                 2048.0 / 4096,
                 {{"slices2d", {-1, 1, "accuracy TinyOpacityManySlices"}},
                  {"shearwarp", {30, -1, "shearwarp SliceCountKeepsTheImage"}},
                  {"raycast", {50, -1, "raycast ExtremeStepsAndZoom"}},
                  {"reference", {50, -1, "raycast's (same step 0.5)"}}}});
  }
  // Opacity 0.999 per unit everywhere: a nearly solid box, the first samples decide.
  c.push_back({"opacity0.999",
               spots,
               base(spots, 30, 20, 1, Projection::perspective,
                    {{{0, 0.9, 0.5, 0.1, 0.999}, {255, 0.1, 0.5, 0.9, 0.999}}}),
               0,
               {{"shearwarp", {27, -1, "shearwarp ExtremeOpacitiesStayFinite"}},
                {"raycast", {45, -1, "raycast CameraInsideAndExtremes (solid)"}},
                {"reference", {45, -1, "raycast's solid (step 0.5)"}}}});
  {  // The whole uint16 range, a colour map over all of it.
    const auto f =
        sampled_field({40, 36, 32}, {1, 1, 1}, SampleType::uint16, [](const glm::dvec3& x) {
          const glm::dvec3 d = x - glm::dvec3(19.5, 17.5, 15.5);
          return 65535.0 * std::exp(-glm::dot(d, d) / 50.0) +
                 20000 * (std::sin(x.x * 0.7) * std::sin(x.y * 0.5) > 0.6);
        });
    c.push_back({"uint16_0..65535",
                 f,
                 base(f, 35, 25, 1.4, Projection::perspective,
                      {{{0, 0, 0, 0, 0}, {32767.5, 0.9, 0.4, 0.2, 0.12}, {65535, 1, 1, 0.9, 0.4}}}),
                 0,
                 {{"slices2d", {45, -1, "accuracy FullRangeSixteenBit"}},
                  {"shearwarp", {30, -1, "shearwarp SampleTypesAndPointMap"}},
                  {"raycast", {50, -1, "raycast AnisotropicAndTypes"}},
                  {"reference", {50, -1, "raycast's (same step 0.5)"}}}});
  }
  for (std::int64_t nz : {1, 2}) {  // a dimension of 1 (a slab one unit thick) and of 2, oblique
    const auto f =
        sampled_field({64, 48, nz}, {0.5, 0.5, 0.8}, SampleType::uint8, [](const glm::dvec3& x) {
          return 128 + 120 * std::sin(x.x * 0.4) * std::cos(x.y * 0.3 + x.z);
        });
    const ColorMap map{{{20, 0, 0, 0, 0}, {135, 0.9, 0.4, 0.2, 0.18}, {250, 1, 1, 0.9, 0.6}}};
    c.push_back(
        {"dimension_" + std::to_string(nz),
         f,
         base(f, 35, 20, 1.2, Projection::perspective, map),
         0,
         {{"slices2d", {nz == 1 ? 36.0 : 30.0, -1, "accuracy ThinVolumes"}},
          {"shearwarp",
           {30, -1, nz == 1 ? "shearwarp DimensionOne" : "shearwarp DimensionOne (no nz=2 test)"}},
          {"raycast",
           {40, -1, nz == 1 ? "raycast DimensionOne" : "raycast DimensionOne (no nz=2 test)"}},
          {"reference", {40, -1, "raycast's thin bound (step 0.5)"}}}});
  }
  c.push_back(
      {"view_along_z", spots, base(spots, 0, 0, 1, Projection::orthographic, spots_map), 0, plain});
  c.push_back(
      {"view_at_45", spots, base(spots, 45, 0, 1, Projection::orthographic, spots_map), 0, plain});
  const std::map<std::string, StressBound> inside{
      {"slices2d", {31, -1, "accuracy CameraInsideThePerspectiveVolume"}},
      {"shearwarp", {25, -1, "shearwarp CameraInsideTheVolume"}},
      {"raycast", {50, -1, "raycast CameraInsideAndExtremes"}},
      {"reference", {50, -1, "raycast's (same step 0.5)"}}};
  {  // The eye exactly on the box's +z face, looking in; then at the centre, looking obliquely.
    RenderParams p = base(spots, 0, 0, 1, Projection::perspective, spots_map);
    const Box b = spots->box();
    p.camera.eye = glm::dvec3(b.center().x, b.center().y, b.hi.z);
    p.camera.center = p.camera.eye - glm::dvec3(0.2, 0.1, 1.0);
    p.camera.fov_y_deg = 60;
    c.push_back({"eye_on_face", spots, p, 0, inside});
    p.camera.eye = b.center();
    p.camera.center = p.camera.eye + glm::dvec3(1, 0.3, 0.2);
    p.camera.up = {0, 0, 1};
    c.push_back({"eye_inside", spots, p, 0, inside});
  }
  // Zoom 1e-2 (orthographic: a perspective fov of 3000 degrees does not exist) and 1e3.
  c.push_back({"zoom_1e-2",
               spots,
               base(spots, 30, 20, 1e-2, Projection::orthographic, spots_map),
               0,
               {{"shearwarp", {30, -1, "shearwarp ZoomAndTinyImages"}},
                {"raycast", {40, -1, "raycast ExtremeStepsAndZoom"}},
                {"reference", {40, -1, "raycast's tiny zoom (step 0.5)"}}}});
  c.push_back({"zoom_1e3",
               spots,
               base(spots, 30, 20, 1e3, Projection::perspective, spots_map),
               0,
               {{"shearwarp", {28, -1, "shearwarp ZoomAndTinyImages (zoom 8)"}},
                {"raycast", {50, -1, "raycast ExtremeStepsAndZoom (zoom 8)"}},
                {"reference", {50, -1, "raycast's (same step 0.5)"}}}});
  {  // A bright background under a faint (1e-6 per unit) volume: almost all of it shows through.
    RenderParams p = base(spots, 30, 20, 1, Projection::perspective,
                          {{{0, 0.9, 0.5, 0.1, 1e-6}, {255, 0.1, 0.5, 0.9, 1e-6}}});
    p.background = {0.9, 0.85, 0.7};
    c.push_back({"background_faint",
                 spots,
                 p,
                 0,
                 {{"shearwarp", {30, -1, "shearwarp ExtremeOpacitiesStayFinite (faint)"}},
                  {"raycast", {50, -1, "raycast CameraInsideAndExtremes (faint)"}},
                  {"reference", {50, -1, "raycast's (same step 0.5)"}}}});
  }
  return c;
}

// Pixels that look like a lost (NaN) value: black in all three channels where the reference is
// more than 8 steps from black in some channel; all of them when the image is one uniform colour
// and the reference is not.
int lost_pixels(const Image& img, const Image& ref) {
  int lost = 0;
  bool uniform = true, ref_uniform = true;
  for (std::size_t i = 0; i < img.rgba.size(); i += 4) {
    const std::uint8_t* a = &img.rgba[i];
    const std::uint8_t* r = &ref.rgba[i];
    lost += a[0] == 0 && a[1] == 0 && a[2] == 0 && std::max({r[0], r[1], r[2]}) > 8;
    uniform &= std::equal(a, a + 3, img.rgba.data());
    ref_uniform &= std::equal(r, r + 3, ref.rgba.data());
  }
  return uniform && !ref_uniform ? img.width * img.height : lost;
}

// The sweep: every method x stress case at o.size, a table on stdout.
int print_stability(const Options& o, gl::Context* gl) {
  std::vector<Setting> methods;
  auto sw = std::make_shared<ShearWarpRenderer>();
  methods.push_back(
      {"shearwarp", "default", false,
       [sw](const RenderInput& in, const RenderParams& p) { return sw->render(in, p); }});
  // The reference renders through its float path, kept for the finite check.
  auto ref = std::make_shared<ReferenceRenderer>();
  auto linear = std::make_shared<ReferenceImage>();
  methods.push_back(
      {"reference", "step0.5", false, [ref, linear](const RenderInput& in, RenderParams p) {
         p.step = 2 * kReferenceDefaultStep;
         *linear = ref->render_linear(in, p);
         RenderResult r;
         r.image = to_image8(linear->linear);
         return r;
       }});
  std::unique_ptr<Slices2dRenderer> s2d;
  std::unique_ptr<RaycastRenderer> rc;
  if (gl) {
    s2d = std::make_unique<Slices2dRenderer>(*gl);
    methods.push_back({"slices2d", "default", false,
                       [r = s2d.get()](const RenderInput& in, const RenderParams& p) {
                         return r->render(in, p);
                       }});
    rc = std::make_unique<RaycastRenderer>(*gl);
    methods.push_back(
        {"raycast", "default", false, [r = rc.get()](const RenderInput& in, const RenderParams& p) {
           return r->render(in, p);
         }});
  }
  std::printf(
      "# stability sweep: GL renderer %s, image %dx%d, median of %d renders after a warm-up\n",
      gl ? gl->renderer().c_str() : "none", o.size, o.size, o.reps);
  std::printf(
      "# finite: reference = every float of render_linear finite; others = no pixel\n"
      "# black where the reference is not (a NaN reads as 0; every background is\n"
      "# non-black) and not one uniform colour where the reference is not\n");
  std::printf("%-17s %6s %-10s %9s %7s %4s %-6s %9s %-9s %-5s %s\n", "case", "signal", "method",
              "quality", "psnr", "max", "finite", "render_ms", "bound", "meets", "bound from");
  int met = 0, missed = 0, unbounded = 0;
  for (const StressCase& sc : make_stress_cases(o.size)) {
    const RenderInput in{sc.field, nullptr};
    const Field& f = *sc.field;
    std::ostringstream key;
    key << "stab1 " << sc.name << " " << f.dims[0] << "x" << f.dims[1] << "x" << f.dims[2] << " "
        << o.size;
    double ref_ms = 0;
    const Image truth = reference_image(o, key.str(), in, sc.params, ref_ms);
    if (!o.png_dir.empty()) fs::create_directories(o.png_dir);
    auto png = [&](const std::string& who, const Image& img) {
      if (!o.png_dir.empty())
        imageio::write_image((fs::path(o.png_dir) / (sc.name + "_" + who + ".png")).string(), img);
    };
    png("truth", truth);
    // How far the volume moves the reference from the bare background: 0 = nothing to compare.
    int signal = 0;
    for (std::size_t i = 0; i < truth.rgba.size(); ++i)
      if (i % 4 != 3)
        signal = std::max(signal, std::abs(truth.rgba[i] -
                                           to_byte(sc.params.background[static_cast<int>(i % 4)])));
    for (const Setting& m : methods) {
      if (!o.only_method.empty() && m.method != o.only_method) continue;
      RenderParams p = sc.params;
      if (m.method == "raycast") p.step = sc.raycast_step;
      std::string quality = m.method == "raycast" && sc.raycast_step > 0
                                ? "step" + std::to_string(sc.raycast_step).substr(0, 5)
                            : p.slices > 0 && m.method != "reference"
                                ? std::to_string(p.slices) + "sl"
                                : m.quality;
      RenderResult r;
      const double ms = median_ms(o, [&] { r = m.render(in, p); });
      png(m.method, r.image);
      const bool finite = m.method == "reference"
                              ? std::all_of(linear->linear.rgba.begin(), linear->linear.rgba.end(),
                                            [](float v) { return std::isfinite(v); })
                              : lost_pixels(r.image, truth) == 0;
      const double psnr = metrics::psnr(r.image, truth);
      const int maxabs = metrics::max_abs_error(r.image, truth);
      const auto it = sc.bounds.find(m.method);
      const StressBound b = it == sc.bounds.end() ? StressBound{} : it->second;
      std::string bound = "-", meets = "n/a";
      if (b.min_psnr >= 0 || b.max_abs >= 0) {
        const bool ok = finite && (b.min_psnr < 0 || psnr >= b.min_psnr) &&
                        (b.max_abs < 0 || maxabs <= b.max_abs);
        bound = b.min_psnr >= 0 ? ">=" + std::to_string(static_cast<int>(b.min_psnr)) + "dB"
                                : "max<=" + std::to_string(b.max_abs);
        meets = ok ? "yes" : "NO";
        (ok ? met : missed)++;
      } else {
        meets = finite ? "n/a" : "NO";
        (finite ? unbounded : missed)++;
      }
      std::printf("%-17s %6d %-10s %9s %7.2f %4d %-6s %9.2f %-9s %-5s %s\n", sc.name.c_str(),
                  signal, m.method.c_str(), quality.c_str(), psnr, maxabs, finite ? "yes" : "NO",
                  ms, bound.c_str(), meets.c_str(), b.source);
      std::fflush(stdout);
    }
  }
  std::printf(
      "# %d rows meet their bound, %d miss it (or are not finite), %d have no stated bound "
      "(finite)\n",
      met, missed, unbounded);
  return 0;
}

// Issue 10's accuracy suite (tests/common/accuracy_suite.h) at o.size: every method's default,
// with pre-integration on and off where the method has both, and auto's still setting, against
// the reference at a sixteenth of a unit; rows in the main CSV's columns (view and look "suite").
int print_suite(const Options& o, gl::Context* gl) {
  struct Variant {
    std::string method, quality;
    Classification classification;
  };
  const std::vector<Variant> variants{
      {"shearwarp", "default", Classification::method_default}, {"shearwarp", "post", Classification::post},
      {"slices2d", "default", Classification::method_default},  {"slices2d", "preintegrated", Classification::preintegrated},
      {"slices2d", "post", Classification::post},               {"slices3d", "default", Classification::method_default},
      {"raycast", "default", Classification::method_default},   {"raycast", "preintegrated", Classification::preintegrated},
      {"raycast", "post", Classification::post},                {"reference", "step0.25", Classification::method_default},
      {"auto", "still", Classification::method_default}};
  std::map<std::string, std::unique_ptr<Renderer>> renderers;
  const auto renderer = [&](const std::string& m) -> Renderer* {
    auto& r = renderers[m];
    if (!r) r = autoselect::make_renderer(m, gl);
    return r.get();
  };
  std::ofstream csv(o.csv);
  csv << "scene,dims,type,view,look,method,quality,motion,render_ms,frame_ms,rmse,psnr,ssim,max_abs,"
         "slices,reference_ms\n";
  std::printf("# accuracy suite: GL renderer %s, image %dx%d, median of %d renders after a warm-up,\n"
              "# PSNR against the reference at step 1/16\n",
              gl ? gl->renderer().c_str() : "none", o.size, o.size, o.reps);
  std::printf("%-12s %-10s %-14s %-10s %9s %7s %4s %6s\n", "case", "method", "quality", "ran as", "render_ms", "psnr",
              "max", "slices");
  for (const std::string& name : test::kSuiteCases) {
    if (!o.only_scene.empty() && name.find(o.only_scene) == std::string::npos) continue;
    const test::SuiteCase c = test::suite_case(name, o.size);
    const Field& f = *c.input.field;
    const std::string dims =
        std::to_string(f.dims[0]) + "x" + std::to_string(f.dims[1]) + "x" + std::to_string(f.dims[2]);
    RenderParams fine = c.params;
    fine.step = 1.0 / 16;
    double ref_ms = 0;
    const Image truth = reference_image(o, "suite1 " + name + " " + std::to_string(o.size), c.truth, fine, ref_ms);
    for (const Variant& v : variants) {
      if (!o.only_method.empty() && v.method != o.only_method) continue;
      RenderParams p = c.params;
      p.classification = v.classification;
      std::string method = v.method;
      autoselect::Setting setting{v.method, 1.0};
      if (v.method == "auto") {
        // As the server's stills: the calibrated choice (or the fallback), then each other
        // method once (autoselect::SceneChooser), until the choice settles on the fastest.
        setting = autoselect::choose_setting(false, gl);
        if (!methods::supported(setting.method, p)) setting = {methods::fallback_method(p), 1.0};
        autoselect::SceneChooser chooser;
        const auto usable = [&](const std::string& m) {
          return methods::supported(m, p) && renderer(m);
        };
        for (std::string last;;) {
          method = chooser.choose(name, setting.method, usable, [](const std::string&) { return 1e9; }).method;
          if (method == last) break;
          RenderParams q = p;
          if (method == setting.method) autoselect::apply_setting(setting, renderer(method)->render(c.input, q).slices, q);
          RenderResult probe;
          chooser.observe(name, method, median_ms(o, [&] { probe = renderer(method)->render(c.input, q); }));
          last = method;
        }
        if (method != setting.method) setting = {method, 1.0};
      }
      Renderer* r = renderer(method);
      if (!r) continue;
      RenderResult res;
      try {
        if (v.method == "auto") autoselect::apply_setting(setting, r->render(c.input, p).slices, p);
        const double ms = median_ms(o, [&] { res = r->render(c.input, p); });
        const double psnr = metrics::psnr(res.image, truth);
        const int maxabs = metrics::max_abs_error(res.image, truth);
        std::printf("%-12s %-10s %-14s %-10s %9.2f %7.2f %4d %6d\n", name.c_str(), v.method.c_str(),
                    v.quality.c_str(), method.c_str(), ms, psnr, maxabs, res.slices);
        csv << name << "," << dims << "," << to_string(f.type) << ",suite,suite," << v.method << "," << v.quality
            << ",0," << ms << "," << ms << "," << metrics::rmse(res.image, truth) << "," << psnr << ","
            << metrics::ssim(res.image, truth) << "," << maxabs << "," << res.slices << "," << ref_ms << "\n";
      } catch (const UserError& e) {
        std::printf("%-12s %-10s %-14s %-10s refused: %s\n", name.c_str(), v.method.c_str(), v.quality.c_str(),
                    method.c_str(), e.what());
      }
      std::fflush(stdout);
    }
  }
  std::printf("# CSV: %s\n", o.csv.c_str());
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
    else if (a == "--stability") o.stability = true;
    else if (a == "--features") o.features = true;
    else if (a == "--suite") o.suite = true;
    else if (a == "--png") o.png_dir = next();
    else {
      std::printf(
          "usage: bench_methods [--quick] [--size N] [--reps N] [--scene SUBSTR] [--method NAME]\n"
          "                     [--look sparse|dense] [--data DIR] [--cache DIR] [--csv FILE] [--no-gl]\n"
          "                     [--export-peer DIR] [--calibrate] [--skipping] [--stability [--png DIR]]\n"
          "                     [--features] [--suite]\n");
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
  if (o.stability) return print_stability(o, gl ? &*gl : nullptr);
  if (o.features) return print_features(o, gl ? &*gl : nullptr);
  if (o.suite) return print_suite(o, gl ? &*gl : nullptr);
  std::unique_ptr<Slices2dRenderer> s2d;
  std::unique_ptr<RaycastRenderer> rc;
  std::unique_ptr<Slices3dRenderer> s3d;
  const std::vector<Setting> settings = make_settings(gl ? &*gl : nullptr, s2d, rc, s3d);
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
