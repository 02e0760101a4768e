// raycast: GPU ray casting in a fragment shader on one 3-D texture per channel, with the
// reference's midpoint sampling, the shared sample model (channels, shading, clipping), exact
// iso-surfaces, early ray termination and empty-space skipping over bricks.
// Depends on: renderer/gl (context, RAII objects), renderer/core, renderer/volume.
#pragma once
#include <memory>
#include <string>

#include "renderer/core/render.h"
#include "renderer/gl/context.h"

namespace ivie {

struct RaycastOptions {
  double step = 0.5;              // sample distance in unit distances when RenderParams::step is 0
  bool skip_empty = true;         // jump over bricks that are transparent under the colour map
  bool early_termination = true;  // stop a ray once its opacity reaches opacity_threshold
  // What termination leaves out changes a channel by at most 1 - threshold (a quarter step).
  double opacity_threshold = 0.999;
  int brick = 8;  // voxels a side of a skipping brick
  // Shading with identity point maps reads a precomputed RGB16F gradient per channel (6 bytes
  // a voxel, made once per field) instead of six more fetches per sample; false: on the fly.
  bool gradient_textures = true;
  int table_size = 4096;  // entries of each classification table (sample::make_tables), linear
};

// What the last frame did.
struct RaycastStats {
  int texture_uploads = 0;  // 3-D textures uploaded since construction (channels, gradient)
  int bricks_visible = 0, bricks = 0;  // under the last classification
};

class RaycastRenderer : public Renderer {
 public:
  // Must be constructed, used and destroyed on the thread that has `context` current.
  explicit RaycastRenderer(gl::Context& context, RaycastOptions options = {});
  ~RaycastRenderer() override;
  RaycastRenderer(const RaycastRenderer&) = delete;
  RaycastRenderer& operator=(const RaycastRenderer&) = delete;

  // Renders every mode and option (boundary needs RenderInput::gradient) within the method
  // registry's limits for raycast (renderer/methods: channels, clip planes, iso-surfaces), which
  // callers check first. UserError "too_large" when a field or the image exceeds the GL's limits.
  RenderResult render(const RenderInput& input, const RenderParams& params) override;
  std::string method() const override { return "raycast"; }
  // The GL renderer string of the context.
  std::string device() const override;
  std::size_t resident_bytes() const override;
  void trim(std::size_t max_bytes) override;

  // Counters of the last frame and since construction.
  const RaycastStats& stats() const;
  // Changes the options; uploaded textures stay (the brick mask is rebuilt if `brick` changes).
  void set_options(const RaycastOptions& options);

  struct State;

 private:
  std::unique_ptr<State> s_;
};

}  // namespace ivie
