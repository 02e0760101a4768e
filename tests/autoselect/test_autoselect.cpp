// Tests of render.method "auto": the calibration's choice meets its error targets on the
// calibration scene, is the fastest that does, and is cached, reloaded and recalibrated when
// the cache is damaged or made for other targets. Depends on: renderer/autoselect, reference,
// metrics, gl, GoogleTest.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <stop_token>
#include <thread>

#include "renderer/autoselect/autoselect.h"
#include "renderer/core/errors.h"
#include "renderer/methods/methods.h"
#include "renderer/metrics/metrics.h"
#include "renderer/reference/reference.h"

namespace ivie::autoselect {
namespace {

namespace fs = std::filesystem;

// A small calibration (64x64x16 at 128x128, one timed render per setting) in a private cache.
class AutoSelect : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ =
        new fs::path(fs::temp_directory_path() / ("ivie_autoselect_" + std::to_string(::getpid())));
    fs::remove_all(*dir_);
    try {
      gl_ = new std::optional<gl::Context>(gl::Context::create());
    } catch (const UserError& e) {
      std::printf("no GL context (%s): CPU methods only\n", e.what());
      gl_ = new std::optional<gl::Context>();
    }
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete gl_;
    delete dir_;
  }
  static CalibrationOptions options(const std::string& file) {
    CalibrationOptions o;
    o.dims = {64, 64, 16};
    o.size = 128;
    o.reps = 1;
    o.cache_file = (*dir_ / file).string();
    if (context()) o.methods.push_back("raycast");  // every method the library has, here
    return o;
  }
  static gl::Context* context() { return *gl_ ? &**gl_ : nullptr; }

  static fs::path* dir_;
  static std::optional<gl::Context>* gl_;
};
fs::path* AutoSelect::dir_ = nullptr;
std::optional<gl::Context>* AutoSelect::gl_ = nullptr;

// The PSNR of `s` against the reference on every calibration view, rendered afresh.
double worst_psnr(const CalibrationOptions& o, const Setting& s, gl::Context* gl) {
  const CalibrationScene scene = calibration_scene(o);
  const RenderInput in{scene.field, nullptr};
  std::unique_ptr<Renderer> r = make_renderer(s.method, gl);
  EXPECT_TRUE(r) << s.method;
  ReferenceRenderer ref;
  double worst = 1e9;
  for (const RenderParams& view : scene.views) {
    RenderParams p = view;
    apply_setting(s, r->render(in, view).slices, p);
    worst = std::min(worst, metrics::psnr(r->render(in, p).image, ref.render(in, view).image));
  }
  return worst;
}

TEST_F(AutoSelect, ChoiceIsCachedAndReloaded) {
  const CalibrationOptions o = options("auto.json");
  const Calibration first = load_or_calibrate(o, context());
  EXPECT_FALSE(first.from_cache);
  ASSERT_TRUE(fs::exists(o.cache_file));
  EXPECT_EQ(first.machine, machine_key(context()));
  const Calibration again = load_or_calibrate(o, context());
  EXPECT_TRUE(again.from_cache);  // not measured a second time
  EXPECT_EQ(again.still, first.still);
  EXPECT_EQ(again.motion, first.motion);
  ASSERT_EQ(again.measurements.size(), first.measurements.size());
  for (std::size_t i = 0; i < first.measurements.size(); ++i) {
    EXPECT_EQ(again.measurements[i].setting, first.measurements[i].setting);
    EXPECT_DOUBLE_EQ(again.measurements[i].ms, first.measurements[i].ms);
  }
  EXPECT_EQ(choose_method(again, false), first.still.method);
  EXPECT_EQ(choose_method(again, true), first.motion.method);
}

TEST_F(AutoSelect, ChoiceMeetsTheTargetsAndIsTheFastest) {
  const CalibrationOptions o = options("meets.json");
  const Calibration c = calibrate(o, context());
  // The candidates include the CPU shear-warp at four slice factors, not only the exact reference.
  ASSERT_GE(c.measurements.size(), 4u);
  for (bool motion : {false, true}) {
    const Setting& s = motion ? c.motion : c.still;
    const double target = motion ? o.targets.motion_db : o.targets.still_db;
    double chosen_ms = -1;
    for (const Measurement& m : c.measurements)
      if (m.setting == s) chosen_ms = m.ms;
    ASSERT_GE(chosen_ms, 0) << "the choice is one of the measurements";
    for (const Measurement& m : c.measurements) {
      if (m.psnr_db >= target) {
        EXPECT_LE(chosen_ms, m.ms) << m.setting.method << " " << m.setting.slice_factor;
      }
    }
    // Rendered afresh, by a new renderer, against a new reference: renders are deterministic, so
    // the calibration's PSNR is reproduced and the target is met with no tolerance.
    if (!(s.method == "reference" && s.slice_factor == 1.0)) {
      EXPECT_GE(worst_psnr(o, s, context()), target) << s.method << " " << s.slice_factor;
    }
  }
  // Something faster than the exact reference meets the 30 dB motion target (shear-warp does by
  // 20+ dB on this smooth scene): the choice is not a fallback.
  EXPECT_FALSE(c.motion.method == "reference" && c.motion.slice_factor == 1.0);
}

