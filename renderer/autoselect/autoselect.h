// render.method "auto": the fastest method (and slice factor) that meets an error target on
// this machine, from a short calibration against the reference, cached per machine in a JSON file.
// Depends on: renderer/{core,volume,methods,reference,shearwarp,slices2d,slices3d,raycast,gl,
// metrics}, nlohmann-json.
#pragma once
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <stop_token>
#include <string>
#include <thread>
#include <vector>

#include "renderer/core/render.h"
#include "renderer/gl/context.h"
#include "renderer/volume/volume.h"

namespace ivie::autoselect {

// PSNR (dB, 8-bit RGB) against the reference that a still and a motion frame must reach (issue 6).
struct Targets {
  double still_db = 40.0;
  double motion_db = 30.0;
  bool operator==(const Targets&) const = default;
};

// A method at a quality: `slice_factor` times the method's full-quality slice count (1 = the
// scene's `slices: 0`; 2 = at least twice the planes for a still frame, RenderParams::slice_factor;
// below 1 a count for motion frames); for the ray casters (reference, raycast), their default
// step divided by it.
struct Setting {
  std::string method;
  double slice_factor = 1.0;
  bool operator==(const Setting&) const = default;
};

// One setting on the calibration scene: median ms per frame summed over its views, and the
// worst PSNR over them.
struct Measurement {
  Setting setting;
  double ms = 0;
  double psnr_db = 0;
};

struct Calibration {
  std::string machine;  // machine_key() it was measured on
  Targets targets;
  std::vector<Measurement> measurements;
  Setting still, motion;    // the choices
  bool from_cache = false;  // loaded rather than measured in this call
};

struct CalibrationOptions {
  Targets targets;
  Dims dims{128, 128, 32};  // the synthetic calibration volume
  int size = 256;           // image width and height
  int reps = 3;             // timed renders per setting and view (after one warm-up)
  std::string cache_file;   // empty: default_cache_file()
  // The candidates: the methods the caller can run ("raycast" is left to the caller to add, as
  // bench_methods does with a GL context; the server's calibration leaves it out).
  std::vector<std::string> methods{"shearwarp", "slices2d", "reference"};
};

// The cache key of this machine: CPU model, hardware threads and the GL renderer ("no GL"
// without a context), so a different GPU or driver recalibrates.
std::string machine_key(const gl::Context* gl);
// $XDG_CACHE_HOME/ivie/auto.json, else $HOME/.cache/ivie/auto.json.
std::string default_cache_file();

// The calibration scene: a synthetic fluorescence stack under a sparse colour map, seen from an
// oblique orthographic and a perspective orbit view.
struct CalibrationScene {
  std::shared_ptr<const Field> field;
  std::vector<RenderParams> views;
};
CalibrationScene calibration_scene(const CalibrationOptions& options);

// Sets `p` for `s`; `full_slices` is what the method drew at slices 0 (RenderResult::slices).
void apply_setting(const Setting& s, int full_slices, RenderParams& p);
// The renderer of a method of the registry (renderer/methods; GL methods need `gl`), or null
// when it cannot run here or `method` is not one.
std::unique_ptr<Renderer> make_renderer(const std::string& method, gl::Context* gl);

// What calibrate() throws when its stop token asks it to stop (not a std::exception, so that no
// handler on the way takes it for a method that cannot run).
struct Stopped {};

// Measures every method and slice factor that can run here (GL methods only with `gl`, which
// must be current) and picks the fastest meeting each target (the reference at full quality
// always meets them). Does not touch the cache. Checks `stop` before every render.
Calibration calibrate(const CalibrationOptions& options, gl::Context* gl,
                      std::stop_token stop = {});
// The cached calibration for machine_key(gl) and these targets, or calibrate() and store it.
Calibration load_or_calibrate(const CalibrationOptions& options, gl::Context* gl,
                              std::stop_token stop = {});

// What "auto" stands for while no calibration is known: the 2-D slice stack with GL, else
// shear-warp; a motion frame at half the slices.
Setting provisional_setting(bool motion, bool gl);

// "auto" for a server, whose render threads never wait for a calibration: start() loads it from
// the cache or measures it on a thread of its own, which makes its own context with `backend`
// (CPU methods only when none can be made); until it is ready, setting() answers
// provisional_setting(). The measurement shares the machine with whatever else runs then.
// Thread-safe. The destructor stops a measurement in progress (nothing is cached) and joins.
class BackgroundCalibration {
 public:
  explicit BackgroundCalibration(gl::Backend backend, CalibrationOptions options = {});
  ~BackgroundCalibration();
  BackgroundCalibration(const BackgroundCalibration&) = delete;
  BackgroundCalibration& operator=(const BackgroundCalibration&) = delete;

