// Movie frames: the numbered series' names, the --out targets, the orbit's cameras (against
// the contract's orbit formula, and an explicit camera's distance and up kept); ivie-render
// --frames against single renders of the same views, with the scale bar burned in (and a
// video through ffmpeg where it is installed). Depends on: tools/movie, ivie-render, GoogleTest.
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <numbers>

#include "../volume/files.h"
#include "renderer/core/errors.h"
#include "renderer/imageio/imageio.h"
#include "renderer/metrics/metrics.h"
#include "tools/movie/movie.h"

using namespace ivie;

TEST(Movie, SeriesNamesAndTargets) {
  EXPECT_EQ(movie::frame_path("frames_%04d.png", 7), "frames_0007.png");
  EXPECT_EQ(movie::frame_path("a/%d.jpg", 12), "a/12.jpg");
  EXPECT_EQ(movie::frame_path("f%3d.png", 5), "f  5.png");
  EXPECT_TRUE(movie::parse_target("orbit.mp4").video);
  EXPECT_TRUE(movie::parse_target("orbit.webm").video);
  EXPECT_FALSE(movie::parse_target("f_%04d.png").video);
  for (const char* bad : {"frames.png", "f_%d_%d.png", "f_%s.png", "f_%04d.gif", "f%%d.png"}) {
    try {
      movie::parse_target(bad);
      ADD_FAILURE() << bad;
    } catch (const UserError& e) {
      EXPECT_EQ(e.field(), "--out") << bad;
    }
  }
}

TEST(Movie, OrbitFramesTurnTheAzimuth) {
  const Box box{{0, 0, 0}, {40, 30, 20}};
  protocol::CameraSpec spec;  // orbit: azimuth 30, elevation 20
  for (int k = 0; k < 4; ++k) {
    const Camera c = movie::frame_camera(spec, box, k, 4, 360);
    // The contract's orbit: eye = centre + d (cos e sin a, sin e, cos e cos a).
    const double a = (30 + 90.0 * k) * std::numbers::pi / 180, e = 20 * std::numbers::pi / 180;
    const double d = box.radius() / std::sin(15 * std::numbers::pi / 180);
    const glm::dvec3 expect = box.center() + d * glm::dvec3(std::cos(e) * std::sin(a), std::sin(e),
                                                            std::cos(e) * std::cos(a));
    EXPECT_NEAR(glm::length(c.eye - expect), 0, 1e-9 * d) << k;
  }
  // An explicit camera turns about its up vector through its centre: same distance, same up,
  // a quarter turn moves the eye by d sqrt(2).
  protocol::CameraSpec exp;
  exp.orbit = false;
  exp.eye = {20, 15, 100}, exp.center = {20, 15, 10}, exp.up = {0, 1, 0};
  const Camera c0 = movie::frame_camera(exp, box, 0, 4, 360),
               c1 = movie::frame_camera(exp, box, 1, 4, 360);
  EXPECT_NEAR(glm::length(c1.eye - c1.center), 90, 1e-9);
  EXPECT_NEAR(glm::length(c1.eye - c0.eye), 90 * std::sqrt(2.0), 1e-9);
  EXPECT_NEAR(c1.eye.y, 15, 1e-9);
  EXPECT_EQ(c1.up, c0.up);
}

namespace {

namespace fs = std::filesystem;

// A folder for one test's files, removed afterwards.
struct Folder {
  fs::path dir = fs::temp_directory_path() / ("ivie_movie_" + std::to_string(::getpid()));
  Folder() { fs::create_directories(dir); }
  ~Folder() { fs::remove_all(dir); }
  std::string at(const std::string& name) const { return (dir / name).string(); }
  std::string scene(const nlohmann::json& j, const std::string& name) const {
    std::ofstream(at(name)) << j.dump();
    return at(name);
  }
};

int render(const std::string& args, const Folder& f) {
  const std::string cmd =
      std::string(IVIE_RENDER_EXE) + " " + args + " >" + f.at("stdout") + " 2>" + f.at("stderr");
  return std::system(cmd.c_str());
}

nlohmann::json small_scene(double azimuth) {
  return {{"volume", {{"path", "demo"}}},
          {"camera", {{"azimuth_deg", azimuth}, {"elevation_deg", 20}}},
          {"transfer", {{"colormap", {{160, 0, 0, 0, 0}, {900, 1, 1, 1, 0.5}}}}},
          {"render", {{"method", "shearwarp"}}},
          {"image", {{"width", 64}, {"height", 48}, {"scale_bar", true}}}};
}

}  // namespace

