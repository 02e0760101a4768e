// Shear-warp volume rendering on the CPU (Lacroute & Levoy, SIGGRAPH 1994): slices of the
// principal axis composited front to back into an intermediate image on a base plane, skipping
// transparent voxels and opaque pixels, then warped to the output. Depends on: renderer/core,
// renderer/volume (docs/methods.md).
#pragma once
#include <chrono>
#include <cstdint>
#include <memory>
#include <string>

#include "renderer/core/render.h"
#include "renderer/shearwarp/factor.h"

namespace ivie {

struct ShearWarpOptions {
  // Intermediate pixels per voxel on the middle plane: 1 is Lacroute–Levoy's volume resolution;
  // more is sharper when the output magnifies the volume (and costs the square of it); 0 = auto:
  // the output's pixels per voxel there (twice that on sharp scenes), at least 1 at full quality
  // and 1/8 for fewer planes (motion frames).
  double oversample = 0.0;
  // Planes per default plane (one per unit distance along the principal axis) when
  // RenderParams::slices is 0: below 1 for motion frames.
  double plane_factor = 1.0;
  bool skip_empty = true;         // skip runs of blocks that are transparent under the colour map
  bool early_termination = true;  // stop compositing pixels once their opacity reaches threshold
  // Early termination error bound: what is skipped changes a channel by at most 1 - threshold
  // (0.001 = a quarter of an 8-bit step).
  double opacity_threshold = 0.999;
  int threads = 0;        // 0: std::thread::hardware_concurrency()
  int table_size = 4096;  // classification table entries over the field's value range
};

// What the last render did, for benchmarks and the cost model.
struct ShearWarpStats {
  int axis = 2;    // principal axis
  int planes = 0;  // planes composited
  int intermediate_width = 0, intermediate_height = 0;
  std::int64_t samples = 0;  // samples visited (classified and composited, or clipped)
  double prepare_ms = 0;     // permutation, min-max and runs rebuilt (0 when cached)
  int skip_builds = 0;       // skipping structures (min-max, dilations, runs) built this frame
  double composite_ms = 0, warp_ms = 0;
};

class ShearWarpRenderer : public Renderer {
 public:
  explicit ShearWarpRenderer(ShearWarpOptions options = {});
  ~ShearWarpRenderer() override;
  ShearWarpRenderer(ShearWarpRenderer&&) noexcept;
  ShearWarpRenderer& operator=(ShearWarpRenderer&&) noexcept;

  // Renders every mode (boundary needs RenderInput::gradient); see docs/methods.md.
  RenderResult render(const RenderInput& input, const RenderParams& params) override;
  std::string method() const override { return "shearwarp"; }
  std::string device() const override;

  const ShearWarpOptions& options() const { return options_; }
  // Changes the options; cached skipping structures stay valid.
  void set_options(const ShearWarpOptions& options) { options_ = options; }
  const ShearWarpStats& last_stats() const { return stats_; }

 private:
  // Several channels, shading, clipping, minip or average: every sample through renderer/sample.
  static bool needs_general(const RenderParams& p);
  RenderResult render_general(const RenderInput& input, const RenderParams& p,
                              const shearwarp::View& view, int threads,
                              std::chrono::steady_clock::time_point start);
  struct Cache;
  ShearWarpOptions options_;
  ShearWarpStats stats_;
  std::unique_ptr<Cache> cache_;
};

}  // namespace ivie
