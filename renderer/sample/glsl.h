// The GLSL form of the sample (sample.h): GLSL 3.30 declarations and functions generated for a
// variant (channel count, mode, shading, how voxels are fetched), and the uniform values and
// table texels of one frame, so the GL methods share one sample model and only choose where
// samples are taken. Depends on: renderer/sample (tables, shading), renderer/core, volume.
#pragma once
#include <array>
#include <string>
#include <vector>

#include "renderer/core/render.h"
#include "renderer/sample/preintegrate.h"
#include "renderer/sample/sample.h"

namespace ivie::sample::glsl {

// The most channels and clip planes a GL program takes (each channel is a texture unit; GL 3.3
// guarantees 16 per fragment stage).
constexpr int kMaxChannels = 8;
constexpr int kMaxPlanes = 8;

// sample::iso_crossing's halvings in the GLSL form (its precision parameter): float's 24 bits
// of a ray parameter resolve about 2^-16 of a step on rays of a few hundred steps, which the
// linear root of a bracket of 2^-8 of a step reaches (its error is about (2^-8)^2 of a step).
constexpr int kIsoBisections = 8;

// How a program reads channel c's raw value at world point x.
enum class Fetch {
  texture3d,  // sampler3D u_volume<c>: trilinear by the texture unit
  stack2d,    // sampler2DArray u_stack<c>: bilinear in a layer, linear between two layers
};

// What a program's sample model is compiled for; every other setting is a uniform.
struct Variant {
  int channels = 1;
  Mode mode = Mode::composite;
  bool shading = false;  // composite: Blinn–Phong on every channel (isosurface mode always shades)
  Fetch fetch = Fetch::texture3d;
  // gradient_<c> reads a precomputed per-voxel gradient (sampler3D s_gradient<c>, see
  // gradient_texels()) instead of six more fetches: equal for identity point maps (trilinear
  // interpolation commutes with the one-voxel differences), so only for those.
  bool gradient_textures = false;
  // Composite mode, pre-integrated (RenderParams::preintegrated): segment_start() and
  // segment_composite() classify whole segments through the channels' segment tables.
  bool preintegrated = false;
  bool operator==(const Variant&) const = default;
  // A small integer unique per variant (program caches).
  int key() const;
};

// The GLSL (no #version line) that declares the sample's uniforms and samplers and defines:
//   float raw_<c>(vec3 x)      channel c's field value at world point x (NaN passes through)
//   float mapped_<c>(float v)  its point map (the identity when the channel has none)
//   vec4  classify_<c>(float v) colour and opacity per unit distance (zero for NaN); boundary
//                              mode's factor is applied by sample_composite()
//   boundary mode: float boundary_factor(float g, float threshold, float inv_scale)
//                              (boundary_source()), with uniforms s_threshold, s_inv_scale
//   vec3  gradient_<c>(vec3 x)  central differences of mapped_<c>(raw_<c>(x)), one voxel apart
//   vec3  to_eye(vec3 x), vec3 shade(vec3 c, vec3 g, vec3 l, float floor)  (sample::shade)
//   float corrected(float a, float len)  1 - (1 - a)^len, accurate for tiny a and len, with
//                              transmittance_log(a) and opacity_of_log(e) (opacity_source())
//   vec4  sample_composite(vec3 x, float len)  every channel classified, corrected for a step of
//                              `len` unit distances, shaded, mixed: (colour, a')
//   bool  clip_keeps(vec3 x); bool clip_interval(vec3 o, vec3 d, inout float t0, inout float t1)
//   projection modes: CHANNELS-long `vec2 ray[]` states with project_init(ray),
//   project_add(ray, x, len) and vec3 project_color(ray, vec3 background)
//   slice methods' projections: vec4 project_pack(vec3 x, float len) (channels 0 and 1 as two
//   blendable (value, flag) pairs) and project_unpack(vec4 acc, ray); their last pass: vec3
//   slice_pixel(vec4 acc, vec3 background) (projections unpacked and coloured, composite's
//   premultiplied accumulation over the background)
//   isosurface mode: float iso_field(vec3 x), vec3 iso_shade(vec3 color, vec3 x), float
//                              iso_crossing(o, d, ta, fa, tb, fb, value) (sample::iso_crossing
//                              with kIsoBisections halvings) and float iso_opacity(float)
//   pre-integrated (Variant::preintegrated): void segment_start(vec3 x) takes every channel's
//                              value (and gradient) at the segment's front; vec4
//                              segment_composite(vec3 x, float len) classifies the segment from
//                              there to x, `len` unit distances long, mixed over the channels
//                              (sample::mix_segment: colour, a'), and makes x the next front
// It #defines CHANNELS, MAX_PLANES, MODE_<MODE> (MODE_COMPOSITE, MODE_MIP, ...), PROJECTION for
// mip/minip/average and SHADING; every name it declares starts with s_ or is one of the above.
std::string source(const Variant& v);

// The opacity correction alone (sample::transmittance_log, opacity_of_log, corrected_opacity as
// float transmittance_log(float a), float opacity_of_log(float e), float corrected(float a,
// float len)), for a program outside the sample model (slices2d's look-up-table path); source()
// includes it.
std::string opacity_source();

// sample::BoundaryFactor as float boundary_factor(float g, float threshold, float inv_scale),
// for a program outside the sample model (slices2d's look-up-table path); source() includes it
// in boundary mode.
std::string boundary_source();

// sample::combine_projection alone (void project_term(vec4 k, inout vec3 sum, inout float
// transmit) per channel, then vec3 project_pixel(sum, transmit, background)), for a program
// outside the sample model (slices2d's look-up-table mip); source() includes it.
std::string projection_source();

// The pre-integrated segment functions alone (segment_entry, segment_opacity, segment_of), for a
// program outside the sample model (slices2d's look-up-table path), after opacity_source(): it
// #defines CHANNELS and binds s_segments and s_seg[] as uniforms() and samplers() do for a
// pre-integrated variant.
std::string segment_source();
// s_seg[c] of the segment table of classification table `classified` (sample::pre_integrate()
// with its default size): lo, hi, entries per data unit, entries.
std::array<float, 4> segment_uniform(const Table& classified);

// One uniform's values: `components` floats (or ints) per element, values.size() / components
// elements (an array when more than one: set element by element, "name[i]").
struct Uniform {
  std::string name;
  int components = 1;
  bool integer = false;
  std::vector<float> values;
};

// A sampler of the variant and what the method binds to it.
struct Sampler {
  enum class Role { volume, gradient, boundary_gradient, tables, segments } role;
  int channel = 0;  // Role::volume, Role::gradient: the channel
  std::string name;
  bool is_3d;  // sampler3D, else (stack2d volumes, segments) sampler2DArray; tables: sampler2D
};

// The samplers of `v` in the order a method assigns texture units to them.
std::vector<Sampler> samplers(const Variant& v);

// Channel c's per-voxel gradient as 3 floats per voxel (x fastest), central differences in
// physical units like sample::central_gradient, divided by gradient_scale(f) so that half floats
// hold it (an RGB16F texture: 6 bytes a voxel).
std::vector<float> gradient_texels(const Field& f);
// What gradient_texels() divides by: the field's finite range per unit distance (1 if 0).
double gradient_scale(const Field& f);

// The classification tables of every channel as one RGBA32F 2-D texture, width x rows texels
// (three rows per channel: classified, mapped, colours; shorter tables padded); pre-integrated,
// also every channel's segment table (sample/preintegrate.h), one layer each of an RGBA32F 2-D
// array texture of segment_n x segment_n texels, filtered linearly.
struct TableImage {
  int width = 0, rows = 0;
  std::vector<float> texels;
  int segment_n = 0;  // 0: no segment tables
  std::vector<float> segments;
  bool operator==(const TableImage&) const = default;
};
// `segments` (pre-integrated variants): channel c's segment table of tables[c].classified.
TableImage table_image(const std::vector<ChannelTables>& tables,
                       const std::vector<const SegmentTable*>& segments = {});

// The uniform values of one frame: per channel its tables' intervals, texel scale and gradient
// floor; grid (texture coordinates, spacing), shading, headlight, clip, background, boundary.
// `texel_scales[c]` turns channel c's texel into data units; `stack_axis` (stack2d only) is the
// slicing axis. UserError("unsupported", "clip", ...) beyond kMaxPlanes planes.
std::vector<Uniform> uniforms(const Variant& v, const std::vector<ChannelView>& channels,
                              const std::vector<ChannelTables>& tables,
                              const std::vector<double>& texel_scales, const RenderParams& p,
                              const Field* boundary_gradient, double gradient_texel_scale,
                              int stack_axis = 2);

// The value a slice method clears its projection target to (the blending's neutral element for
// project_pack()): mip -3e38, minip 3e38, average 0. Blend by GL_MAX, GL_MIN, addition.
float projection_clear(Mode m);

// Whether texture3d fetches filter in the shader (8 fetches) instead of the texture unit: where a
// float channel's data range is so much wider than its table's span that the unit's 8-bit
// filtering weights would misplace values by more than a table entry.
bool exact_filtering(const std::vector<ChannelView>& channels,
                     const std::vector<ChannelTables>& tables);

// Which raw values a channel's classified table can show (prefix sums of its entries with
// opacity > 0): the GL methods' empty-space skipping (raycast's bricks, slices2d's tiles).
class Visibility {
 public:
  explicit Visibility(const Table& classified);
  // Whether a sample whose value is a blend of values in [lo, hi] can be visible (false for an
  // empty or NaN range: such samples are transparent).
  bool may_be_visible(double lo, double hi) const;

 private:
  const Table* table_;
  std::vector<int> prefix_;
};

// UserError("unsupported", "channels", ...) when `channels` exceeds what a GL program takes
// (kMaxChannels); the GL methods call it before compiling.
void check_channels(std::size_t channels);

}  // namespace ivie::sample::glsl
