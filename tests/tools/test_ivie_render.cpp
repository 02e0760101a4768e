// Tests that run the real ivie-render program: its output image and JSON line, and a clear
// message with exit code 2 for every user error. Depends on: ivie-render, imageio, reference.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

#include "protocol/scene.h"
#include "renderer/filters/evaluator.h"
#include "renderer/imageio/imageio.h"
#include "renderer/metrics/metrics.h"
#include "renderer/orthoview/orthoview.h"
#include "renderer/reference/reference.h"
#include "renderer/volume/demo.h"

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

struct Outcome {
  int code = -1;
  std::string out, err;
};

class IvieRender : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("ivie_render_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::string path(const std::string& name) const { return (dir_ / name).string(); }

  std::string write_scene(const json& j, const std::string& name = "scene.json") const {
    std::ofstream(path(name)) << j.dump();
    return path(name);
  }

  // Runs ivie-render with `args` (already quoted as needed), capturing stdout and stderr.
  Outcome run(const std::string& args) const {
    // XDG_CACHE_HOME: "auto"'s calibration cache stays inside the test's folder.
    const std::string cmd = "XDG_CACHE_HOME=" + path("cache") + " " + std::string(IVIE_RENDER_EXE) + " " + args +
                            " >" + path("stdout") + " 2>" + path("stderr");
    const int status = std::system(cmd.c_str());
    Outcome r;
    r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    auto slurp = [](const std::string& p) {
      std::ifstream f(p);
      std::stringstream s;
      s << f.rdbuf();
      return s.str();
    };
    r.out = slurp(path("stdout"));
    r.err = slurp(path("stderr"));
    return r;
  }

  // A small, fast scene of the demo volume.
  static json small_scene() {
    return json::parse(R"({"volume": {"path": "demo", "channel": 1},
      "camera": {"azimuth_deg": 25, "elevation_deg": 35, "zoom": 1.5},
      "transfer": {"colormap": [[160, 0, 0, 0, 0], [450, 1, 0.6, 0.1, 0.4], [900, 1, 1, 0.7, 0.9]]},
      "render": {"method": "reference"},
      "image": {"width": 48, "height": 40}})");
  }

  fs::path dir_;
};

// The exit code is 2, stderr is one line naming `needle`, and nothing crashed.
void expect_user_error(const Outcome& r, const std::string& needle) {
  EXPECT_EQ(r.code, 2) << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << r.err;
  EXPECT_EQ(r.err.rfind("ivie-render: ", 0), 0u) << r.err;
  EXPECT_EQ(r.err.find("terminate"), std::string::npos) << r.err;
  EXPECT_TRUE(r.out.empty()) << r.out;
}

}  // namespace

// The PNG it writes is exactly the library's render of the same scene, and the JSON line says so.
TEST_F(IvieRender, RendersTheSceneLikeTheLibrary) {
  const json scene = small_scene();
  const Outcome r = run("--scene " + write_scene(scene) + " --out " + path("out.png") + " --repeat 3");
  ASSERT_EQ(r.code, 0) << r.err;
  const json line = json::parse(r.out);
  EXPECT_EQ(line["method"], "reference");
  EXPECT_EQ(line["width"], 48);
  EXPECT_EQ(line["height"], 40);
  EXPECT_EQ(line["out"], path("out.png"));
  EXPECT_GT(line["slices"].get<int>(), 0);
  EXPECT_GT(line["render_ms"].get<double>(), 0.0);
  EXPECT_TRUE(line.contains("gl_renderer"));

  const ivie::Volume v = ivie::make_demo_volume();
  const auto s = ivie::protocol::parse_scene(scene);
  ivie::RenderParams p = ivie::protocol::render_params(s, v.channels[1]->box());
  const ivie::Image want = ivie::ReferenceRenderer().render({v.channels[1], nullptr}, p).image;
  const ivie::Image got = ivie::imageio::read_image(path("out.png"));
  EXPECT_EQ(got, want);
  EXPECT_GT(std::count_if(got.rgba.begin(), got.rgba.end(), [](std::uint8_t c) { return c > 50 && c < 255; }), 50);
}

