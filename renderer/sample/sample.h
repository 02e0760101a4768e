// What a sample is, defined once for every renderer (CONTRACT.md "Transfer function and
// compositing" and "Microscopy scene fields"): per-channel classification, opacity correction,
// channel mixing, the Blinn–Phong headlight, clipping, and the classification tables the fast
// methods look samples up in (the CPU form here; the GLSL form in renderer/sample/glsl.h).
// Depends on: renderer/core (render parameters, colour map, camera, errors), renderer/volume.
#pragma once
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <glm/glm.hpp>
#include <span>
#include <utility>
#include <vector>

#include "renderer/core/camera.h"
#include "renderer/core/colormap.h"
#include "renderer/core/render.h"
#include "renderer/volume/volume.h"

namespace ivie::sample {

// ---------------------------------------------------------------------------------------------
// Classification of one channel (exact: what the reference does at every sample)
// ---------------------------------------------------------------------------------------------

// Colour and opacity per unit distance (a clamped to [0, 1], not yet corrected for the step) of
// a raw field value `v`: the point map, then the colour map. NaN is transparent (all zero);
// ±Inf is clamped by the maps like any value beyond their ends.
glm::dvec4 classify(const ColorMap& map, const PointMap& point_map, double v);

// The contract's opacity correction a' = 1 − (1 − a)^k for a step of k = d / unit, as
// a' = −expm1(k·log1p(−a)) (accurate for tiny a and tiny k), in two halves so a fast path can
// tabulate the first: transmittance_log(a) = ln(1 − a) for a clamped to [0, 1] (−Inf at 1), and
// opacity_of_log(e) = 1 − e^e. float or double; NaN stays NaN (classify() makes NaN voxels
// transparent first). The GLSL form is glsl::opacity_source().
template <class T>
T transmittance_log(T a) {
  return std::log1p(-std::clamp(a, T(0), T(1)));
}
template <class T>
T opacity_of_log(T e) {
  return -std::expm1(e);
}
// An opaque sample (a ≥ 1) stays opaque for any step, zero-length ones included.
template <class T>
T corrected_opacity(T a, T k) {
  return a >= T(1) ? T(1) : opacity_of_log(k * transmittance_log(a));
}
// The floor a table of transmittance_log() values takes for opaque entries (−Inf would make
// linear interpolation between entries NaN); e^−1e9 is 0 in any float.
constexpr double kOpaqueLog = -1e9;

// The lowest and highest finite sample of a field (Field::range when both ends are finite and
// the type is an integer; float fields with NaN or ±Inf are scanned once and cached by id).
// {0, 0} when no sample is finite.
std::array<double, 2> finite_range(const Field& f);

// Two ranges of a channel's chain output point_map(field), for two jobs:
// The range of the values point_map gives on the field's finite samples, exact (the map at the
// finite range's ends and at the table entries between them): what the iso band width and the
// shading floor scale with.
std::array<double, 2> finite_mapped_range(const Field& f, const PointMap& point_map);
// The range of every value point_map can give, whatever the field holds: its table's lowest and
// highest entry (Field::range for the identity map), wider than finite_mapped_range() where the
// field's values reach only part of the table; what a table or histogram over the map's outputs
// spans (slices2d's look-up tables, the server's histograms: a window chain gives [0, 1]).
std::array<double, 2> mapped_range(const Field& f, const PointMap& point_map);

// iso mode (IsoParams): a channel's band half-width in its chain output's units, render.iso's
// width when given, else 2% of that channel's own finite_mapped_range(), so each channel's band
// follows its own values; 1 where the range is empty (a constant field: exact matches still show).
double iso_width(const IsoParams& iso, const Field& f, const PointMap& point_map);
// The factor iso mode multiplies a channel's opacity by at chain output `v`, with the channel's
// iso_width(): max over the values of max(0, 1 − |v − value| / width).
double iso_band(const IsoParams& iso, double width, double v);

// boundary mode (BoundaryParams): the factor a channel's opacity is multiplied by at a sample
// whose gradient magnitude (RenderInput::gradient, trilinear) is g, the ramp
// clamp((g − threshold) / scale, 0, 1), evaluated as (g − threshold) · inv_scale; inv_scale 0
// (scale not positive: no gradient above the threshold) is the step g > threshold. NaN gives 0
// in the step; the ramp's clamp passes it on (a NaN opacity, left out like any !(a > 0)). float
// (shear-warp's plain loop: the constants rounded to float first) or double. The GLSL form is
// glsl::boundary_source().
struct BoundaryFactor {
  double threshold = 0;
  double inv_scale = 0;
  template <class T>
  T operator()(T g) const {
    const T t = static_cast<T>(threshold), s = static_cast<T>(inv_scale);
    return s > T(0) ? std::clamp((g - t) * s, T(0), T(1)) : (g > t ? T(1) : T(0));
  }
};
// The factor of `boundary` on a frame whose gradient magnitude is `gradient`: scale 0 (the
// default) takes the gradient's whole range above the threshold, max gradient − threshold.
BoundaryFactor boundary_factor(const BoundaryParams& boundary, const Field& gradient);

// How sharply a channel's classification changes between neighbouring voxels: over a grid of
// about 2^16 voxels, each paired with its next neighbour along every axis, the fraction of the
// pairs with a visible end whose opacities per unit (point map, then colour map) differ by more
// than kSharpStep. Measured (bench data, bench_methods' sparse and dense maps): a binary
// skeleton 0.21, a map over 8% of the range on smooth spots 0.25; noisy confocal data under a
// sparse map 0.10, the demo's filaments 0.065, the accuracy suite's 60-decade spots 0.068; smooth
// stacks 0.008 or less, every dense map 0.0001 or less. Cached by field id and maps
// (thread-safe); about 1 ms.
double sharp_fraction(const Field& f, const ColorMap& map, const PointMap& point_map);
constexpr double kSharpStep = 0.25;
// The fraction above which a scene is sharp: one post-classified sample per voxel then misses
// what lies between samples (a binary skeleton: 35-38 dB against the reference), so a method's
// default pre-integrates, and shear-warp's intermediate image samples finer than the output.
// Below it pre-integration can lose: the demo's filaments (0.065) in slices2d are 42.8 dB
// pre-integrated against 47.7 post (a fine reference, step 1/16).
constexpr double kSharpFraction = 0.15;
// Whether any channel of the frame is sharp in that sense (composite-like modes only).
bool sharp_scene(const RenderInput& input, const RenderParams& p);

// ---------------------------------------------------------------------------------------------
// Mixing channels (CONTRACT "channels")
// ---------------------------------------------------------------------------------------------

// Composite mode: the channels' classified samples at one point, each with its colour c_c and its
// step-corrected opacity a'_c, mix into one sample with a' = 1 − Π(1 − a'_c) and colour
// Σ a'_c c_c / Σ a'_c (black where every a'_c is 0). Add the channels, then read result().
struct Mixer {
  glm::dvec3 weighted{0.0};  // Σ a'_c c_c
  double weight = 0;         // Σ a'_c
  double transmit = 1;       // Π (1 − a'_c)
  void add(const glm::dvec3& color, double corrected_alpha) {
    weighted += corrected_alpha * color;
    weight += corrected_alpha;
    transmit *= 1.0 - corrected_alpha;
  }
  // (colour, a') of the mixed sample.
  glm::dvec4 result() const {
    return weight > 0 ? glm::dvec4(weighted / weight, 1.0 - transmit) : glm::dvec4(0.0);
  }
};

// Whether a mode projects one value per channel along the ray (mip, minip, average) instead of
// compositing samples.
bool is_projection(Mode m);

// One channel's value along one ray in a projection mode: the maximum (mip), minimum (minip) or
// step-length-weighted mean (average) of its point-mapped samples inside the (clipped) box.
// NaN samples are left out.
struct RayValue {
  Mode mode = Mode::mip;
  double value = 0;   // max or min so far; average: Σ v·d
  double length = 0;  // Σ d over the samples taken (0: none yet)
  // Adds the point-mapped sample `v` taken over a step of length `d` (> 0): ray_value_add().
  void add(double v, double d);
  bool empty() const { return !(length > 0); }
  double result() const { return mode == Mode::average ? value / length : value; }
};

// RayValue::add on a (value, length) state of either float type, for the fast paths that keep
// one per pixel of a float image (shear-warp's intermediate images).
template <class T>
void ray_value_add(Mode mode, T& value, T& length, T v, T d) {
  if (std::isnan(v)) return;
  if (mode == Mode::average)
    value = (length > 0 ? value : T(0)) + v * d;
  else if (!(length > 0))
    value = v;
  else
    value = mode == Mode::minip ? std::min(value, v) : std::max(value, v);
  length += d;
}

// A projection mode's pixel: each channel's colour map at its ray value gives (c_c, a_c), a_c
// clamped to [0, 1] and not step-corrected; the pixel is Σ a_c c_c + Π(1 − a_c)·background, each
// component clamped to 1 ("colours added, clamped", CONTRACT). `rgba_per_channel` holds
// (c_c, a_c) per channel; channels whose ray saw nothing are simply absent from it.
glm::dvec3 combine_projection(std::span<const glm::dvec4> rgba_per_channel,
                              const glm::dvec3& background);

// ---------------------------------------------------------------------------------------------
// Shading (CONTRACT render.shading): Blinn–Phong with a headlight
// ---------------------------------------------------------------------------------------------

// The light is at the eye, so the light and view directions coincide: l = v = h = unit vector
// from the sample to the eye (perspective) or −forward (orthographic).
glm::dvec3 to_eye(const Camera& camera, const glm::dvec3& x);

// The gradient of a channel's chain output at world point x by central differences in physical
// units: g_a = (F(x + s_a e_a) − F(x − s_a e_a)) / (2 s_a), s = the field's voxel spacing and
// F(x) = point_map(trilinear field at x) (positions outside the grid clamp to its faces, as
// every sampler here does). With s = one voxel this equals the trilinear interpolation of the
// per-voxel central differences (interpolation commutes with whole-voxel shifts, clamping
// included), so a method may precompute voxel gradients (exact for an identity point map).
template <class F>
glm::dvec3 central_gradient(F&& value_at, const glm::dvec3& x, const Spacing& s) {
  glm::dvec3 g;
  for (int a = 0; a < 3; ++a) {
    glm::dvec3 d(0.0);
    d[a] = s[static_cast<std::size_t>(a)];
    g[a] = (value_at(x + d) - value_at(x - d)) / (2.0 * d[a]);
  }
  return g;
}

// The gradient magnitude below which a channel's samples are unshaded: 1e-6 of its chain
// output's range (finite_mapped_range) per unit distance (Field::unit()); > 0 (a constant field:
// any non-zero gradient counts).
double gradient_floor(const Field& f, const PointMap& point_map);

// The shaded colour of a sample of colour c with gradient g, `l` = to_eye():
// c·(ambient + diffuse·|n·l|) + specular·|n·l|^shininess with n = g / |g|, each component
// clamped to [0, 1] (IVIE's choice: a sample's colour stays a colour before compositing);
// c itself when !shading.enabled or |g| < floor.
glm::dvec3 shade(const glm::dvec3& c, const glm::dvec3& g, const glm::dvec3& l,
                 const Shading& shading, double floor);

// The shading of isosurface mode: render.shading when given, else the contract's defaults
// (ambient 0.3, diffuse 0.7, specular 0.2, shininess 16), enabled either way.
Shading surface_shading(const Shading& s);

// ---------------------------------------------------------------------------------------------
// Iso-surfaces (isosurface mode, CONTRACT render.iso): the first crossing of each surface
// ---------------------------------------------------------------------------------------------

// Halvings of a crossing's bracket before its linear root (iso_crossing). A step's bracket
// shrinks to 2^-26 of it, where the linear root of the trilinear field (a cubic along a ray)
// is off by about (2^-26)^2 = 3e-16 of a step: double's precision, so the reference is
// converged (tests/sample/test_glsl: 20 halvings left 5e-13 of a step), for 27 field values per
// surface per ray. The GLSL form's float needs fewer (glsl::kIsoBisections).
constexpr int kIsoBisections = 26;

// Where f(u) = value for u in [0, 1], given fa = f(0) and fb = f(1) on opposite sides of value
// (f < value at one end and not at the other): the bracket halved `bisections` times, each
// half kept by that side, then the linear root of the last bracket (its midpoint where that
// root is not inside it, e.g. a NaN end). The GLSL form is glsl `iso_crossing`.
template <class F>
double iso_crossing(F&& f, double fa, double fb, double value, int bisections = kIsoBisections) {
  double lo = 0, hi = 1;
  const bool below = fa < value;
  for (int i = 0; i < bisections; ++i) {
    const double mid = 0.5 * (lo + hi), fm = f(mid);
    if ((fm < value) == below)
      lo = mid, fa = fm;
    else
      hi = mid, fb = fm;
  }
  const double r = (fa - value) / (fa - fb);
  return r >= 0 && r <= 1 ? lo + (hi - lo) * r : 0.5 * (lo + hi);
}

// The surfaces one ray segment between two samples crosses, f(u) the field along it (u in
// [0, 1]), fa and fb at its ends: each surface k with hit[k] == 0 whose value lies between fa
// and fb (nothing when either end is NaN), at its iso_crossing(), appended to `found` as
// (u, k) and marked in `hit`; `found` is then sorted in ray order. A surface is drawn at its
// first crossing only (the contract's), composited with iso_opacity().
template <class F>
void iso_crossings(F&& f, double fa, double fb, std::span<const IsoSurface> surfaces,
                   std::span<std::uint8_t> hit,
                   std::vector<std::pair<double, std::size_t>>& found) {
  found.clear();
  if (std::isnan(fa) || std::isnan(fb)) return;
  for (std::size_t k = 0; k < surfaces.size(); ++k) {
    const double v = surfaces[k].value;
    if (hit[k] || (fa < v) == (fb < v)) continue;
    found.emplace_back(iso_crossing(f, fa, fb, v), k);
    hit[k] = 1;
  }
  std::sort(found.begin(), found.end());
}

// A surface's opacity as it is composited: render.iso's, clamped to [0, 1].
inline double iso_opacity(const IsoSurface& s) { return std::clamp(s.opacity, 0.0, 1.0); }

// ---------------------------------------------------------------------------------------------
// Clipping (CONTRACT clip.box, clip.planes)
// ---------------------------------------------------------------------------------------------

// Narrows [t0, t1] to where the ray origin + t·dir lies inside the box (false when it misses:
// the interval is then empty).
bool clip_to_box(const Box& b, const Ray& r, double& t0, double& t1);
// Narrows [t0, t1] to where the ray is kept by the clip (inside clip.box and on the kept side,
// a·x + b·y + c·z + d ≥ 0, of every plane): exact, the clipped set along a line is one
// interval. False when nothing is left.
bool clip_ray(const Clip& clip, const Ray& r, double& t0, double& t1);

// ---------------------------------------------------------------------------------------------
// Classification tables (the fast methods: shear-warp on the CPU, GLSL for the GL methods)
// ---------------------------------------------------------------------------------------------

// Entries of a table (the GLSL form uploads each table as a 1-D float texture of this width).
constexpr int kTableSize = 4096;

// A look-up table of `components` floats per entry over an interval [lo, hi] of its input (raw
// field values or point-mapped values, see ChannelTables): entry i is the tabulated function at
// lo + i·(hi − lo)/(n − 1). Read it with linear interpolation between entries and clamp outside
// [lo, hi]: each table is built so that what it tabulates is constant outside its interval, so
// clamping is exact and only the interpolation between entries approximates. n = 1 (or
// lo == hi): every input reads entry 0. n = 0: the table is absent (see ChannelTables::mapped).
// NaN inputs read nothing: the caller leaves the sample out (transparent).
struct Table {
  int n = 0;
  int components = 4;
  double lo = 0, hi = 0;
  std::vector<float> values;  // n × components, entry-major