TEST(Movie, IvieRenderFramesAreTheOrbitsViews) {
  const Folder f;
  ASSERT_EQ(render("--scene " + f.scene(small_scene(10), "s.json") +
                       " --frames 4 --orbit-deg 120 --out " + f.at("f_%02d.png"),
                   f),
            0);
  std::ifstream err(f.at("stderr"));
  const std::string progress((std::istreambuf_iterator<char>(err)), {});
  EXPECT_NE(progress.find("frame 4/4"), std::string::npos) << progress;
  // Frame k shows azimuth 10 + 30 k: the image of one render of that view, within what the error
  // target allows each (a movie's frames start on the rung the frames before them learned; a
  // single render climbs afresh). The next view's render is far from it: not vacuous.
  for (int k = 0; k < 4; ++k) {
    ASSERT_EQ(render("--scene " + f.scene(small_scene(10 + 30 * k), "one.json") + " --out " +
                         f.at("one.png"),
                     f),
              0);
    const Image frame = imageio::read_image(movie::frame_path(f.at("f_%02d.png"), k));
    const double same = metrics::psnr(frame, imageio::read_image(f.at("one.png")));
    EXPECT_GE(same, 35.0) << k;
    ASSERT_EQ(render("--scene " + f.scene(small_scene(10 + 30 * k + 15), "next.json") +
                         " --out " + f.at("next.png"),
                     f),
              0);
    EXPECT_LT(metrics::psnr(frame, imageio::read_image(f.at("next.png"))), same - 5) << k;
    // The scale bar is burned in: pure white pixels (the demo renders no pure white).
    int white = 0;
    for (std::size_t i = 0; i + 3 < frame.rgba.size(); i += 4)
      white += frame.rgba[i] == 255 && frame.rgba[i + 1] == 255 && frame.rgba[i + 2] == 255;
    EXPECT_GT(white, 8) << k;
  }
  EXPECT_FALSE(fs::exists(movie::frame_path(f.at("f_%02d.png"), 4)));
}

TEST(Movie, IvieRenderVideoThroughFfmpeg) {
  if (!movie::ffmpeg_available()) GTEST_SKIP() << "ffmpeg is not installed";
  const Folder f;
  for (const char* name : {"o.mp4", "o.webm"}) {
    ASSERT_EQ(
        render("--scene " + f.scene(small_scene(0), "s.json") + " --frames 6 --out " + f.at(name),
               f),
        0)
        << name;
    // ffprobe (ffmpeg's package) reads the file back: one video stream of 6 frames, 64 x 48.
    const std::string probe =
        "ffprobe -v error -count_frames -show_entries "
        "stream=codec_name,width,height,nb_read_frames -of csv=p=0 " +
        f.at(name) + " > " + f.at("probe");
    ASSERT_EQ(std::system(probe.c_str()), 0) << name;
    std::ifstream in(f.at("probe"));
    const std::string line((std::istreambuf_iterator<char>(in)), {});
    EXPECT_EQ(line, std::string(name).ends_with("mp4") ? "h264,64,48,6\n" : "vp9,64,48,6\n");
  }
  // An odd size is padded to even (4:2:0 chroma) rather than refused by the encoder.
  nlohmann::json odd = small_scene(0);
  odd["image"]["width"] = 63;
  ASSERT_EQ(
      render("--scene " + f.scene(odd, "odd.json") + " --frames 2 --out " + f.at("odd.mp4"), f), 0);
}