// --slice writes the slice view, the library's render_slice() of the classified plane, pixel for
// pixel; a plane outside the volume or a bad axis is a usage error.
TEST_F(IvieRender, SliceViewFromTheCommandLine) {
  const json scene = small_scene();
  const Outcome r = run("--scene " + write_scene(scene) + " --out " + path("z.png") + " --slice z:20");
  ASSERT_EQ(r.code, 0) << r.err;
  const json line = json::parse(r.out);
  EXPECT_EQ(line["slice"]["axis"], "z");
  EXPECT_EQ(line["slice"]["index"], 20);

  const ivie::Volume v = ivie::make_demo_volume();
  const auto s = ivie::protocol::parse_scene(scene);
  const ivie::RenderParams p = ivie::protocol::render_params(s, v.channels[1]->box());
  int w = 0, h = 0;
  ivie::orthoview::image_size(ivie::orthoview::plane_axes(*v.channels[1], 2), w, h);
  const ivie::Image want =
      ivie::orthoview::render_slice({{v.channels[1].get(), &p.colormap, &p.point_map}}, 2, 20, w, h);
  const ivie::Image got = ivie::imageio::read_image(path("z.png"));
  EXPECT_EQ(line["width"], w);
  EXPECT_EQ(got, want);
  EXPECT_GT(std::count_if(got.rgba.begin(), got.rgba.end(), [](std::uint8_t c) { return c > 50 && c < 255; }), 50);

  const std::string base = "--scene " + write_scene(scene) + " --out " + path("bad.png");
  expect_user_error(run(base + " --slice z:100000"), "--slice");
  expect_user_error(run(base + " --slice w:3"), "--slice");
  expect_user_error(run(base + " --slice z:-1"), "--slice");
}

// --method overrides the scene's; a chain is applied; a .jpg is a JPEG.
TEST_F(IvieRender, MethodOverrideChainAndJpeg) {
  json scene = small_scene();
  scene["render"]["method"] = "slices2d";
  const Outcome plain = run("--scene " + write_scene(scene) + " --out " + path("a.png") + " --method reference");
  ASSERT_EQ(plain.code, 0) << plain.err;
  EXPECT_EQ(json::parse(plain.out)["method"], "reference");

  scene["transfer"]["chain"] = json::parse(R"([{"op": "gaussian", "sigma": [2, 2, 1]}])");
  const Outcome smooth = run("--scene " + write_scene(scene) + " --out " + path("b.jpg") + " --method reference");
  ASSERT_EQ(smooth.code, 0) << smooth.err;
  std::ifstream f(path("b.jpg"), std::ios::binary);
  EXPECT_EQ(f.get(), 0xFF);
  const ivie::Image a = ivie::imageio::read_image(path("a.png")), b = ivie::imageio::read_image(path("b.jpg"));
  EXPECT_EQ(b.width, 48);
  EXPECT_NE(a.rgba, b.rgba);  // the filter changed the picture
}

