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
  int table_size = 4096;  // classification entries over the field's range (nearest)
};

// What the renderer has done.
struct Slices3dStats {
  int texture_uploads = 0;  // 3-D textures uploaded since construction
};

class Slices3dRenderer : public Renderer {
 public:
  // Must be constructed, used and destroyed on the thread that has `context` current.
  explicit Slices3dRenderer(gl::Context& context, Slices3dOptions options = {});
  ~Slices3dRenderer() override;
  Slices3dRenderer(const Slices3dRenderer&) = delete;
  Slices3dRenderer& operator=(const Slices3dRenderer&) = delete;

  // Renders composite and mip (UserError "unsupported" for other modes); RenderParams::slices > 0
  // sets the plane count across the box's depth, 0 spaces planes one unit distance apart.
  // UserError "too_large" when the field or image exceeds the GL's limits.
  RenderResult render(const RenderInput& input, const RenderParams& params) override;
  std::string method() const override { return "slices3d"; }
  // The GL renderer string of the context.
  std::string device() const override;
  // Counters since construction.
  const Slices3dStats& stats() const;

  struct State;

 private:
  std::unique_ptr<State> s_;
};

}  // namespace ivie
