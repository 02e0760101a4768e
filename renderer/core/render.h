// What a renderer is asked (a view, a transfer function, a mode, an image size) and what it
// answers; the interface every rendering method implements. Depends on: core, volume.
#pragma once
#include <cstdint>
#include <functional>
#include <glm/glm.hpp>
#include <memory>
#include <string>
#include <vector>

#include "renderer/core/camera.h"
#include "renderer/core/colormap.h"
#include "renderer/core/image.h"
#include "renderer/volume/volume.h"

namespace ivie {

enum class Mode { composite, mip, iso, boundary };
const char* to_string(Mode m);

// The chain's folded point operations (intensity tables), applied after interpolation and before
// the colour map: `table` samples the map at n points evenly over [lo, hi], linear between, clamped.
// Empty table = identity.
struct PointMap {
  std::vector<double> table;
  double lo = 0, hi = 1;
  bool identity() const { return table.empty(); }
  double operator()(double v) const;
  bool operator==(const PointMap&) const = default;
};

// iso mode: only a band of half-width `width` (chain output units) around each value is shown:
// opacity is the colour map's times max_k max(0, 1 - |v - values[k]| / width).
struct IsoParams {
  std::vector<double> values;
  double width = 0;  // 0: 2% of the field's range
  bool operator==(const IsoParams&) const = default;
};

// boundary mode (the paper's dynamic boundary detection): opacity is the colour map's times
// clamp((g - threshold) / scale, 0, 1) where g is the gradient magnitude (physical units) at the
// sample, trilinear from RenderInput::gradient.
struct BoundaryParams {
  double threshold = 0;
  double scale = 0;  // 0: (max gradient - threshold)
  bool operator==(const BoundaryParams&) const = default;
};

struct RenderParams {
  Camera camera;
  ColorMap colormap;
  PointMap point_map;
  Mode mode = Mode::composite;
  int slices = 0;     // slice-based methods: 0 = full quality (one slice per voxel on the axis)
  double step = 0;    // ray casters: sample distance in unit distances; 0 = method default
  glm::dvec3 background{0.0};
  int width = 512;
  int height = 512;
  IsoParams iso;
  BoundaryParams boundary;
};

// The data to render: the (filtered) scalar field and, for boundary mode, its gradient magnitude.
struct RenderInput {
  RenderInput() = default;
  // The common case, {field} or {field, gradient}: volume-based data, no on-demand voxels.
  RenderInput(std::shared_ptr<const Field> f, std::shared_ptr<const Field> g = nullptr)
      : field(std::move(f)), gradient(std::move(g)) {}

  std::shared_ptr<const Field> field;
  std::shared_ptr<const Field> gradient;  // required for Mode::boundary, else may be null
  // Point-based chain evaluation (the paper's Figure 2a), for CPU renderers that support it
  // (reference): when set, voxel (i, j, k)'s value is read through this, computed on demand,
  // and `field` only gives the grid (dims, spacing) and the range.
  std::function<float(std::int64_t, std::int64_t, std::int64_t)> voxels;
};

struct RenderResult {
  Image image;
  int slices = 0;        // slices drawn (slice methods) or samples per ray on the longest ray
  double render_ms = 0;  // time inside render(), readback included
  double readback_ms = 0;
};

class Renderer {
 public:
  virtual ~Renderer() = default;
  virtual RenderResult render(const RenderInput& input, const RenderParams& params) = 0;
  // The method's name ("slices2d", "reference") and what runs it (GL renderer string, "CPU").
  virtual std::string method() const = 0;
  virtual std::string device() const = 0;
};

}  // namespace ivie
