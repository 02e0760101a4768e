// The shear-warp factorisation: principal axis, planes, shear (orthographic) or per-plane scale
// (perspective), intermediate image extent and the warp. Depends on: renderer/core,
// renderer/volume.
#include "renderer/shearwarp/factor.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace ivie::shearwarp {

namespace {
// The least |cos| between the view and a thin axis that keeps it principal (about 75 degrees).
constexpr double kThinAxisMinCos = 0.25;
}  // namespace

namespace {

// Planes closer to the eye than this (voxels along w) are dropped: their perspective scale blows
// up.
constexpr double kEyeClearance = 1e-3;

glm::dvec3 permute_point(const View& v, const glm::dvec3& world, const Spacing& spacing) {
  glm::dvec3 q;
  for (int a = 0; a < 3; ++a)
    q[a] = world[v.perm[a]] / spacing[static_cast<std::size_t>(v.perm[a])];
  return q;
}

// The base-plane point (u, v) hit by the ray of output pixel (x, y).
bool base_point(const View& v, double x, double y, double& u, double& w) {
  const glm::dvec3 a = v.warp_o + x * v.warp_ox + y * v.warp_oy;
  if (v.perspective) {
    if (a.z == 0.0) return false;
    const double t = (v.w0 - v.eye.z) / a.z;
    if (!(t > 0.0)) return false;
    u = v.eye.x + t * a.x;
    w = v.eye.y + t * a.y;
    return true;
  }
  const double t = (v.w0 - a.z) / v.ray_dir.z;
  u = a.x + t * v.ray_dir.x;
  w = a.y + t * v.ray_dir.y;
  return true;
}

// Ray length per voxel of w for a permuted direction d.
double length_per_w_of(const View& v, const glm::dvec3& d) {
  const glm::dvec3 world(d.x * v.s[0], d.y * v.s[1], d.z * v.s[2]);
  return glm::length(world) / std::abs(d.z) / v.unit;
}

// The full-quality plane count along w before any refinement: one plane per unit distance along
// the axis, and at least one per voxel (on anisotropic stacks, z spacing > x, y, one per voxel
// would sample the ray coarser than the opacity's own unit).
double default_planes(const View& v) {
  const double per_unit = std::ceil(static_cast<double>(v.n[2] - 1) * v.s[2] / v.unit - 1e-9) + 1;
  return std::max(static_cast<double>(v.n[2]), per_unit);
}

// The planes along w, front to back, with trapezoid-rule thicknesses: a constant slab's optical
// depth comes out exact, as in the reference's midpoint rule.
// `layer_planes`: the planes across a principal axis of dimension 1 (a layer one unit thick).
std::vector<Plane> make_planes(const View& v, int slices, double plane_factor, int dir,
                               int layer_planes) {
  const std::int64_t nw = v.n[2];
  std::vector<Plane> planes;
  if (nw == 1) {
    // The layer's one slice on `layer_planes` planes from face to face (the trapezoid rule, as
    // below): seen obliquely, its sides then project as the reference's box does, not as one
    // flat square. One plane (seen face-on) stands for the whole thickness.
    const double t = v.hi[2] - v.lo[2];
    if (layer_planes < 2) return {{0.0, 0, 0.0f, t}};
    const double delta = t / (layer_planes - 1);
    for (int m = 0; m < layer_planes; ++m) {
      const int i = dir > 0 ? m : layer_planes - 1 - m;  // front to back
      const bool end = m == 0 || m == layer_planes - 1;
      planes.push_back({v.lo[2] + i * delta, 0, 0.0f, end ? 0.5 * delta : delta});
    }
    return planes;
  }
  const int count =
      slices > 0 ? std::max(2, slices)
                 : std::max(2, static_cast<int>(std::lround(plane_factor * default_planes(v))));
  const double last = static_cast<double>(nw - 1), delta = last / (count - 1);
  for (int m = 0; m < count; ++m) {
    const double w = std::clamp(dir > 0 ? m * delta : last - m * delta, 0.0, last);
    Plane pl;
    pl.w = w;
    pl.k = static_cast<int>(std::min<std::int64_t>(static_cast<std::int64_t>(w), nw - 1));
    double frac = w - pl.k;
    if (frac > 1.0 - 1e-9 && pl.k + 1 < nw) {
      ++pl.k;
      frac = 0.0;
    }
    pl.tw = frac < 1e-9 ? 0.0f : static_cast<float>(frac);
    pl.thickness = (m == 0 || m == count - 1) ? 0.5 * delta : delta;
    planes.push_back(pl);
  }
  return planes;
}

}  // namespace

double View::length_per_w(double x, double y) const {
  if (!perspective) return length_per_w_of(*this, ray_dir);
  const glm::dvec3 d(u0 + x * p - eye.x, v0 + y * p - eye.y, w0 - eye.z);
  return length_per_w_of(*this, d);
}

bool View::to_intermediate(double x, double y, double& xi, double& yi) const {
  double u, w;
  if (!base_point(*this, x, y, u, w)) return false;
  xi = (u - u0) / p;
  yi = (w - v0) / p;
  return true;
}

