// The contract's camera (VTK conventions): explicit eye/center/up or the orbit shorthand,
// and the per-pixel rays and GL matrices every renderer derives from it. Depends on: GLM.
#pragma once
#include <glm/glm.hpp>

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

}  // namespace ivie
