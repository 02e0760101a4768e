// The reference renderer: a CPU ray caster in double precision that follows CONTRACT.md to the
// letter; the ground truth of every accuracy test and benchmark. Depends on: renderer/core, volume.
#pragma once
#include <glm/glm.hpp>
#include <span>
#include <string>
#include <vector>

#include "renderer/core/image.h"
#include "renderer/core/render.h"

namespace ivie {

// RenderParams::step when it is 0: a quarter of the unit distance.
constexpr double kReferenceDefaultStep = 0.25;

// Front-to-back compositing stops once the transmittance 1 - A falls below this: what is left
// can move a pixel by at most this much (2.6e-4 of one 8-bit step), so it is still ground truth.
constexpr double kReferenceTermination = 1e-6;

// The same image as ReferenceRenderer::render() before 8-bit rounding, plus what it took.
struct ReferenceImage {
  ImageF linear;             // RGBA, alpha = 1 everywhere
  int samples_longest = 0;   // samples taken on the longest ray
};

class ReferenceRenderer : public Renderer {
 public:
  // `threads` = 0: std::thread::hardware_concurrency().
  explicit ReferenceRenderer(int threads = 0);

  // Renders every mode of RenderParams; the image is round(clamp(x, 0, 1) * 255) of render_linear.
  RenderResult render(const RenderInput& input, const RenderParams& params) override;
  // The render in linear floating point, for comparisons finer than 8 bits.
  ReferenceImage render_linear(const RenderInput& input, const RenderParams& params) const;
  // A pixel of the image: column x, row y (0, 0 top-left).
  struct Pixel {
    int x = 0, y = 0;
  };
  // The linear RGB render_linear() gives at each of `pixels` (the same rays), costing only
  // their samples: what target::estimate checks a frame against. Stops early (the rest black)
  // when params.cancelled says so.
  std::vector<glm::dvec3> render_pixels(const RenderInput& input, const RenderParams& params,
                                        std::span<const Pixel> pixels) const;

  std::string method() const override { return "reference"; }
  std::string device() const override;

 private:
  int threads_;
};

}  // namespace ivie