TEST_F(AutoSelect, DamagedOrForeignCacheRecalibrates) {
  CalibrationOptions o = options("damaged.json");
  fs::create_directories(fs::path(o.cache_file).parent_path());
  std::ofstream(o.cache_file) << "{not json";
  EXPECT_FALSE(load_or_calibrate(o, context()).from_cache);
  EXPECT_TRUE(load_or_calibrate(o, context()).from_cache);  // the file was rewritten whole
  o.targets.still_db = 35;  // an entry made for other targets is not reused
  const Calibration c = load_or_calibrate(o, context());
  EXPECT_FALSE(c.from_cache);
  EXPECT_EQ(c.targets.still_db, 35);
}

// A stop asked for mid-measurement ends calibrate() with Stopped before its next render.
TEST_F(AutoSelect, AStopEndsTheMeasurementBeforeTheNextRender) {
  std::stop_source stop;
  stop.request_stop();
  EXPECT_THROW(calibrate(options("stopped.json"), context(), stop.get_token()), Stopped);
}

// The server's calibration: idle until started; provisional while it measures; then the
// calibrated choice (the same as a direct load of its cache), never a GL method for a caller
// without a context; a second calibration of the same cache loads it.
TEST_F(AutoSelect, BackgroundCalibrationIsProvisionalThenCalibrated) {
  const CalibrationOptions o = options("background.json");
  const bool gl = context() != nullptr;
  Setting provisional_still, provisional_motion;
  {
    BackgroundCalibration b(gl::Backend::automatic, o);
    EXPECT_EQ(b.status()["state"], "idle");
    b.start();
    // The small calibration takes seconds: the first answers come before it is ready.
    provisional_still = b.setting(false, gl);
    provisional_motion = b.setting(true, gl);
    const auto t0 = std::chrono::steady_clock::now();
    while (b.status()["state"] == "measuring" &&
           std::chrono::steady_clock::now() - t0 < std::chrono::minutes(3))
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    const nlohmann::json st = b.status();
    ASSERT_EQ(st["state"], "ready") << st.dump();
    EXPECT_FALSE(st["from_cache"].get<bool>());
    const Calibration loaded = load_or_calibrate(o, context());
    EXPECT_TRUE(loaded.from_cache);
    EXPECT_EQ(b.setting(false, gl), loaded.still);
    EXPECT_EQ(b.setting(true, gl), loaded.motion);
    EXPECT_EQ(st["still"]["method"], loaded.still.method);
    EXPECT_FALSE(methods::needs_gl(b.setting(false, false).method));
    EXPECT_FALSE(methods::needs_gl(b.setting(true, false).method));
  }
  EXPECT_EQ(provisional_still, provisional_setting(false, gl));
  EXPECT_EQ(provisional_motion, provisional_setting(true, gl));
  EXPECT_LT(provisional_motion.slice_factor, provisional_still.slice_factor);
  BackgroundCalibration again(gl::Backend::automatic, o);
  again.start();
  const auto t0 = std::chrono::steady_clock::now();
  while (again.status()["state"] == "measuring" &&
         std::chrono::steady_clock::now() - t0 < std::chrono::seconds(30))
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  EXPECT_TRUE(again.status()["from_cache"].get<bool>());
}

// Going away mid-measurement stops it and caches nothing. No clock: a measurement that ran on
// to the end (the destructor joins it) would write the cache file.
TEST_F(AutoSelect, BackgroundCalibrationStopsWhenItsOwnerGoes) {
  CalibrationOptions o = options("abandoned.json");
  o.dims = {128, 128, 32};  // long enough to be mid-measurement when stopped
  o.size = 256;
  o.reps = 3;
  {
    BackgroundCalibration b(gl::Backend::automatic, o);
    b.start();
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    EXPECT_EQ(b.status()["state"], "measuring");
  }
  EXPECT_FALSE(fs::exists(o.cache_file));
}

