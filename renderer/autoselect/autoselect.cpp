// render.method "auto": calibration on a synthetic scene, the choice, and its per-machine JSON
// cache. Depends on: renderer/{core,reference,shearwarp,slices2d,slices3d,raycast,gl,metrics},
// nlohmann-json.
#include "renderer/autoselect/autoselect.h"

#include <unistd.h>

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <tuple>

#include "renderer/core/errors.h"
#include "renderer/methods/methods.h"
#include "renderer/metrics/metrics.h"
#include "renderer/raycast/raycast.h"
#include "renderer/reference/reference.h"
#include "renderer/shearwarp/shearwarp.h"
#include "renderer/slices2d/slices2d.h"
#include "renderer/slices3d/slices3d.h"
#include "renderer/volume/synthetic.h"

namespace ivie::autoselect {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

using Clock = std::chrono::steady_clock;

// The reference at full quality is the ground truth: its PSNR is infinite, stored as this.
constexpr double kExactDb = 100.0;
// Bumped whenever the calibration scene or the candidate list changes: old entries recalibrate.
constexpr int kCacheVersion = 1;
// The slice factors tried for every method: 2 for a still frame finer than the default, 1 the
// default, the others for motion frames. The reference stops at 1: that is the ground truth.
constexpr double kFactors[] = {2.0, 1.0, 0.5, 0.25};

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string cpu_model() {
  std::ifstream in("/proc/cpuinfo");
  for (std::string line; std::getline(in, line);)
    if (line.rfind("model name", 0) == 0) {
      const auto colon = line.find(':');
      if (colon != std::string::npos) return line.substr(line.find_first_not_of(" \t", colon + 1));
    }
  return "unknown CPU";
}

// The value below which a fraction q of the samples lie (the sparse map's thresholds).
double quantile(const Field& f, double q) {
  std::vector<double> v(static_cast<std::size_t>(f.voxel_count()));
  for (std::int64_t k = 0, i = 0; k < f.dims[2]; ++k)
    for (std::int64_t y = 0; y < f.dims[1]; ++y)
      for (std::int64_t x = 0; x < f.dims[0]; ++x) v[static_cast<std::size_t>(i++)] = f.at(x, y, k);
  const auto nth = v.begin() + static_cast<std::ptrdiff_t>(q * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), nth, v.end());
  return *nth;
}

json setting_json(const Setting& s) {
  return {{"method", s.method}, {"slice_factor", s.slice_factor}};
}

Setting setting_from(const json& j) {
  return {j.at("method").get<std::string>(), j.at("slice_factor").get<double>()};
}

// The fastest measurement at or above `db`; the exact reference when none is.
Setting fastest(const std::vector<Measurement>& ms, double db) {
  const Measurement* best = nullptr;
  for (const Measurement& m : ms)
    if (m.psnr_db >= db && (!best || m.ms < best->ms)) best = &m;
  return best ? best->setting : Setting{"reference", 1.0};
}

// The cache document, or an empty one when the file is missing or unreadable (it is only a cache).
json read_cache(const std::string& path) {
  std::ifstream in(path);
  if (!in) return json::object();
  try {
    json j = json::parse(in);
    if (j.is_object() && j.value("version", 0) == kCacheVersion && j.contains("machines") &&
        j["machines"].is_object())
      return j;
  } catch (const json::exception&) {
  }
  return json::object();
}

// The entry's calibration options as stored beside it: an entry made for others recalibrates.
json options_json(const CalibrationOptions& o) {
  return {{"dims", o.dims},
          {"size", o.size},
          {"methods", o.methods},
          {"still_db", o.targets.still_db},
          {"motion_db", o.targets.motion_db}};
}

// Writes through a temporary file and a rename, so a reader never sees half a file.
void write_cache(const std::string& path, const json& doc) {
  const fs::path p(path);
  if (p.has_parent_path()) fs::create_directories(p.parent_path());
  // Unique per process and thread: two writers never share a temporary file.
  const std::string tmp = path + ".tmp." + std::to_string(::getpid()) + "." +
                          std::to_string(std::hash<std::thread::id>{}(std::this_thread::get_id()));
  {
    std::ofstream out(tmp);
    out << doc.dump(1) << "\n";
    if (!out) throw std::runtime_error("autoselect: cannot write " + tmp);
  }
  fs::rename(tmp, p);
}

}  // namespace

