// slices3d: GL texture-based volume rendering with planes perpendicular to the view direction
// through one 3-D texture of the field (1x the volume's memory, against slices2d's three stacks).
// Depends on: renderer/gl (context, RAII objects), renderer/core, renderer/volume.
#pragma once
#include <memory>
#include <string>

#include "renderer/core/render.h"
#include "renderer/gl/context.h"

namespace ivie {

struct Slices3dOptions {
  bool gradient_textures = true;  // as RaycastOptions::gradient_textures
  int table_size = 4096;  // entries of each classification table (sample::make_tables), linear
};

// What the renderer has done.
struct Slices3dStats {
  int texture_uploads = 0;  // 3-D textures uploaded since construction (channels, gradient)
};

class Slices3dRenderer : public Renderer {
 public:
  // Must be constructed, used and destroyed on the thread that has `context` current.
  explicit Slices3dRenderer(gl::Context& context, Slices3dOptions options = {});
  ~Slices3dRenderer() override;
  Slices3dRenderer(const Slices3dRenderer&) = delete;
  Slices3dRenderer& operator=(const Slices3dRenderer&) = delete;

  // Renders what the method registry (renderer/methods) lists for slices3d, which callers check
  // first: every mode but isosurface, with channels, shading and clipping (mip, minip and
  // average: at most 2 channels); RenderParams::slices > 0 sets the plane
  // count across the (clipped) box's depth, 0 spaces planes one unit distance apart. UserError
  // "too_large" when a field or the image exceeds the GL's limits.
  RenderResult render(const RenderInput& input, const RenderParams& params) override;
  std::string method() const override { return "slices3d"; }
  // The GL renderer string of the context.
  std::string device() const override;
  std::size_t resident_bytes() const override;
  void trim(std::size_t max_bytes) override;
  // Counters since construction.
  const Slices3dStats& stats() const;

  struct State;

 private:
  std::unique_ptr<State> s_;
};

}  // namespace ivie
