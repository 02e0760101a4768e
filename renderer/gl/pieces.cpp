// Frames drawn in pieces that poll RenderParams::cancelled between them, each piece sized from
// the time the one before it took. Depends on: GL fences.
#include "renderer/gl/pieces.h"

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cmath>
#include <memory>

#include "renderer/gl/objects.h"

namespace ivie::gl {

namespace {

using Clock = std::chrono::steady_clock;

// A fence sync object, deleted when it goes (GL 3.2 core).
class Fence {
 public:
  explicit Fence(const Api& gl) : gl_(gl), sync_(gl.FenceSync(GL_SYNC_GPU_COMMANDS_COMPLETE, 0)) {}
  ~Fence() { gl_.DeleteSync(sync_); }
  Fence(const Fence&) = delete;
  Fence& operator=(const Fence&) = delete;
  // Blocks until the commands before the fence are done (flushes them first).
  void wait() const {
    constexpr GLuint64 kForever = ~GLuint64{0};
    while (gl_.ClientWaitSync(sync_, GL_SYNC_FLUSH_COMMANDS_BIT, kForever) == GL_TIMEOUT_EXPIRED) {
    }
  }

 private:
  const Api& gl_;
  GLsync sync_;
};

}  // namespace

bool draw_in_pieces(const Api& gl, std::size_t n, double samples, std::size_t granule,
                    const std::function<bool()>& cancelled,
                    const std::function<void(std::size_t first, std::size_t count)>& draw) {
  assert(granule >= 1 && "gl::draw_in_pieces(): a granule of at least one item");
  if (n == 0) return true;
  if (!cancelled || !(samples > kFirstPieceSamples) || n <= granule) {
    draw(0, n);
    return true;
  }
  const double per_item = samples / static_cast<double>(n);
  // `s` samples' worth of items, whole granules, at least one.
  const auto items_for = [&](double s) {
    const double granules = std::ceil(s / per_item / static_cast<double>(granule));
    return static_cast<std::size_t>(std::clamp(granules, 1.0, static_cast<double>(n))) * granule;
  };
  std::size_t size = items_for(kFirstPieceSamples);
  std::unique_ptr<Fence> previous;
  std::size_t previous_count = 0;
  auto previous_done = Clock::now();
  for (std::size_t first = 0; first < n;) {
    const std::size_t count = std::min(size, n - first);
    draw(first, count);
    first += count;
    if (first >= n) break;
    auto fence = std::make_unique<Fence>(gl);
    gl.Flush();
    if (previous) {
      previous->wait();
      // The device worked on the previous run from the end of the one before it (or the start).
      const auto now = Clock::now();
      const double ms =
          std::max(std::chrono::duration<double, std::milli>(now - previous_done).count(), 0.01);
      previous_done = now;
      const double scale = std::clamp(kPieceMs / ms, 0.25, 4.0);
      size = items_for(static_cast<double>(previous_count) * per_item * scale);
    }
    previous = std::move(fence);
    previous_count = count;
    if (cancelled()) return false;
  }
  return true;
}

double end_frame(const Api& gl, bool whole, int width, int height, Image& image,
                 const char* where) {
  gl.Finish();
  if (whole) return read_rgba8(gl, width, height, image, where);
  image = Image(width, height);
  gl.BindFramebuffer(GL_FRAMEBUFFER, 0);
  return 0;
}

}  // namespace ivie::gl