  // Starts the thread unless it has started (idempotent).
  void start();
  // The calibrated choice once ready(), else the provisional one for a caller with (`gl`) or
  // without a context; a calibrated GL method is not offered to a caller without one. Starts.
  Setting setting(bool motion, bool gl);
  // Whether the calibration is known (its state is "ready"); once true, stays true.
  bool ready() const;
  // {"state": "idle" | "measuring" | "ready" | "failed"}, with "still", "motion", "machine" and
  // "from_cache" when ready, "error" when failed.
  nlohmann::json status() const;

 private:
  void run(std::stop_token stop);

  const gl::Backend backend_;
  const CalibrationOptions options_;
  mutable std::mutex mutex_;
  std::string state_ = "idle";
  std::optional<Calibration> calibration_;
  std::string error_;
  std::jthread thread_;  // the last member: stopped and joined before the others go
};

// The method "auto" stands for: the still or the motion choice.
std::string choose_method(const Calibration& c, bool motion);
// The still or motion choice of this process' calibration with default options (calibrated or
// loaded on first use, once per GL renderer, thread-safe): what ivie-render and the server's
// motion controller call; apply_setting() turns its slice factor into RenderParams.
Setting choose_setting(bool motion, gl::Context* gl);
// choose_setting(motion, gl).method.
std::string choose_method(bool motion, gl::Context* gl);

// "auto" per scene (issue 10, item 5). Every method's default full quality meets the still target
// on the accuracy suite (tests/accuracy/test_suite.cpp: 45 dB or more on each scene), so a still's
// choice is the fastest method for *this* scene, and which one that is depends on the scene (the
// suite at 256²: shear-warp 1.8 ms on a 2x2x53 stack where slices2d takes 8.6; raycast 29 ms on
// non-finite data where slices2d takes 53). The chooser learns it as stills are drawn: for a
// scene class (volume, channels, mode, image size, zoom), the calibration's choice first, then
// each other candidate once, then the fastest measured. Thread-safe.
class SceneChooser {
 public:
  explicit SceneChooser(std::vector<std::string> candidates = {"slices2d", "shearwarp", "raycast",
                                                                "slices3d"});
  struct Choice {
    std::string method;
    // A trial of a method not measured for the class yet: the caller should stop it once it
    // takes longer than twice `best_ms` (the fastest measured), observe(kTooSlow) and ask again.
    bool trial = false;
    double best_ms = 0;
  };
  // The method for a still of class `key`: `preferred` until it is measured, then each other
  // candidate that `usable` accepts, one still each, while the fastest measured for the key took
  // at most explore_ms(candidate) (a scene too costly to try a method on keeps the measured ones;
  // a method that cannot be stopped early, as the GL ones, gets a smaller bound); then the
  // fastest measured, kept until another is measured at least kSwitch faster (no flapping
  // between methods of about equal cost, whose timings jitter).
  Choice choose(const std::string& key, const std::string& preferred,
                const std::function<bool(const std::string&)>& usable,
                const std::function<double(const std::string&)>& explore_ms);
  // A still of class `key` by `method` took `ms` (a running mean of the last few).
  void observe(const std::string& key, const std::string& method, double ms);
  // What a trial stopped for taking too long is observed as.
  static constexpr double kTooSlow = 1e9;
  // How much faster another method must be measured to replace the one in use.
  static constexpr double kSwitch = 0.8;

 private:
  struct Class {
    std::map<std::string, double> ms;  // method -> ms
    std::string current;               // the method in use once the trials are done
  };
  const std::vector<std::string> candidates_;
  std::mutex mutex_;
  std::map<std::string, Class> classes_;
};

nlohmann::json to_json(const Calibration& c);
// Throws std::runtime_error on a malformed document.
Calibration calibration_from_json(const nlohmann::json& j);

}  // namespace ivie::autoselect
