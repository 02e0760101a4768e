// The scene: one JSON object that describes a render (CONTRACT.md), parsed and validated in this
// one place for ivie-render, the stateless render endpoint and sessions. Depends on: renderer/core,
// renderer/filters (chain), nlohmann-json.
#pragma once
#include <array>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "renderer/core/camera.h"
#include "renderer/core/colormap.h"
#include "renderer/core/render.h"
#include "renderer/filters/chain.h"

namespace ivie::protocol {

struct VolumeSpec {
  std::string path = "demo";  // name in the data root; "demo" is the embedded demo volume
  int channel = 0;
  int time = 0;  // the time point of a 4-D/5-D stack
  // volume.spacing: the voxel size [sx, sy, sz] to use instead of the file's (CONTRACT
  // "Accuracy target and large volumes"); another path drops it unless the patch gives it again.
  std::optional<std::array<double, 3>> spacing;
  bool operator==(const VolumeSpec&) const = default;
};

// Either the orbit shorthand (resolved against the volume's box) or an explicit camera.
struct CameraSpec {
  bool orbit = true;
  double azimuth_deg = 30, elevation_deg = 20, zoom = 1;
  Projection projection = Projection::perspective;
  double fov_y_deg = 30;      // explicit cameras only (orbit: 30 / zoom)
  double parallel_scale = 0;  // explicit orthographic only
  glm::dvec3 eye{0, 0, 1}, center{0}, up{0, 1, 0};
  bool operator==(const CameraSpec&) const = default;

  Camera resolve(const Box& box) const;
};

enum class ImageFormat { jpeg, png };

struct ImageSpec {
  int width = 512, height = 512;
  ImageFormat format = ImageFormat::jpeg;
  int quality = 90;                 // JPEG quality 1..100
  std::string subsampling = "420";  // JPEG chroma subsampling: "444", "422", "420", "gray"
  bool scale_bar = false;           // burn a scale bar into the frame's lower corner
  bool axes = false;                // burn an x/y/z axes triad into the frame's lower corner
  bool box = false;                 // IVIE extension: burn the volume box's outline (docs/api.md)
  bool operator==(const ImageSpec&) const = default;
};

struct RenderSpec {
  std::string method = "slices2d";
  int slices = 0;
  double step = 0;
  // render.target_db (CONTRACT "Accuracy target"): the PSNR against the reference a still at
  // slices 0 keeps, with the least work that meets it (renderer/target).
  double target_db = 40;
  Mode mode = Mode::composite;
  Classification classification = Classification::method_default;  // render.classification
  glm::dvec3 background{0.0};
  IsoParams iso;                     // render.iso as an object: the band of Mode::iso
  std::vector<IsoSurface> surfaces;  // render.iso as an array: Mode::isosurface's surfaces
  BoundaryParams boundary;
  Shading shading;  // render.shading; absent: enabled = false
  bool operator==(const RenderSpec&) const = default;
};

// One entry of `channels`: a volume channel with its own chain and colour map.
struct ChannelSpec {
  int channel = 0;
  ColorMap colormap;
  filters::Chain chain;
  bool visible = true;
  bool operator==(const ChannelSpec&) const = default;
};

struct Scene {
  VolumeSpec volume;
  CameraSpec camera;
  filters::Chain chain;
  ColorMap colormap;
  RenderSpec render;
  ImageSpec image;
  // When not empty, replaces volume.channel, chain and colormap (CONTRACT "channels").
  std::vector<ChannelSpec> channels;
  Clip clip;
  bool operator==(const Scene&) const = default;
};

// The channels a render of `s` mixes, in order: the visible entries of `channels`, or (when
// `channels` is empty) the one channel volume.channel with the transfer chain and colour map.
// Every entry hidden: the first one with a fully transparent colour map (the background shows).
std::vector<ChannelSpec> shown_channels(const Scene& s);

// The method names a scene may ask for: the registry's (renderer/methods) and "auto".
const std::vector<std::string>& known_methods();

// The default scene: demo volume, the contract's example view, a grey ramp.
Scene default_scene();
// Parses a full scene; missing keys take their defaults. Throws UserError naming the field.
Scene parse_scene(const nlohmann::json& j);
// Applies a partial scene (any subset of keys) to `base`; throws on any bad field, leaving
// nothing half-applied. A "camera" object with "eye" replaces an orbit camera and vice versa.
Scene merge_scene(const Scene& base, const nlohmann::json& patch);
nlohmann::json to_json(const Scene& s);

// The renderer's parameters for a scene on a field with the given box (camera resolved, the
// first shown channel's colour map, image size, mode, shading, surfaces, clip;
// RenderParams::channels parallel to shown_channels() when `channels` is given). The chains'
// point maps are filled in by the caller from the filters module, RenderParams::point_map and
// RenderInput::field from the first shown channel.
RenderParams render_params(const Scene& s, const Box& box);

}  // namespace ivie::protocol
