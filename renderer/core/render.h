// What a renderer is asked (a view, a transfer function, a mode, an image size) and what it
// answers; the interface every rendering method implements. Depends on: core (a Field is only
// named here: renderer/volume, which builds on core, defines it).
#pragma once
#include <cstdint>
#include <functional>
#include <glm/glm.hpp>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "renderer/core/camera.h"
#include "renderer/core/colormap.h"
#include "renderer/core/image.h"

namespace ivie {

struct Field;  // renderer/volume/volume.h

// composite/mip/iso/boundary: the original modes; minip, average and isosurface: CONTRACT.md
// "Microscopy scene fields".
enum class Mode { composite, mip, iso, boundary, minip, average, isosurface };
const char* to_string(Mode m);

// The chain's folded point operations (intensity tables), applied after interpolation and before
// the colour map: `table` samples the map at n points evenly over [lo, hi], linear between,
// clamped; NaN maps to NaN. Empty table = identity.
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
  double width = 0;  // 0: 2% of each channel's chain output range (sample::iso_width)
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

// render.shading: a Blinn–Phong headlight on the normalised gradient of each channel's chain
// output (central differences, physical units); colour = c (ambient + diffuse |n.l|) +
// specular |n.h|^shininess; a sample whose gradient magnitude is below 1e-6 of the field's range
// per unit distance is unshaded.
struct Shading {
  bool enabled = false;
  double ambient = 0.3, diffuse = 0.7, specular = 0.2, shininess = 16;
  bool operator==(const Shading&) const = default;
};

// One surface of isosurface mode: where the (chain output) field crosses `value`, coloured
// `color`, shaded, composited front to back with `opacity`.
struct IsoSurface {
  double value = 0;
  glm::dvec3 color{1.0};
  double opacity = 1;
  bool operator==(const IsoSurface&) const = default;
};

// clip: only points inside `box` (when set, world units) and with a x + b y + c z + d >= 0 for
// every plane (a, b, c, d) are rendered.
struct Clip {
  std::optional<Box> box;
  std::vector<glm::dvec4> planes;
  bool active() const { return box.has_value() || !planes.empty(); }
  bool keeps(const glm::dvec3& x) const;
  bool operator==(const Clip&) const = default;
};

// One channel's classification (CONTRACT "channels"): its colour map and its chain's folded
// point map.
struct ChannelParams {
  ColorMap colormap;
  PointMap point_map;
  bool operator==(const ChannelParams&) const = default;
};

// render.classification (docs/sample.md).
enum class Classification { method_default, preintegrated, post };

struct RenderParams {
  Camera camera;
  ColorMap colormap;
  PointMap point_map;
  Mode mode = Mode::composite;
  // Composite mode: classify each ray segment between consecutive samples whole, its value
  // linear along it (pre-integrated classification, renderer/sample/preintegrate.h), or the
  // samples alone (post); method_default: what the method does best (docs/sample.md).
  Classification classification = Classification::method_default;
  int slices = 0;   // slice-based methods: 0 = full quality (one slice per voxel on the axis)
  // Slice-based methods at slices 0: at least this many slices per full-quality slice (auto's
  // still setting); the pixel-footprint rule (footprint_factor) may ask for more. >= 1.
  double slice_factor = 1.0;
  double step = 0;  // ray casters: sample distance in unit distances; 0 = method default
  glm::dvec3 background{0.0};
  int width = 512;
  int height = 512;
  // Polled between units of work (rows, slabs, tiles): true stops the render early (the image
  // is then incomplete: the caller discards it). Empty: never.
  std::function<bool()> cancelled;
  IsoParams iso;
  BoundaryParams boundary;
  // Several channels mixed per sample (CONTRACT "channels"), parallel to RenderInput::channels.
  // Empty: one channel, `colormap` and `point_map` above on RenderInput::field. Given:
  // `colormap` and `point_map` are channels[0]'s, as RenderInput::field is its channels[0]
  // (protocol::render_params and its callers keep them so), so a method may draw one channel
  // from either.
  std::vector<ChannelParams> channels;
  Shading shading;
  std::vector<IsoSurface> surfaces;  // isosurface mode, on the first channel
  Clip clip;
};

// Moves the world `p` is set in by `by`: its camera, clip box and clip planes, so that a region
// of a volume, its voxel (0,0,0) at the origin, is drawn as it lies in the whole volume.
void shift_world(RenderParams& p, const glm::dvec3& by);

// Whether a method whose own default is `method_default` pre-integrates the frame of `p`.
inline bool preintegrates(const RenderParams& p, bool method_default) {
  return p.mode == Mode::composite &&
         (p.classification == Classification::preintegrated ||
          (p.classification == Classification::method_default && method_default));
}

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
  // Several channels (same grid), parallel to RenderParams::channels; `field` is channels[0].
  std::vector<std::shared_ptr<const Field>> channels;
};

// One channel as a renderer sees it: the field and its classification.
struct ChannelView {
  const Field* field;
  const ColorMap* colormap;
  const PointMap* point_map;
};
// The channels a render mixes: RenderInput::channels with RenderParams::channels, or the one
// channel (input.field, params.colormap, params.point_map) when params.channels is empty.
std::vector<ChannelView> channel_views(const RenderInput& input, const RenderParams& params);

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
  // Bytes the renderer keeps between frames (textures, tables, targets; an estimate): counted in
  // the server's memory budget.
  virtual std::size_t resident_bytes() const { return 0; }
  // Drops what it keeps between frames (least recently used first) until resident_bytes() is at
  // most `max_bytes`, keeping what the last frame drew.
  virtual void trim(std::size_t /*max_bytes*/) {}
};

}  // namespace ivie
