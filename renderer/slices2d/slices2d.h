// The paper's renderer: shear-warp with 2-D textures. Axis-aligned stacks of 2-D textures drawn
// as blended, textured slices into a float target: plain frames through look-up textures
// (post-classified, opacity corrected per pixel, or pre-integrated), the rest through the shared
// GLSL sample model. Depends on: renderer/gl, renderer/core, renderer/volume.
#pragma once
#include <cstdint>
#include <memory>
#include <string>

#include "renderer/core/render.h"
#include "renderer/gl/context.h"

namespace ivie {

struct Slices2dOptions {
  int cache_fields = 4;     // fields whose stacks stay resident (LRU; a gradient is a field too)
  bool half_float = false;  // accumulate in RGBA16F instead of RGBA32F (for measurements only:
                            // it loses tiny per-slice opacities, see docs/slices2d.md)
};

// What the last frame did, and counters since construction.
struct Slices2dStats {
  int axis = -1;       // the stack drawn: 0 = x, 1 = y, 2 = z
  int slices = 0;      // slices planned (RenderResult::slices)
  int drawn = 0;       // slices with something drawn (a transparent slice is skipped)
  int rectangles = 0;  // rectangles drawn: runs of tiles that are not transparent
  std::uint64_t texture_uploads = 0;  // stacks uploaded (one per field and axis, first use)
  std::uint64_t lut_uploads = 0;      // look-up table uploads (one per transfer-function change)
};

class Slices2dRenderer : public Renderer {
 public:
  // Must be constructed, used and destroyed on the thread that has `context` current; the
  // context must outlive the renderer.
  explicit Slices2dRenderer(gl::Context& context, Slices2dOptions options = {});
  ~Slices2dRenderer() override;
  Slices2dRenderer(const Slices2dRenderer&) = delete;
  Slices2dRenderer& operator=(const Slices2dRenderer&) = delete;

  // Renders what the method registry (renderer/methods) lists for slices2d, which callers check
  // first (methods::require_supported): every Mode but isosurface, at most 2 channels in mip,
  // minip and average and as many as the default stack cache holds otherwise (4, less a boundary
  // gradient): the paper's look-up tables for plain frames, the shared GLSL sample model
  // (renderer/sample/glsl.h) for channels, shading, clipping, minip, average and float data.
  // Throws UserError "too_large" for an image or volume beyond the GL's limits.
  RenderResult render(const RenderInput& input, const RenderParams& params) override;
  std::string method() const override { return "slices2d"; }
  // The GL_RENDERER string.
  std::string device() const override;
  std::size_t resident_bytes() const override;
  void trim(std::size_t max_bytes) override;
  const Slices2dStats& stats() const;

 private:
  struct State;
  std::unique_ptr<State> s_;
};

}  // namespace ivie