// slices2d through --gl: the GL renderer is reported and the picture is the reference's, up to
// the method's sampling error (see tests/accuracy for the thresholds' reasoning).
TEST_F(IvieRender, Slices2dThroughGl) {
  const std::string scene = write_scene(small_scene());
  const Outcome ref = run("--scene " + scene + " --out " + path("ref.png") + " --method reference");
  ASSERT_EQ(ref.code, 0) << ref.err;
  const Outcome r = run("--scene " + scene + " --out " + path("s2d.png") + " --method slices2d --gl auto");
  if (r.code == 2 && r.err.find("GL") != std::string::npos) GTEST_SKIP() << "no GL context: " << r.err;
  ASSERT_EQ(r.code, 0) << r.err;
  const json line = json::parse(r.out);
  EXPECT_EQ(line["method"], "slices2d");
  EXPECT_TRUE(line["gl_renderer"].is_string());
  EXPECT_FALSE(line["gl_renderer"].get<std::string>().empty());
  // Drawn to the scene's error target (40 dB by default): its estimate meets it.
  ASSERT_TRUE(line.contains("estimated_db")) << line.dump();
  EXPECT_GE(line["estimated_db"].get<double>(), 39.0);
  EXPECT_GT(line["slices"].get<int>(), 0);
  // tests/accuracy measures 47.7 dB for this volume and colour map at 128^2; 24 leaves room for
  // this smaller image, where a filament's error is a larger share of the pixels.
  EXPECT_GT(ivie::metrics::psnr(ivie::imageio::read_image(path("ref.png")), ivie::imageio::read_image(path("s2d.png"))),
            24.0);
  expect_user_error(run("--scene " + scene + " --out " + path("x.png") + " --method slices2d --gl vulkan"), "gl");
}

TEST_F(IvieRender, UserErrorsExitWithTwo) {
  const std::string good = write_scene(small_scene());
  expect_user_error(run("--out " + path("x.png")), "--scene");
  expect_user_error(run("--scene " + good), "--out");
  expect_user_error(run("--scene " + good + " --out " + path("x.png") + " --bogus 1"), "--bogus");
  expect_user_error(run("--scene " + good + " --out " + path("x.png") + " --repeat 0"), "--repeat");
  expect_user_error(run("--scene " + good + " --out " + path("x.bmp")), "x.bmp");
  expect_user_error(run("--scene " + path("missing.json") + " --out " + path("x.png")), "missing.json");
  expect_user_error(run("--scene " + good + " --out " + path("x.png") + " --method raytrace"), "render.method");
  std::ofstream(path("broken.json")) << "{\"volume\": ";
  expect_user_error(run("--scene " + path("broken.json") + " --out " + path("x.png")), "broken.json");

  json bad = small_scene();
  bad["image"]["widht"] = 3;
  expect_user_error(run("--scene " + write_scene(bad, "b1.json") + " --out " + path("x.png")), "image.widht");
  bad = small_scene();
  bad["volume"]["path"] = "no_such_volume.nrrd";
  expect_user_error(run("--scene " + write_scene(bad, "b2.json") + " --out " + path("x.png") + " --data-root " +
                        path("")),
                    "no_such_volume.nrrd");
  bad = small_scene();
  bad["volume"]["channel"] = 5;
  expect_user_error(run("--scene " + write_scene(bad, "b3.json") + " --out " + path("x.png")), "volume.channel");
  bad = small_scene();
  bad["transfer"]["chain"] = json::parse(R"([{"op": "gaussian", "sigma": [-1, 1, 1]}])");
  expect_user_error(run("--scene " + write_scene(bad, "b4.json") + " --out " + path("x.png")), "transfer.chain[0]");
  expect_user_error(run("--scene " + good + " --out " + path("no/such/dir/x.png")), "x.png");
}

// Every method ivie-render offers renders the scene close to the reference. Thresholds: shearwarp
// and raycast measure 45-60 dB on the demo at this size (docs/methods.md); 30 dB still catches a
// wrong camera, colour map or compositing, which fall below 20 dB. "auto" runs a calibration
// (cached under XDG_CACHE_HOME, here the test's folder) and must pick a method that meets its own
// still target of 40 dB on the calibration scene; on this scene it must at least reach 30 dB.
TEST_F(IvieRender, EveryMethodMatchesTheReference) {
  json j = small_scene();
  j["image"]["width"] = j["image"]["height"] = 128;  // filaments span pixels, as in docs/methods.md
  // An error target above the test's own bound (a still may fall 1 dB short of it).
  j["render"]["target_db"] = 32;
  const std::string scene = write_scene(j);
  const Outcome ref = run("--scene " + scene + " --out " + path("ref.png") + " --method reference");
  ASSERT_EQ(ref.code, 0) << ref.err;
  const auto truth = ivie::imageio::read_image(path("ref.png"));
  for (const std::string method : {"shearwarp", "raycast", "auto"}) {
    const std::string out = path(method + ".png");
    const Outcome r =
        run("--scene " + scene + " --out " + out + " --method " + method + (method == "auto" ? " --gl auto" : ""));
    if (method == "raycast" && r.code == 2 && r.err.find("GL") != std::string::npos) continue;  // no GL here
    ASSERT_EQ(r.code, 0) << method << ": " << r.err;
    const json line = json::parse(r.out);
    if (method != "auto") {
      EXPECT_EQ(line["method"], method);
    }
    EXPECT_GT(ivie::metrics::psnr(truth, ivie::imageio::read_image(out)), 30.0) << method;
  }
}