TEST(Movie, IvieRenderOpensATwoChannelStackInItsColours) {
  const std::string spots = std::string(IVIE_SHARED_DATA) + "/xyzc_16bit__spots.tif";
  if (!fs::exists(spots)) GTEST_SKIP() << spots << " absent";
  const Folder f;
  // No transfer function: the file's LUTs (green, blue) with percentile contrast, as the server.
  const nlohmann::json scene = {{"volume", {{"path", spots}}},
                                {"render", {{"method", "reference"}}},
                                {"image", {{"width", 40}, {"height", 40}}}};
  ASSERT_EQ(render("--scene " + f.scene(scene, "s.json") + " --out " + f.at("s.png"), f), 0);
  const Image im = imageio::read_image(f.at("s.png"));
  double r = 0, g = 0, b = 0;
  for (std::size_t i = 0; i + 3 < im.rgba.size(); i += 4)
    r += im.rgba[i], g += im.rgba[i + 1], b += im.rgba[i + 2];
  // Both channels show (green and blue well above zero) and nothing is red.
  EXPECT_GT(g, 40.0 * 40 * 5) << r << " " << g << " " << b;
  EXPECT_GT(b, 40.0 * 40 * 5) << r << " " << g << " " << b;
  EXPECT_EQ(r, 0);
}

// --over-time: a movie through every time point of a time-lapse stack, each an equal share of
// the frames; with --orbit-deg 0 the view stays, so frames of one time point are identical and
// each equals a single render of that volume.time.
TEST(Movie, IvieRenderOverTimeStepsThroughEveryTimePoint) {
  const Folder f;
  test::TiffSpec t;
  t.width = t.height = 20;
  t.bits = 8;
  t.pages = 5 * 3;  // 5 slices x 3 frames
  t.description = "ImageJ=1.54f\nimages=15\nslices=5\nframes=3\nhyperstack=true\n";
  // A square that widens with the time point.
  t.value = [](std::uint32_t page, std::uint32_t x, std::uint32_t y) {
    const std::uint32_t half = 2 + 3 * (page / 5);
    return x + half >= 10 && x <= 10 + half && y + half >= 10 && y <= 10 + half ? 220.0 : 5.0;
  };
  test::write_tiff(f.at("grow.tif"), t);
  nlohmann::json scene = {{"volume", {{"path", f.at("grow.tif")}}},
                          {"camera", {{"azimuth_deg", 0}, {"elevation_deg", 0}}},
                          {"transfer", {{"colormap", {{20, 0, 0, 0, 0}, {200, 1, 1, 1, 0.5}}}}},
                          {"render", {{"method", "shearwarp"}}},
                          {"image", {{"width", 48}, {"height", 48}}}};
  ASSERT_EQ(render("--scene " + f.scene(scene, "s.json") +
                       " --frames 6 --orbit-deg 0 --over-time --out " + f.at("f_%02d.png"),
                   f),
            0);
  std::vector<double> lit;
  for (int k = 0; k < 6; ++k) {
    const Image frame = imageio::read_image(movie::frame_path(f.at("f_%02d.png"), k));
    if (k % 2 == 1) {
      EXPECT_EQ(frame, imageio::read_image(movie::frame_path(f.at("f_%02d.png"), k - 1))) << k;
    }
    double sum = 0;
    for (std::size_t i = 0; i + 3 < frame.rgba.size(); i += 4) sum += frame.rgba[i];
    lit.push_back(sum);
  }
  EXPECT_LT(lit[0] * 1.5, lit[2]) << "time point 1 shows the wider square";
  EXPECT_LT(lit[2] * 1.3, lit[4]) << "time point 2 wider still";
  scene["volume"]["time"] = 1;
  ASSERT_EQ(render("--scene " + f.scene(scene, "one.json") + " --out " + f.at("one.png"), f), 0);
  EXPECT_EQ(imageio::read_image(f.at("one.png")),
            imageio::read_image(movie::frame_path(f.at("f_%02d.png"), 2)));
  // Fewer frames than time points, and --over-time without a movie, are usage errors (exit 2).
  EXPECT_EQ(
      WEXITSTATUS(render(
          "--scene " + f.at("s.json") + " --frames 2 --over-time --out " + f.at("g_%02d.png"), f)),
      2);
  EXPECT_EQ(
      WEXITSTATUS(render("--scene " + f.at("s.json") + " --over-time --out " + f.at("h.png"), f)),
      2);
}