std::string machine_key(const gl::Context* gl) {
  return cpu_model() + " | " + std::to_string(std::max(1u, std::thread::hardware_concurrency())) +
         " threads | " + (gl ? gl->renderer() : std::string("no GL"));
}

std::string default_cache_file() {
  const char* xdg = std::getenv("XDG_CACHE_HOME");
  if (xdg && *xdg) return (fs::path(xdg) / "ivie" / "auto.json").string();
  const char* home = std::getenv("HOME");
  return (fs::path(home && *home ? home : "/tmp") / ".cache" / "ivie" / "auto.json").string();
}

CalibrationScene calibration_scene(const CalibrationOptions& o) {
  CalibrationScene s;
  // z spacing 2, as a microscope stack; peak 250 keeps the values in 8-bit range.
  s.field = synthetic_fluorescence(o.dims, {1, 1, 2}, 250.0, 7);
  const Field& f = *s.field;
  // Sparse: only the brightest 5 % can be visible (fluorescence as usually viewed).
  const double p95 = quantile(f, 0.95), top = f.range[1];
  const double hi = std::max(p95 + 1, 0.5 * (p95 + top));
  ColorMap map;
  map.points = {
      {p95, 0, 0, 0, 0}, {hi, 1.0, 0.7, 0.2, 0.3}, {std::max(top, hi + 1), 1, 1, 0.8, 0.8}};
  for (const auto& [az, el, proj] : {std::tuple{37.0, 28.0, Projection::orthographic},
                                     std::tuple{30.0, 20.0, Projection::perspective}}) {
    RenderParams p;
    p.camera = orbit_camera(render_box(f), az, el, 1.0, proj);
    p.colormap = map;
    p.width = p.height = o.size;
    s.views.push_back(p);
  }
  return s;
}

void apply_setting(const Setting& s, int full_slices, RenderParams& p) {
  assert(s.slice_factor > 0 && s.slice_factor <= 4 &&
         "autoselect::apply_setting(): factor in (0, 4]");
  // Ray casters take a step, not a slice count: their default step divided by the factor.
  if (s.method == "reference" || s.method == "raycast") {
    const double step = s.method == "reference" ? kReferenceDefaultStep : RaycastOptions{}.step;
    p.step = step / s.slice_factor;
    return;
  }
  // A still's factor (>= 1) is the method's own full quality refined at least that much (the
  // pixel-footprint and sharp-scene rules may ask for more); a motion frame's is a count.
  if (s.slice_factor >= 1.0) {
    p.slices = 0;
    p.slice_factor = s.slice_factor;
    return;
  }
  p.slices = std::max(1, static_cast<int>(std::lround(s.slice_factor * std::max(full_slices, 1))));
}

SceneChooser::SceneChooser(std::vector<std::string> candidates) : candidates_(std::move(candidates)) {}

SceneChooser::Choice SceneChooser::choose(const std::string& key, const std::string& preferred,
                                          const std::function<bool(const std::string&)>& usable,
                                          const std::function<double(const std::string&)>& explore_ms) {
  const std::lock_guard lock(mutex_);
  const auto it = classes_.find(key);
  if (it == classes_.end() || !it->second.ms.contains(preferred)) return {preferred};
  Class& c = it->second;
  std::string best = preferred;
  for (const auto& [method, ms] : c.ms)
    if (ms < c.ms.at(best)) best = method;
  const double best_ms = c.ms.at(best);
  for (const std::string& m : candidates_)
    if (!c.ms.contains(m) && best_ms <= explore_ms(m) && usable(m)) return {m, true, best_ms};
  if (c.current.empty() || !c.ms.contains(c.current) || best_ms < kSwitch * c.ms.at(c.current)) c.current = best;
  return {c.current, false, best_ms};
}

void SceneChooser::observe(const std::string& key, const std::string& method, double ms) {
  const std::lock_guard lock(mutex_);
  if (!classes_.contains(key) && classes_.size() >= 256) classes_.clear();  // long-gone sessions
  auto [it, fresh] = classes_[key].ms.try_emplace(method, ms);
  if (!fresh) it->second = 0.5 * (it->second + ms);
}

