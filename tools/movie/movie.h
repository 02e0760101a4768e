// Server-less movies for scripts (issue 11 item 9): the camera of each frame of an orbit, the
// --out target (a numbered image series or an MP4/WebM through Debian's ffmpeg run as a process)
// and its writer. Depends on: protocol (camera spec), renderer/{core,imageio}.
#pragma once
#include <cstdio>
#include <memory>
#include <string>

#include "protocol/scene.h"
#include "renderer/core/image.h"

namespace ivie::movie {

// Frame k of `frames` turned by k * degrees / frames from the scene's camera: the orbit
// shorthand's azimuth grows (VTK's Azimuth: about the box's vertical through its centre); an
// explicit camera's eye turns about its up vector through its centre.
Camera frame_camera(const protocol::CameraSpec& spec, const Box& box, int k, int frames,
                    double degrees);

// Where frames go: a numbered series (`pattern` has one printf integer conversion, %d or %0Nd,
// e.g. frames_%04d.png) or a video file (.mp4 H.264 or .webm VP9). UserError naming "--out"
// for anything else.
struct Target {
  bool video = false;
  std::string path;
};
Target parse_target(const std::string& out);

// The series' file name of frame k: the pattern's conversion replaced by k.
std::string frame_path(const std::string& pattern, int k);

// True when `ffmpeg` runs (on PATH).
bool ffmpeg_available();

// Writes the frames of a target in order: image files, or raw RGBA piped into ffmpeg (which
// must be on PATH: UserError "--out" otherwise). close() waits for the encoder.
class Writer {
 public:
  Writer(Target target, int width, int height, double fps, int quality);
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;
  void write(const Image& frame);
  // Ends the video (UserError when ffmpeg failed); nothing for a series.
  void close();

 private:
  Target target_;
  int width_, height_, quality_, next_ = 0;
  FILE* pipe_ = nullptr;
};

}  // namespace ivie::movie
