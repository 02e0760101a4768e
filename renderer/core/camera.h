// The contract's camera (VTK conventions): explicit eye/center/up or the orbit shorthand,
// and the per-pixel rays and GL matrices every renderer derives from it. Depends on: GLM.
#pragma once
#include <glm/glm.hpp>
#include <optional>
#include <span>

namespace ivie {

// The axis-aligned box of a volume in world units: [0,(n-1)s] per axis.
struct Box {
  glm::dvec3 lo{0.0};
  glm::dvec3 hi{0.0};
  glm::dvec3 center() const { return 0.5 * (lo + hi); }
  double radius() const { return 0.5 * glm::length(hi - lo); }  // half the diagonal
  bool operator==(const Box&) const = default;
};

enum class Projection { perspective, orthographic };

struct Camera {
  glm::dvec3 eye{0, 0, 1};
  glm::dvec3 center{0, 0, 0};
  glm::dvec3 up{0, 1, 0};
  Projection projection = Projection::perspective;
  double fov_y_deg = 30.0;     // perspective: full vertical field of view
  double parallel_scale = 1.0;  // orthographic: half the view height in world units
  bool operator==(const Camera&) const = default;
};

// VTK's ResetCamera(); Azimuth(a); Elevation(e); OrthogonalizeViewUp(); Zoom(z) for `box`.
Camera orbit_camera(const Box& box, double azimuth_deg, double elevation_deg, double zoom,
                    Projection projection = Projection::perspective);

// A ray through a pixel centre: origin on the eye (perspective) or on the image plane through
// the eye (orthographic), unit direction.
struct Ray {
  glm::dvec3 origin;
  glm::dvec3 dir;
};

// The camera's frame and projection for an image of width x height; pixel (0,0) is top-left.
class CameraRays {
 public:
  CameraRays(const Camera& camera, int width, int height);
  // Ray through the centre of pixel (x, y), x to the right, y down.
  Ray ray(double x, double y) const;
  // OpenGL view and projection matrices (right-handed, camera looks down -z) with the given
  // near and far distances; the same rays as ray() for pixel centres.
  glm::dmat4 view_matrix() const;
  glm::dmat4 projection_matrix(double near_dist, double far_dist) const;
  glm::dvec3 forward() const { return forward_; }
  const Camera& camera() const { return camera_; }

 private:
  Camera camera_;
  int width_, height_;
  glm::dvec3 forward_, right_, up_;
  double half_h_, half_w_;  // half extents of the image plane at unit distance (persp.) or world
};

// Sampling by what the pixel sees (issue 10): the world size of one pixel of an image `height`
// pixels tall where `box` is nearest the eye (orthographic: the same everywhere). An eye inside
// the box or at its face gives a floor of 1e-6 of the box's diagonal (the caller's cap decides).
double pixel_footprint(const Camera& camera, const Box& box, int height);

// The part of `box` an image of width x height sees: the bounding box of box ∩ the view's
// frustum (grown by a pixel at each side) ∩ the half-spaces a x + b y + c z + d >= 0 of
// `planes`; nothing when it sees none of it. The frustum has no far plane and, orthographic, no
// near plane either (what lies behind the image plane is kept: a bigger box, never a smaller one).
// A pyramid's view draws only this part at the level its pixels need.
std::optional<Box> visible_box(const Camera& camera, int width, int height, const Box& box,
                               std::span<const glm::dvec4> planes = {});

// The most a full-quality frame refines its samples by for the pixel footprint.
constexpr int kMaxFootprintFactor = 4;

// How many samples a full-quality frame takes per `step` (world units along the central ray)
// so that consecutive samples lie about a pixel footprint apart where the image magnifies the
// volume: floor(step / pixel_footprint), 1 to `max_factor` (an image at 1-2 pixels per step
// keeps its count).
int footprint_factor(const Camera& camera, const Box& box, int height, double step,
                     int max_factor = kMaxFootprintFactor);

// The planes a slice method draws across a box whose `axis` is a single layer (a dimension of
// 1: one unit thick), all sampling that layer: one per pixel its thickness shifts across the
// image, 1 (seen face-on) to 64, so that seen obliquely its sides project as the reference's
// box does rather than as one flat square.
int layer_planes(const Camera& camera, const Box& box, int height, int axis);

}  // namespace ivie