std::unique_ptr<Renderer> make_renderer(const std::string& method, gl::Context* gl) {
  const methods::Method* m = methods::find(method);
  if (!m || (m->needs_gl && !gl)) return nullptr;
  switch (m->id) {  // no default: a method added to the registry without a renderer is a warning
    case methods::Id::reference:
      return std::make_unique<ReferenceRenderer>();
    case methods::Id::shearwarp:
      return std::make_unique<ShearWarpRenderer>();
    case methods::Id::slices2d:
      return std::make_unique<Slices2dRenderer>(*gl);
    case methods::Id::raycast:
      return std::make_unique<RaycastRenderer>(*gl);
    case methods::Id::slices3d:
      return std::make_unique<Slices3dRenderer>(*gl);
  }
  return nullptr;
}

Calibration calibrate(const CalibrationOptions& o, gl::Context* gl, std::stop_token stop) {
  assert(o.reps >= 1 && "autoselect::calibrate(): at least one repetition");
  const CalibrationScene scene = calibration_scene(o);
  const RenderInput in{scene.field, nullptr};
  const auto render = [&](Renderer& r, const RenderParams& p) {
    if (stop.stop_requested()) throw Stopped{};
    return r.render(in, p);
  };
  Calibration c;
  c.machine = machine_key(gl);
  c.targets = o.targets;

  // Ground truth per view; its time is the exact reference's.
  std::vector<Image> truth;
  double truth_ms = 0;
  ReferenceRenderer reference;
  for (const RenderParams& p : scene.views) {
    const RenderResult r = render(reference, p);
    truth.push_back(r.image);
    truth_ms += r.render_ms;
  }
  c.measurements.push_back({{"reference", 1.0}, truth_ms, kExactDb});

  for (const std::string& method : o.methods) {
    std::map<double, Measurement> by_factor;
    try {
      std::unique_ptr<Renderer> renderer = make_renderer(method, gl);
      if (!renderer) continue;
      for (std::size_t v = 0; v < scene.views.size(); ++v) {
        const int full = render(*renderer, scene.views[v]).slices;  // also warms caches up
        for (double factor : kFactors) {
          const Setting s{method, factor};
          if (s.method == "reference" && factor >= 1.0) continue;  // the ground truth and finer
          RenderParams p = scene.views[v];
          apply_setting(s, full, p);
          RenderResult r = render(*renderer, p);
          std::vector<double> ms;
          for (int i = 0; i < o.reps; ++i) {
            const auto t0 = Clock::now();
            r = render(*renderer, p);
            ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
          }
          Measurement& m =
              by_factor.try_emplace(factor, Measurement{s, 0.0, kExactDb}).first->second;
          m.ms += median(ms);
          m.psnr_db = std::min(m.psnr_db, std::min(metrics::psnr(r.image, truth[v]), kExactDb));
        }
      }
    } catch (const std::runtime_error&) {
      // The method cannot render here (a GL limit, a shader this driver refuses: UserError,
      // gl::ShaderError): it is not a candidate. Bugs are assertions and still stop.
      continue;
    }
    for (const auto& [factor, m] : by_factor) c.measurements.push_back(m);
  }
  c.still = fastest(c.measurements, o.targets.still_db);
  c.motion = fastest(c.measurements, o.targets.motion_db);
  return c;
}

Calibration load_or_calibrate(const CalibrationOptions& o, gl::Context* gl, std::stop_token stop) {
  const std::string path = o.cache_file.empty() ? default_cache_file() : o.cache_file;
  const std::string key = machine_key(gl);
  json doc = read_cache(path);
  if (!doc.empty() && doc["machines"].contains(key)) {
    const json& entry = doc["machines"][key];
    try {
      if (entry.at("options") == options_json(o)) {
        Calibration c = calibration_from_json(entry.at("calibration"));
        c.from_cache = true;
        return c;
      }
    } catch (const std::exception&) {
      // A damaged entry is measured again and overwritten below.
    }
  }
  Calibration c = calibrate(o, gl, stop);
  if (doc.empty()) doc = {{"version", kCacheVersion}, {"machines", json::object()}};
  doc["machines"][key] = {{"options", options_json(o)}, {"calibration", to_json(c)}};
  write_cache(path, doc);
  return c;
}