// "What was seen" 10 (issue 9): with --data-root, ivie-render read what the server refuses. In
// a root R, a detached NRRD header whose data file is /etc/passwd, one whose data file is a
// symlink in R to a file outside, and a volume that is itself a symlink to a file outside are
// each refused with exit code 2 and a message saying why. Not vacuous: the same header reading a
// file inside R renders, and the /etc/passwd header renders without --data-root (so each
// refusal is the confinement, not an unreadable file).
TEST_F(IvieRender, DataRootConfinesDetachedDataFilesAndSymlinks) {
  const fs::path root = dir_ / "root", outside = dir_ / "outside";
  fs::create_directories(root);
  fs::create_directories(outside);
  // 4^3 uint8 samples; "byte skip: -1" reads the last 64 bytes of the data file, whatever its size.
  const auto header = [](const std::string& data_file) {
    return "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 4 4 4\nencoding: raw\nbyte skip: -1\n"
           "data file: " +
           data_file + "\n";
  };
  const std::string samples(64, '\x80');
  std::ofstream(root / "inside.raw", std::ios::binary) << samples;
  std::ofstream(outside / "secret.raw", std::ios::binary) << samples;
  std::ofstream(root / "inside.nhdr") << header("inside.raw");
  std::ofstream(root / "passwd.nhdr") << header("/etc/passwd");
  fs::create_symlink(outside / "secret.raw", root / "link.raw");
  std::ofstream(root / "via_link.nhdr") << header("link.raw");
  std::ofstream(outside / "whole.nhdr") << header("secret.raw");
  fs::create_symlink(outside / "whole.nhdr", root / "linked.nhdr");
  ASSERT_GE(fs::file_size("/etc/passwd"), 64u) << "the test needs a readable /etc/passwd";

  const auto scene_of = [&](const std::string& volume, const std::string& file) {
    json j = small_scene();
    j["volume"] = {{"path", volume}};
    j["transfer"]["colormap"] = json::parse("[[0, 0, 0, 0, 0], [255, 1, 1, 1, 1]]");
    return write_scene(j, file);
  };
  const std::string in_root = " --data-root " + root.string();
  Outcome r = run("--scene " + scene_of("inside.nhdr", "s0.json") + " --out " + path("in.png") +
                  in_root);
  ASSERT_EQ(r.code, 0) << "a volume inside the root must render: " << r.err;
  r = run("--scene " + scene_of((root / "passwd.nhdr").string(), "s1.json") + " --out " +
          path("free.png"));
  ASSERT_EQ(r.code, 0) << "without --data-root the header is readable: " << r.err;

  for (const auto& [name, why] : std::vector<std::pair<std::string, std::string>>{
           {"passwd.nhdr", "outside the data root"},
           {"via_link.nhdr", "outside the data root"},
           {"linked.nhdr", "outside the data root"}}) {
    SCOPED_TRACE(name);
    const Outcome o = run("--scene " + scene_of(name, "s_" + name + ".json") + " --out " +
                          path("x_" + name + ".png") + in_root);
    expect_user_error(o, why);
    EXPECT_NE(o.err.find(name), std::string::npos) << "names the volume: " << o.err;
    EXPECT_FALSE(fs::exists(path("x_" + name + ".png"))) << "nothing written";
  }
}