  // The input's fractional entry index in [0, n − 1] (clamped; ±Inf clamp too); NaN for NaN.
  double position(double v) const;
  // Component k at input v, linear between entries (0 for NaN).
  float at(double v, int k = 0) const;
  // The four components at input v (0 for NaN); components must be 4.
  glm::vec4 rgba(double v) const;
  // A GL texture coordinate on a linearly filtered, edge-clamped texture of n texels:
  // s = (position(v) + 0.5) / n = (clamp(v, lo, hi) − lo)·tex_scale() + tex_offset(). Clamp v in
  // the shader before subtracting lo, so ±Inf and huge values stay finite.
  double tex_scale() const;
  double tex_offset() const;
  bool operator==(const Table&) const = default;
};

// One channel's tables for one frame.
struct ChannelTables {
  // Raw field value -> (r, g, b, a): the point map, then the colour map, and in Mode::iso the
  // band factor; a is opacity per unit distance clamped to [0, 1], not step-corrected.
  // Composite, iso and boundary modes (boundary's gradient factor is applied per sample).
  // Its interval is where the classification can change: the colour map's first to last
  // control point (widened to the iso bands in iso mode) for an identity point map, the point
  // map's [lo, hi] otherwise, intersected with the field's finite range; so a map over
  // [1e-30, 1e-10] on data over [1e-30, 1e30] has all its entries inside [1e-30, 1e-10].
  Table classified;
  // Raw field value -> point-mapped value (1 component): projection modes take the max, min or
  // mean of these along the ray. Absent (n = 0) when the point map is the identity (the mapped
  // value is the raw value); otherwise over the point map's [lo, hi] ∩ the finite range.
  Table mapped;
  // Point-mapped value -> (r, g, b, a) of the colour map alone: the colour of a projection
  // mode's ray value. Over the colour map's first to last control point ∩ finite_mapped_range().
  Table colors;
  // shade()'s floor for this channel.
  double gradient_floor = 0;
};

// The tables of one channel for the mode (and iso band) of `p`; n entries each.
ChannelTables make_tables(const ChannelView& channel, const RenderParams& p, int n = kTableSize);

}  // namespace ivie::sample
