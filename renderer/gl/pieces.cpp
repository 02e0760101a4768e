// Frames drawn in pieces that poll RenderParams::cancelled between them. Depends on: GL fences.
#include "renderer/gl/pieces.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <memory>

namespace ivie::gl {

namespace {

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

int piece_count(double samples, std::size_t items) {
  if (!(samples > kPieceSamples) || items <= 1) return 1;
  const double pieces = std::ceil(samples / kPieceSamples);
  return static_cast<int>(std::min({pieces, static_cast<double>(items), 1e6}));
}

bool draw_in_pieces(const Api& gl, std::size_t n, int pieces, std::size_t granule,
                    const std::function<bool()>& cancelled,
                    const std::function<void(std::size_t first, std::size_t count)>& draw) {
  assert(granule >= 1 && "gl::draw_in_pieces(): a granule of at least one item");
  if (n == 0) return true;
  if (!cancelled || pieces <= 1) {
    draw(0, n);
    return true;
  }
  const std::size_t granules = (n + granule - 1) / granule;
  const auto runs = std::min(static_cast<std::size_t>(pieces), granules);
  std::unique_ptr<Fence> previous;
  for (std::size_t r = 0; r < runs; ++r) {
    // Run r holds granules [r * granules / runs, (r + 1) * granules / runs).
    const std::size_t first = r * granules / runs * granule;
    const std::size_t end = std::min(n, (r + 1) * granules / runs * granule);
    draw(first, end - first);
    if (r + 1 == runs) break;
    auto fence = std::make_unique<Fence>(gl);
    gl.Flush();
    if (previous) previous->wait();
    previous = std::move(fence);
    if (cancelled()) return false;
  }
  return true;
}

}  // namespace ivie::gl
