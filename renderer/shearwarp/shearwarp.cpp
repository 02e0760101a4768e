// Shear-warp's renderer: per frame the view factored, a path chosen, the plain path set up.
// Depends on: renderer/core, renderer/sample, renderer/volume, renderer/shearwarp (all of it).
#include "renderer/shearwarp/shearwarp.h"

#include <algorithm>
#include <bit>
#include <cassert>
#include <chrono>
#include <cmath>
#include <thread>

#include "renderer/core/clock.h"
#include "renderer/sample/preintegrate.h"
#include "renderer/sample/sample.h"
#include "renderer/shearwarp/caches.h"
#include "renderer/shearwarp/classify.h"
#include "renderer/shearwarp/factor.h"
#include "renderer/shearwarp/skip.h"
#include "renderer/shearwarp/threads.h"
#include "renderer/shearwarp/warp.h"

namespace ivie {

using namespace shearwarp::detail;

namespace {

using shearwarp::Plane;
using shearwarp::View;

// The most planes x intermediate pixels x channels a general-path frame refines by the footprint
// rule (the accuracy suite's float volumes at 160²: about 2e6; the lit demo at 512²: 1.5e8
// unrefined).
constexpr double kGeneralFootprintSamples = 3.2e7;
// The fewest intermediate pixels per voxel of a frame below full quality.
constexpr double kMotionMinOversample = 0.125;

}  // namespace

ShearWarpRenderer::ShearWarpRenderer(ShearWarpOptions options)
    : options_(options), cache_(std::make_unique<Cache>()) {}
ShearWarpRenderer::~ShearWarpRenderer() = default;
ShearWarpRenderer::ShearWarpRenderer(ShearWarpRenderer&&) noexcept = default;
ShearWarpRenderer& ShearWarpRenderer::operator=(ShearWarpRenderer&&) noexcept = default;

std::string ShearWarpRenderer::device() const {
  const int t = options_.threads > 0
                    ? options_.threads
                    : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return "CPU (" + std::to_string(t) + " threads)";
}

bool ShearWarpRenderer::needs_general(const RenderParams& p) {
  return p.channels.size() > 1 || p.shading.enabled || p.clip.active() || p.mode == Mode::minip ||
         p.mode == Mode::average || p.mode == Mode::isosurface;
}

RenderResult ShearWarpRenderer::render(const RenderInput& input, const RenderParams& p) {
  if (p.channels.size() == 1 && !needs_general(p)) {
    // One channel given through `channels`: the plain loops with its map and point map.
    RenderParams one = p;
    one.colormap = p.channels[0].colormap;
    one.point_map = p.channels[0].point_map;
    one.channels.clear();
    RenderInput in = input;
    in.field = input.channels.at(0);
    in.channels.clear();
    return render(in, one);
  }
  const auto start = Clock::now();
  assert(input.field && input.field->voxel_count() > 0 && "ShearWarpRenderer::render(): no field");
  assert(p.width > 0 && p.height > 0 && "ShearWarpRenderer::render(): empty image");
  assert(options_.table_size >= 2 && options_.table_size <= 65536 &&
         "ShearWarpRenderer::render(): table size");
  assert(
      (p.mode != Mode::boundary || (input.gradient && input.gradient->dims == input.field->dims)) &&
      "ShearWarpRenderer::render(): boundary mode needs a gradient of the field's dims");
  const Field& field = *input.field;
  const int threads = options_.threads > 0
                          ? options_.threads
                          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  stats_ = {};

  // A sharp scene (sample::sharp_scene) at full quality: two intermediate pixels per output
  // pixel, so that the slices' bilinear resampling and the warp's do not blur one-voxel
  // structures twice (a binary skeleton: 38.5 -> 43.5 dB, at 4x the intermediate pixels).
  const bool fine = p.slices == 0 && options_.plane_factor >= 1.0 && sample::sharp_scene(input, p);
  // The general path classifies every sample (about 10x the tabled loops' cost): the footprint
  // rule and a sharp scene's finer image refine it only while the frame stays within
  // kGeneralFootprintSamples samples (a small volume zoomed in), else it keeps its default
  // planes and resolution (the lit two-channel demo's browser stills took 4-10 s refined, past
  // the server's frame limit under load).
  const bool general = needs_general(p) || field.nonfinite.total() > 0;
  // A frame of fewer planes than full quality (a motion frame's count) may also composite a
  // minified volume at the output's resolution, down to 8 voxels an intermediate pixel: a frame
  // at render scale 0.2 then costs what its pixels sample rather than every voxel of every slice.
  // Full quality keeps at least a pixel per voxel: the warp's second bilinear resampling at the
  // output's resolution blurs one-pixel filaments (the demo at 128²: 29 dB against 45+).
  const double min_oversample =
      p.slices > 0 || options_.plane_factor < 1.0 ? kMotionMinOversample : 1.0;
  const auto factor = [&](bool finer, int max_footprint) {
    return shearwarp::factor_view(field, p.camera, p.width, p.height, p.slices, options_.oversample,
                                  options_.plane_factor * std::max(p.slice_factor, 1.0),
                                  finer ? 2.0 : 1.0, max_footprint, min_oversample);
  };
  View view = factor(fine, kMaxFootprintFactor);
  if (general && static_cast<double>(view.planes.size()) * view.width * view.height *
                         static_cast<double>(std::max<std::size_t>(p.channels.size(), 1)) >
                     kGeneralFootprintSamples)
    view = factor(false, 1);
  stats_.axis = view.axis;
  stats_.planes = static_cast<int>(view.planes.size());
  stats_.intermediate_width = view.width;
  stats_.intermediate_height = view.height;
  // Non-finite voxels: the general path clamps ±Inf before interpolating and leaves NaN clear.
  if (general) return render_general(input, p, view, threads, start);

  // Classification table: rebuilt only when what it depends on changes.
  const auto prep = Clock::now();
  Cache& c = *cache_;
  // Skipping's block ranges quantise the field's range; the table spans the map's.
  const shearwarp::Quantizer sq = shearwarp::make_quantizer(field, options_.table_size);
  c.refresh_table(field, p, options_.table_size, sq);
  const shearwarp::Quantizer& q = c.table.q;

  // The intermediate image lives in the cache: a fresh allocation each frame costs page faults.
  std::vector<float>& img = c.image;
  img.assign(static_cast<std::size_t>(view.width) * static_cast<std::size_t>(view.height) * 4,
             0.0f);
  if (!view.planes.empty()) {
    // Samples in the axis' order, and the runs under this classification (cached).
    Cache::Axis& ax = c.axis(field, view);
    const std::span<const std::byte> samples = view.axis == 2
                                                   ? std::span<const std::byte>(field.bytes)
                                                   : std::span<const std::byte>(ax.permuted);
    const bool preintegrate = preintegrates(p, true);
    // Pre-integration: how far a segment reaches across slices, rows and blocks (what skipping
    // must widen its blocks by).
    std::vector<float> seg_length;
    std::array<int, 3> dilation{0, 0, 0};
    bool skippable = true;
    if (preintegrate) {
      const auto& pl = view.planes;
      const double delta = pl.size() > 1 ? std::abs(pl[1].w - pl[0].w) : 0.0;
      seg_length = segment_lengths(view);
      double su = 0, sv = 0;  // the largest |du/dw|, |dv/dw| of a ray
      if (view.perspective) {
        double dz = HUGE_VAL;
        for (const Plane& q_pl : pl) dz = std::min(dz, std::abs(q_pl.w - view.eye.z));
        su = std::max(std::abs(view.lo[0] - view.eye.x), std::abs(view.hi[0] - view.eye.x)) / dz;
        sv = std::max(std::abs(view.lo[1] - view.eye.y), std::abs(view.hi[1] - view.eye.y)) / dz;
      } else {
        su = std::abs(view.ray_dir.x / view.ray_dir.z),
        sv = std::abs(view.ray_dir.y / view.ray_dir.z);
      }
      const double dj = std::ceil(delta * sv - 1e-9),
                   db = std::ceil(delta * su / shearwarp::kBlock - 1e-9);
      // Rays that fan out this far (an eye close to the volume) would widen the blocks to
      // nearly everything: no skipping then.
      skippable = std::isfinite(dj) && std::isfinite(db) && dj <= 64 && db <= 8;
      // A wider window only skips less, so the radii are rounded up to what depends on the
      // plane spacing alone: each to a power of two, and the row and block radii to at least
      // what a ray of slope 1 reaches (a principal axis' rays seldom slope more). A drag, whose
      // slope changes every frame, then keeps one dilation (rebuilt, 150 ms of a frame whose
      // compositing took 2 at 256^3).
      const auto pow2 = [](double r) {
        return r <= 0 ? 0 : static_cast<int>(std::bit_ceil(static_cast<unsigned>(r)));
      };
      const double dk = std::ceil(delta - 1e-9);
      if (skippable)
        dilation = {pow2(dk), pow2(std::max(dj, dk)),
                    pow2(std::max(db, std::ceil(dk / shearwarp::kBlock)))};
    }
    const bool skip = options_.skip_empty && p.mode != Mode::mip && skippable;

    Frame f;
    f.view = &view;
    f.runs = skip ? &ax.runs_for(samples, field.type, view, sq, c.skip_visible,
                                 preintegrate ? &dilation : nullptr, stats_.skip_builds)
                  : nullptr;
    f.q = q;
    f.mode = p.mode;
    f.threshold = options_.early_termination && p.mode != Mode::mip
                      ? static_cast<float>(options_.opacity_threshold)
                      : 2.0f;
    f.image = &img;
    std::vector<float> logs;
    if (p.mode == Mode::mip) {
      if (!p.point_map.identity()) f.mapped = c.table.mapped.data();
    } else if (p.mode == Mode::boundary) {
      f.gradient = ax.permuted_gradient(*input.gradient, view);
      f.rgba = c.table.rgba.data();
      f.boundary = sample::boundary_factor(p.boundary, *input.gradient);
    } else if (preintegrate) {
      c.segments.prepare(c.table, q, view, std::move(seg_length), sample::segment_tolerance(p), f);
    } else if (view.perspective) {
      logs = log_table(c.table);
      f.log_rgba = logs.data();
    } else {
      f.plane_table = c.plane_tables(view);
    }
    stats_.prepare_ms = ms_since(prep);

    const auto comp = Clock::now();
    stats_.samples += for_each_band(threads, view.height, p.cancelled, [&](int y0, int y1) {
      return composite_band(f, samples, field.type, y0, y1);
    });
    stats_.composite_ms = ms_since(comp);
  } else {
    stats_.prepare_ms = ms_since(prep);
  }

  // The warp: each output pixel's ray meets the base plane; bilinear in the intermediate image;
  // the background blended under last.
  const auto bg = glm::vec3(p.background);
  const auto pixel = [&](const Homography& h, int x, int y) {
    float s[4];
    if (!(view.width > 0 && warp_fetch(img, view.width, view.height, h, x, y, s))) return bg;
    if (p.mode != Mode::mip) return glm::vec3(s[0], s[1], s[2]) + (1.0f - s[3]) * bg;
    if (!(s[3] > 0)) return bg;
    const glm::dvec4 col = p.colormap.at(s[0] / s[3]);
    const auto a = static_cast<float>(std::clamp(col.a, 0.0, 1.0)) * s[3];
    return a * glm::vec3(col) + (1.0f - a) * bg;
  };
  RenderResult result =
      warp_frame(view, threads, p.width, p.height, stats_.planes, stats_.warp_ms, pixel);
  result.render_ms = ms_since(start);
  return result;
}

}  // namespace ivie