std::string choose_method(const Calibration& c, bool motion) {
  return (motion ? c.motion : c.still).method;
}

Setting choose_setting(bool motion, gl::Context* gl) {
  static std::mutex mutex;
  static std::map<std::string, Calibration> calibrations;  // by machine key: one per GL renderer
  const std::lock_guard lock(mutex);
  const std::string key = machine_key(gl);
  auto it = calibrations.find(key);
  if (it == calibrations.end()) it = calibrations.emplace(key, load_or_calibrate({}, gl)).first;
  return motion ? it->second.motion : it->second.still;
}

std::string choose_method(bool motion, gl::Context* gl) {
  return choose_setting(motion, gl).method;
}

Setting provisional_setting(bool motion, bool gl) {
  return {gl ? "slices2d" : "shearwarp", motion ? 0.5 : 1.0};
}

BackgroundCalibration::BackgroundCalibration(gl::Backend backend, CalibrationOptions options)
    : backend_(backend), options_(std::move(options)) {}

BackgroundCalibration::~BackgroundCalibration() = default;

void BackgroundCalibration::start() {
  const std::lock_guard lock(mutex_);
  if (state_ != "idle") return;
  state_ = "measuring";
  thread_ = std::jthread([this](std::stop_token stop) { run(std::move(stop)); });
}

Setting BackgroundCalibration::setting(bool motion, bool gl) {
  start();
  const std::lock_guard lock(mutex_);
  if (calibration_) {
    const Setting& s = motion ? calibration_->motion : calibration_->still;
    if (gl || !methods::needs_gl(s.method)) return s;
  }
  return provisional_setting(motion, gl);
}

bool BackgroundCalibration::ready() const {
  const std::lock_guard lock(mutex_);
  return calibration_.has_value();
}

json BackgroundCalibration::status() const {
  const std::lock_guard lock(mutex_);
  json j = {{"state", state_}};
  if (calibration_) {
    j["machine"] = calibration_->machine;
    j["still"] = setting_json(calibration_->still);
    j["motion"] = setting_json(calibration_->motion);
    j["from_cache"] = calibration_->from_cache;
  }
  if (!error_.empty()) j["error"] = error_;
  return j;
}

void BackgroundCalibration::run(std::stop_token stop) {
  try {
    std::optional<gl::Context> context;
    try {
      context.emplace(gl::Context::create(backend_));
    } catch (const UserError&) {
      // No GL here: the CPU methods are calibrated.
    }
    Calibration c = load_or_calibrate(options_, context ? &*context : nullptr, stop);
    const std::lock_guard lock(mutex_);
    calibration_ = std::move(c);
    state_ = "ready";
  } catch (const Stopped&) {
    // The owner is going away.
  } catch (const std::exception& e) {
    const std::lock_guard lock(mutex_);
    state_ = "failed";
    error_ = e.what();
  }
}

json to_json(const Calibration& c) {
  json ms = json::array();
  for (const Measurement& m : c.measurements)
    ms.push_back({{"setting", setting_json(m.setting)}, {"ms", m.ms}, {"psnr_db", m.psnr_db}});
  return {{"machine", c.machine},
          {"targets", {{"still_db", c.targets.still_db}, {"motion_db", c.targets.motion_db}}},
          {"measurements", ms},
          {"still", setting_json(c.still)},
          {"motion", setting_json(c.motion)}};
}

Calibration calibration_from_json(const json& j) {
  try {
    Calibration c;
    c.machine = j.at("machine").get<std::string>();
    c.targets.still_db = j.at("targets").at("still_db").get<double>();
    c.targets.motion_db = j.at("targets").at("motion_db").get<double>();
    for (const json& m : j.at("measurements"))
      c.measurements.push_back(
          {setting_from(m.at("setting")), m.at("ms").get<double>(), m.at("psnr_db").get<double>()});
    c.still = setting_from(j.at("still"));
    c.motion = setting_from(j.at("motion"));
    return c;
  } catch (const json::exception& e) {
    throw std::runtime_error(std::string("autoselect: malformed calibration: ") + e.what());
  }
}

}  // namespace ivie::autoselect