TEST(AutoSelectJson, RoundTrip) {
  Calibration c;
  c.machine = "cpu | 2 threads | no GL";
  c.targets = {41, 31};
  c.measurements = {{{"shearwarp", 0.5}, 12.5, 38.25}, {{"reference", 1.0}, 900, 100}};
  c.still = {"reference", 1.0};
  c.motion = {"shearwarp", 0.5};
  const Calibration d = calibration_from_json(to_json(c));
  EXPECT_EQ(d.machine, c.machine);
  EXPECT_EQ(d.targets, c.targets);
  EXPECT_EQ(d.still, c.still);
  EXPECT_EQ(d.motion, c.motion);
  ASSERT_EQ(d.measurements.size(), 2u);
  EXPECT_EQ(d.measurements[0].setting, c.measurements[0].setting);
  EXPECT_DOUBLE_EQ(d.measurements[0].psnr_db, 38.25);
  EXPECT_THROW(calibration_from_json(nlohmann::json{{"machine", 3}}), std::runtime_error);
}

// "auto"'s per-scene still choice: the calibration's method first, each other usable candidate
// once, then the fastest measured; no trying where the scene is costly.
std::function<double(const std::string&)> within(double ms) {
  return [ms](const std::string&) { return ms; };
}
TEST(SceneChooser, TriesEachUsableMethodOnceThenKeepsTheFastest) {
  SceneChooser chooser({"slices2d", "shearwarp", "raycast", "slices3d"});
  const auto usable = [](const std::string& m) { return m != "slices3d"; };  // e.g. refuses the mode
  std::map<std::string, double> cost{{"slices2d", 50}, {"shearwarp", 12}, {"raycast", 30}};
  std::vector<std::string> drawn;
  for (int i = 0; i < 6; ++i) {
    const SceneChooser::Choice c = chooser.choose("scene A", "slices2d", usable, within(1000));
    const std::string& m = c.method;
    EXPECT_EQ(c.trial, i == 1 || i == 2) << i << ": only the methods not yet measured are trials";
    drawn.push_back(m);
    chooser.observe("scene A", m, cost.at(m));
  }
  EXPECT_EQ(drawn, (std::vector<std::string>{"slices2d", "shearwarp", "raycast", "shearwarp", "shearwarp",
                                             "shearwarp"}));
  // Another class starts again from the calibration's choice.
  EXPECT_EQ(chooser.choose("scene B", "slices2d", usable, within(1000)).method, "slices2d");
  // A method that turns slow for the class (a running mean) gives way to the next fastest.
  for (int i = 0; i < 4; ++i) chooser.observe("scene A", "shearwarp", 200);
  EXPECT_EQ(chooser.choose("scene A", "slices2d", usable, within(1000)).method, "raycast");
}

TEST(SceneChooser, MethodsOfAboutEqualCostDoNotFlap) {
  SceneChooser chooser({"slices2d", "shearwarp"});
  const auto usable = [](const std::string&) { return true; };
  chooser.observe("s", "slices2d", 10);
  chooser.observe("s", "shearwarp", 11);
  EXPECT_EQ(chooser.choose("s", "slices2d", usable, within(1000)).method, "slices2d");
  chooser.observe("s", "slices2d", 13);  // jitter: its mean 11.5, shearwarp 11 is within kSwitch
  EXPECT_EQ(chooser.choose("s", "slices2d", usable, within(1000)).method, "slices2d");
  chooser.observe("s", "slices2d", 40);  // really slower now: 25.75
  EXPECT_EQ(chooser.choose("s", "slices2d", usable, within(1000)).method, "shearwarp");
}

TEST(SceneChooser, ACostlySceneKeepsWhatIsMeasured) {
  SceneChooser chooser({"slices2d", "shearwarp"});
  const auto usable = [](const std::string&) { return true; };
  chooser.observe("big", "slices2d", 4000);  // over explore_ms: trying another could take longer
  EXPECT_EQ(chooser.choose("big", "slices2d", usable, within(1250)).method, "slices2d");
  const SceneChooser::Choice trial = chooser.choose("big", "slices2d", usable, within(5000));
  EXPECT_EQ(trial.method, "shearwarp");
  EXPECT_TRUE(trial.trial);
  EXPECT_EQ(trial.best_ms, 4000);
  // A trial stopped for taking too long is not tried again.
  chooser.observe("big", "shearwarp", SceneChooser::kTooSlow);
  EXPECT_EQ(chooser.choose("big", "slices2d", usable, within(5000)).method, "slices2d");
}

}  // namespace
}  // namespace ivie::autoselect