View factor_view(const Field& field, const Camera& camera, int out_width, int out_height,
                 int slices, double oversample, double plane_factor, double pixels_per_output,
                 int max_footprint, double min_oversample, double max_pixels_factor) {
  assert(out_width > 0 && out_height > 0 && oversample > 0 &&
         "shearwarp::factor_view(): bad sizes");
  View v;
  v.perspective = camera.projection == Projection::perspective;
  v.unit = field.unit();
  const CameraRays rays(camera, out_width, out_height);
  const glm::dvec3 fwd = rays.forward();

  // The principal axis is the one the viewing direction follows most closely in voxel units.
  glm::dvec3 fwd_vox;
  for (int a = 0; a < 3; ++a) fwd_vox[a] = fwd[a] / field.spacing[static_cast<std::size_t>(a)];
  v.axis = 0;
  for (int a = 1; a < 3; ++a)
    if (std::abs(fwd_vox[a]) > std::abs(fwd_vox[v.axis])) v.axis = a;
  // A thin axis (1 or 2 layers) stays principal unless the view is nearly edge-on: slices across
  // a thin layer each add one line of it and show as stripes (22.6 dB against the reference on a
  // 1-layer volume at 35 degrees, bench_methods --stability), while one or two planes along it
  // composite the layer whole, whatever the shear.
  for (int a = 0; a < 3; ++a)
    if (field.dims[static_cast<std::size_t>(a)] <= 2 && std::abs(fwd[a]) >= kThinAxisMinCos &&
        field.dims[static_cast<std::size_t>(v.axis)] > 2)
      v.axis = a;
  v.perm = {(v.axis + 1) % 3, (v.axis + 2) % 3, v.axis};
  for (int a = 0; a < 3; ++a) {
    const auto src = static_cast<std::size_t>(v.perm[a]);
    v.n[a] = field.dims[src];
    v.s[a] = field.spacing[src];
    const double half = 0.5 * v.unit / v.s[a];
    v.lo[a] = v.n[a] == 1 ? -half : 0.0;
    v.hi[a] = v.n[a] == 1 ? half : static_cast<double>(v.n[a] - 1);
  }
  const int dir = fwd_vox[v.axis] > 0 ? 1 : -1;

  // The warp: output pixel -> ray, in permuted voxel coordinates.
  if (v.perspective) {
    v.eye = permute_point(v, camera.eye, field.spacing);
    // dir / dot(dir, forward) is forward + u right + v up: linear in the pixel coordinates.
    auto linear_dir = [&](double x, double y) {
      const glm::dvec3 d = rays.ray(x, y).dir;
      return permute_point(v, d / glm::dot(d, fwd), field.spacing);
    };
    v.warp_o = linear_dir(0, 0);
    v.warp_ox = linear_dir(1, 0) - v.warp_o;
    v.warp_oy = linear_dir(0, 1) - v.warp_o;
  } else {
    v.ray_dir = permute_point(v, fwd, field.spacing);
    v.warp_o = permute_point(v, rays.ray(0, 0).origin, field.spacing);
    v.warp_ox = permute_point(v, rays.ray(1, 0).origin, field.spacing) - v.warp_o;
    v.warp_oy = permute_point(v, rays.ray(0, 1).origin, field.spacing) - v.warp_o;
    // Samples behind the image plane do not exist (the reference starts its rays there).
    for (int a = 0; a < 3; ++a) v.cut[a] = v.s[a] * fwd[v.perm[a]];
    v.cut0 = -glm::dot(camera.eye, fwd);
    for (int c = 0; c < 8; ++c) {
      const glm::dvec3 q(c & 1 ? v.hi[0] : v.lo[0], c & 2 ? v.hi[1] : v.lo[1],
                         c & 4 ? v.hi[2] : v.lo[2]);
      if (glm::dot(q, v.cut) + v.cut0 < 0) v.cut_active = true;
    }
  }

  // Full quality (not a motion frame's fewer planes): the pixel-footprint rule may ask for more
  // planes where the image magnifies the volume (slice stripes otherwise).
  const Box box = render_box(field);
  if (slices == 0 && plane_factor >= 1.0 && v.n[2] > 1) {
    const double step = static_cast<double>(v.n[2] - 1) * v.s[2] / (default_planes(v) - 1) /
                        std::max(std::abs(fwd[v.axis]), 1e-6);
    plane_factor = std::max(plane_factor, static_cast<double>(footprint_factor(
                                              camera, box, out_height, step, max_footprint)));
  }
  const int layers = v.n[2] == 1 ? layer_planes(camera, box, out_height, v.axis) : 1;
  v.planes = make_planes(v, slices, plane_factor, dir, layers);
  if (v.perspective) {
    // Planes behind (or at) the eye are not seen; the first one left also stands for the part of
    // its slab between it and the eye.
    const std::size_t before = v.planes.size();
    std::erase_if(v.planes,
                  [&](const Plane& pl) { return (pl.w - v.eye.z) * dir <= kEyeClearance; });
    if (!v.planes.empty() && v.planes.size() < before && v.planes.size() > 1) {
      const double delta = std::abs(v.planes[1].w - v.planes[0].w);
      v.planes.front().thickness =
          0.5 * delta + std::min(0.5 * delta, std::abs(v.planes.front().w - v.eye.z));
    }
  }
  if (v.planes.empty()) return v;
  v.w0 = v.planes.front().w;

  // Perspective: plane w is the base plane scaled by sigma(w) about the eye's foot.
  auto sigma = [&](double w) { return v.perspective ? (w - v.eye.z) / (v.w0 - v.eye.z) : 1.0; };
  // Pixel size: `oversample` pixels per voxel on the middle plane (the base plane when
  // orthographic).
  const double w_mid = 0.5 * (v.planes.front().w + v.planes.back().w);
  if (oversample <= 0) {
    // Auto: as many intermediate pixels per voxel as the output has there, with no upper bound
    // (a zoomed-in view samples every slice at the output's resolution: no magnified, blurred
    // intermediate image) and down to `min_oversample` where the output minifies the volume; the
    // image is clipped to what the output sees and capped at max_pixels_factor times its pixels
    // below.
    const double world_per_pixel =
        v.perspective ? 2.0 * std::abs((w_mid - v.eye.z) * v.s[2] / fwd[v.axis]) *
                            std::tan(0.5 * camera.fov_y_deg * 3.14159265358979 / 180.0) / out_height
                      : 2.0 * camera.parallel_scale / out_height;
    oversample = std::max(pixels_per_output * std::min(v.s[0], v.s[1]) / world_per_pixel, min_oversample);
  }
  v.p = 1.0 / (oversample * sigma(w_mid));
  // A slice axis of dimension 1 is a layer one unit thick seen edge-on: a few pixels across it
  // keep it from aliasing, and cost little since the layer is thin.
  for (int a = 0; a < 2; ++a)
    if (v.n[a] == 1) v.p = std::min(v.p, 0.25 * (v.hi[a] - v.lo[a]));

  // Extent: the union of the first and last planes' slices mapped onto the base plane...
  double umin = HUGE_VAL, umax = -HUGE_VAL, vmin = HUGE_VAL, vmax = -HUGE_VAL;
  for (const Plane* pl : {&v.planes.front(), &v.planes.back()}) {
    for (int c = 0; c < 4; ++c) {
      const double i = c & 1 ? v.hi[0] : v.lo[0], j = c & 2 ? v.hi[1] : v.lo[1];
      double u, w;
      if (v.perspective) {
        u = v.eye.x + (i - v.eye.x) / sigma(pl->w);
        w = v.eye.y + (j - v.eye.y) / sigma(pl->w);
      } else {
        u = i - v.ray_dir.x / v.ray_dir.z * (pl->w - v.w0);
        w = j - v.ray_dir.y / v.ray_dir.z * (pl->w - v.w0);
      }
      umin = std::min(umin, u), umax = std::max(umax, u), vmin = std::min(vmin, w),
      vmax = std::max(vmax, w);
    }
  }
  // ...clipped to what the output image sees (nothing is composited outside the view).
  double cu[4], cv[4];
  bool all = true;
  for (int c = 0; c < 4; ++c)
    all = all && base_point(v, c & 1 ? out_width - 0.5 : -0.5, c & 2 ? out_height - 0.5 : -0.5,
                            cu[c], cv[c]);
  if (all) {
    const double margin = 2.0 * v.p;
    umin = std::max(umin, *std::min_element(cu, cu + 4) - margin);
    umax = std::min(umax, *std::max_element(cu, cu + 4) + margin);
    vmin = std::max(vmin, *std::min_element(cv, cv + 4) - margin);
    vmax = std::min(vmax, *std::max_element(cv, cv + 4) + margin);
  }
  if (!(umax >= umin && vmax >= vmin)) {
    v.planes.clear();
    return v;
  }
  auto size = [&](double extent) { return static_cast<int>(std::ceil(extent / v.p)) + 1; };
  const double budget = max_pixels_factor * out_width * out_height;
  const double pixels = static_cast<double>(size(umax - umin)) * size(vmax - vmin);
  if (pixels > budget) v.p *= std::sqrt(pixels / budget);
  v.u0 = umin;
  v.v0 = vmin;
  v.width = size(umax - umin);
  v.height = size(vmax - vmin);

  for (Plane& pl : v.planes) {
    const double sg = sigma(pl.w);
    if (v.perspective) {
      pl.au = v.eye.x + (v.u0 - v.eye.x) * sg;
      pl.av = v.eye.y + (v.v0 - v.eye.y) * sg;
    } else {
      pl.au = v.u0 + v.ray_dir.x / v.ray_dir.z * (pl.w - v.w0);
      pl.av = v.v0 + v.ray_dir.y / v.ray_dir.z * (pl.w - v.w0);
    }
    pl.bu = v.p * sg;
    pl.bv = v.p * sg;
  }
  return v;
}

}  // namespace ivie::shearwarp
