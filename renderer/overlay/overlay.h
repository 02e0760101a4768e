// Orientation and measurement burned into a frame (CONTRACT "image.scale_bar" / "image.axes",
// and IVIE's "image.box"): a scale bar of a round length in the volume's unit in the lower right
// corner, an x/y/z axes triad in the lower left, the volume's box outline. Depends on:
// renderer/core (camera, image), renderer/overlay/font.
#pragma once
#include <glm/glm.hpp>
#include <optional>
#include <string>

#include "renderer/core/camera.h"
#include "renderer/core/image.h"

namespace ivie::overlay {

struct Options {
  bool scale_bar = false;
  bool axes = false;
  bool box = false;  // the box's twelve edges (IVIE extension, docs/api.md)
  bool any() const { return scale_bar || axes || box; }
  bool operator==(const Options&) const = default;
};

// Where a world point lands in a width x height image of `camera`, in continuous image
// coordinates (pixel (i, j) covers [i, i+1) x [j, j+1), row 0 at the top, as CameraRays), and its
// depth along the view direction; nothing for a perspective point at or behind the eye.
struct Projected {
  glm::dvec2 pixel;
  double depth;
};
std::optional<Projected> project(const Camera& camera, int width, int height, const glm::dvec3& p);

// World units per pixel at the box centre's depth (perspective) or anywhere (orthographic).
double world_per_pixel(const Camera& camera, int height, const Box& box);

// The scale bar for a view: the largest round length (1, 2 or 5 times a power of ten) whose bar
// is at most a quarter of the image width, its length in pixels and its label ("10 µm").
struct ScaleBar {
  double length = 0;  // world units
  double pixels = 0;
  std::string label;
};
ScaleBar scale_bar(const Camera& camera, int width, int height, const Box& box,
                   const std::string& unit);

// The length's label: the number without trailing zeros (0.5, 20, 1000) and the unit.
std::string length_label(double length, const std::string& unit);

// Where the pieces go in a width x height frame: the corner margin, the text and line scale (font
// pixels per image pixel), the triad's origin and arrow length, all in pixels.
struct Layout {
  int margin = 0;
  int scale = 1;
  glm::dvec2 triad_origin{0.0};
  double arrow = 0;
};
Layout layout(int width, int height);

// The colours of the x, y and z arrows and labels.
constexpr std::uint8_t kAxisColors[3][3] = {{255, 64, 64}, {64, 230, 64}, {90, 140, 255}};

// Draws what `options` asks into `image` (the frame of `camera` showing `box`).
void draw(Image& image, const Camera& camera, const Box& box, const std::string& unit,
          const Options& options);

}  // namespace ivie::overlay
