// Orbit cameras, output targets and the frame writer (image files or ffmpeg through a pipe).
// Depends on: protocol, renderer/{core,imageio}, POSIX popen.
#include "tools/movie/movie.h"

#include <cstdlib>
#include <cstring>
#include <glm/gtc/matrix_transform.hpp>
#include <regex>

#include "renderer/core/errors.h"
#include "renderer/imageio/imageio.h"

namespace ivie::movie {

namespace {
const std::regex kConversion(R"(%(0?[1-9]?)d)");

std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}
}  // namespace

Camera frame_camera(const protocol::CameraSpec& spec, const Box& box, int k, int frames,
                    double degrees) {
  const double turn = frames > 0 ? degrees * k / frames : 0.0;
  if (spec.orbit) {
    protocol::CameraSpec s = spec;
    s.azimuth_deg += turn;
    return s.resolve(box);
  }
  Camera c = spec.resolve(box);
  const glm::dmat4 r = glm::rotate(glm::dmat4(1.0), glm::radians(turn), glm::normalize(c.up));
  c.eye = c.center + glm::dvec3(r * glm::dvec4(c.eye - c.center, 0.0));
  return c;
}

Target parse_target(const std::string& out) {
  auto ends = [&](const char* ext) { return out.size() > std::strlen(ext) && out.ends_with(ext); };
  if (ends(".mp4") || ends(".webm")) return {true, out};
  const auto n = std::distance(std::sregex_iterator(out.begin(), out.end(), kConversion),
                               std::sregex_iterator());
  const std::string rest = std::regex_replace(out, kConversion, "");
  if (n != 1 || rest.find('%') != std::string::npos)
    throw UserError("usage", "--out",
                    "--out " + out +
                        ": with --frames, a numbered image pattern with one %d or %0Nd "
                        "(frames_%04d.png) or a .mp4 or .webm video");
  if (!(ends(".png") || ends(".jpg") || ends(".jpeg")))
    throw UserError("usage", "--out", "--out " + out + ": the series must be .png or .jpg");
  return {false, out};
}

std::string frame_path(const std::string& pattern, int k) {
  std::smatch m;
  if (!std::regex_search(pattern, m, kConversion)) return pattern;
  const std::string flags = m[1].str();  // "", "0", "4" or "04"
  const bool zero = !flags.empty() && flags[0] == '0';
  const std::string digits = zero ? flags.substr(1) : flags;
  const std::size_t width = digits.empty() ? 0 : static_cast<std::size_t>(std::stoi(digits));
  std::string number = std::to_string(k);
  if (number.size() < width) number.insert(0, width - number.size(), zero ? '0' : ' ');
  return m.prefix().str() + number + m.suffix().str();
}

bool ffmpeg_available() { return std::system("ffmpeg -version > /dev/null 2>&1") == 0; }

Writer::Writer(Target target, int width, int height, double fps, int quality)
    : target_(std::move(target)), width_(width), height_(height), quality_(quality) {
  if (!target_.video) return;
  if (!ffmpeg_available())
    throw UserError("usage", "--out",
                    "--out " + target_.path +
                        ": videos are encoded by ffmpeg, which is not on "
                        "PATH (apt-get install ffmpeg), or write a numbered .png series");
  const bool webm = target_.path.ends_with(".webm");
  // yuv420p: what players expect; crf: visually lossless for H.264 (18) and VP9 (24).
  const std::string codec =
      webm ? "-c:v libvpx-vp9 -crf 24 -b:v 0" : "-c:v libx264 -crf 18 -preset medium";
  const std::string cmd =
      "ffmpeg -loglevel error -y -f rawvideo -pix_fmt rgba -s " + std::to_string(width) + "x" +
      std::to_string(height) + " -r " + std::to_string(fps) + " -i - " + codec +
      // 4:2:0 needs even sides: an odd one gets a black row or column.
      " -vf 'pad=ceil(iw/2)*2:ceil(ih/2)*2' -pix_fmt yuv420p " + shell_quote(target_.path);
  pipe_ = popen(cmd.c_str(), "w");
  if (!pipe_) throw UserError("usage", "--out", "--out " + target_.path + ": cannot start ffmpeg");
}

Writer::~Writer() {
  if (pipe_) pclose(pipe_);
}

void Writer::write(const Image& frame) {
  if (!target_.video) {
    imageio::write_image(frame_path(target_.path, next_++), frame, quality_);
    return;
  }
  if (frame.width != width_ || frame.height != height_ ||
      std::fwrite(frame.rgba.data(), 1, frame.rgba.size(), pipe_) != frame.rgba.size())
    throw UserError("usage", "--out", "--out " + target_.path + ": ffmpeg stopped reading frames");
  ++next_;
}

void Writer::close() {
  if (!pipe_) return;
  const int status = pclose(pipe_);
  pipe_ = nullptr;
  if (status != 0)
    throw UserError(
        "usage", "--out",
        "--out " + target_.path + ": ffmpeg failed (status " + std::to_string(status) + ")");
}

}  // namespace ivie::movie
