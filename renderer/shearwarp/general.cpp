// Shear-warp's general path: several channels, shading, clipping and projections, per sample.
// Depends on: renderer/core, renderer/sample, renderer/shearwarp (caches, threads, warp).
#include <algorithm>
#include <array>
#include <cmath>
#include <span>
#include <vector>

#include "renderer/core/clock.h"
#include "renderer/sample/preintegrate.h"
#include "renderer/sample/sample.h"
#include "renderer/shearwarp/caches.h"
#include "renderer/shearwarp/shearwarp.h"
#include "renderer/shearwarp/threads.h"
#include "renderer/shearwarp/warp.h"

namespace ivie {

namespace {

using shearwarp::Plane;
using shearwarp::View;
using shearwarp::detail::kPixelSlack;

// The general path (several channels, shading, clipping, minip, average): every sample through
// renderer/sample, on float copies of the channels in the axis' order. Slower than the tabled
// single-channel loops above, which stay the path of plain scenes.
struct General {
  const View* view = nullptr;
  const RenderParams* p = nullptr;
  std::vector<const float*> data;  // per channel, permuted float samples
  std::vector<const sample::ChannelTables*> tables;
  std::vector<const PointMap*> point_maps;
  const float* gradient = nullptr;  // boundary mode, with its factor
  sample::BoundaryFactor boundary;
  float threshold = 1.0f;  // early termination (> 1: never)
  // Composite: one RGBA image; projections: per channel (value, length, -, hit).
  std::vector<std::vector<float>>* images = nullptr;
  // Pre-integrated composite (non-empty): per channel its segment table, and per plane its
  // segment length in voxels of w (segment_lengths()).
  std::vector<const sample::SegmentTable*> segments;
  std::vector<float> seg_length;
};

// Trilinear sample of permuted float data at permuted voxel coordinates q, clamped to the grid.
float trilinear(const float* d, const std::array<std::int64_t, 3>& n, const glm::dvec3& q) {
  std::int64_t i0[3], step[3];
  float t[3];
  const std::int64_t stride[3] = {1, n[0], n[0] * n[1]};
  for (int a = 0; a < 3; ++a) {
    const double x = std::clamp(q[a], 0.0, static_cast<double>(n[static_cast<std::size_t>(a)] - 1));
    i0[a] = std::min(static_cast<std::int64_t>(x),
                     std::max<std::int64_t>(n[static_cast<std::size_t>(a)] - 2, 0));
    t[a] = static_cast<float>(x - static_cast<double>(i0[a]));
    step[a] = n[static_cast<std::size_t>(a)] > 1 ? stride[a] : 0;
  }
  const float* c = d + i0[0] + i0[1] * stride[1] + i0[2] * stride[2];
  auto lerp = [](float a, float b, float f) { return a + f * (b - a); };
  auto row = [&](const float* r) { return lerp(r[0], r[step[0]], t[0]); };
  auto plane = [&](const float* r) { return lerp(row(r), row(r + step[1]), t[1]); };
  return lerp(plane(c), plane(c + step[2]), t[2]);
}

// Composites (or projects) one band of intermediate rows through every plane, front to back.
std::int64_t general_band(const General& g, int y0, int y1) {
  const View& v = *g.view;
  const RenderParams& p = *g.p;
  const int w = v.width;
  const std::size_t nc = g.data.size();
  const bool project = sample::is_projection(p.mode);
  std::int64_t samples = 0;
  // Ray length in units per voxel of w, per pixel of the band (the same on every plane).
  std::vector<double> kappa(static_cast<std::size_t>((y1 - y0) * w));
  for (int y = y0; y < y1; ++y)
    for (int x = 0; x < w; ++x)
      kappa[static_cast<std::size_t>((y - y0) * w + x)] = v.length_per_w(x, y);
  // Channel c's chain output point_map(trilinear) at permuted voxel coordinates q.
  auto value = [&](std::size_t c, const glm::dvec3& q) {
    return (*g.point_maps[c])(trilinear(g.data[c], v.n, q));
  };
  // The reference's gradient: central differences one voxel either side, physical units.
  auto gradient = [&](std::size_t c, const glm::dvec3& q) {
    glm::dvec3 grad;
    for (int a = 0; a < 3; ++a) {
      glm::dvec3 dq(0.0);
      dq[a] = 1.0;
      grad[v.perm[static_cast<std::size_t>(a)]] =
          (value(c, q + dq) - value(c, q - dq)) / (2.0 * v.s[static_cast<std::size_t>(a)]);
    }
    return grad;
  };
  auto to_world = [&](const glm::dvec3& q) {
    glm::dvec3 world;
    for (int a = 0; a < 3; ++a)
      world[v.perm[static_cast<std::size_t>(a)]] = q[a] * v.s[static_cast<std::size_t>(a)];
    return world;
  };
  // isosurface: per pixel of the band, the previous sample (NaN: none) and the surfaces hit.
  const bool surfaces = p.mode == Mode::isosurface;
  const auto band_px = static_cast<std::size_t>(surfaces ? (y1 - y0) * w : 0);
  std::vector<double> prev_f(band_px, std::nan(""));
  std::vector<glm::dvec3> prev_q(band_px);
  std::vector<std::uint8_t> hit(band_px * p.surfaces.size(), 0);
  const Shading lit = sample::surface_shading(p.shading);
  std::vector<std::pair<double, std::size_t>> found;
  // Pre-integration: per pixel of the band, each channel's last raw sample, where it was taken
  // and on which plane (segments join samples of consecutive planes only).
  const bool segments = !g.segments.empty();
  const std::size_t seg_px = segments ? static_cast<std::size_t>((y1 - y0) * w) : 0;
  // With shading, each channel's gradient there too.
  std::vector<double> last_v(seg_px * nc);
  std::vector<glm::dvec3> last_q(seg_px), last_g(p.shading.enabled ? seg_px * nc : 0);
  std::vector<int> last_m(seg_px, -2);
  std::vector<double> vals(nc);
  std::vector<glm::dvec3> grads(p.shading.enabled ? nc : 0);
  // Composites over `out` the segment of every channel from `front` to `back` (raw values per
  // channel; gradients g_front, g_back when shaded) at q, `units` long (sample::mix_segment).
  std::vector<sample::SegmentChannel> seg_channels(segments ? nc : 0);
  for (std::size_t c = 0; c < seg_channels.size(); ++c)
    seg_channels[c] = {g.segments[c], &g.tables[c]->classified, g.tables[c]->gradient_floor};
  auto composite_segment = [&](const double* front, const double* back, const glm::dvec3* g_front,
                               const glm::dvec3* g_back, const glm::dvec3& q, double units,
                               float* out) {
    for (std::size_t c = 0; c < nc; ++c) {
      seg_channels[c].front = front[c], seg_channels[c].back = back[c];
      if (p.shading.enabled)
        seg_channels[c].g_front = g_front[c], seg_channels[c].g_back = g_back[c];
    }
    const glm::dvec4 m =
        sample::mix_segment(seg_channels, units, sample::to_eye(p.camera, to_world(q)), p.shading);
    if (!(m.a > 0)) return;
    const auto wgt = static_cast<float>((1.0 - out[3]) * m.a);
    out[0] += wgt * static_cast<float>(m.r), out[1] += wgt * static_cast<float>(m.g);
    out[2] += wgt * static_cast<float>(m.b), out[3] += wgt;
  };
  // Where samples are taken, in permuted voxel coordinates: the volume's box, narrowed to the
  // clip box, so that what it clips away costs nothing (Clip::keeps still decides at its faces;
  // a sample it skips here it would have clipped: the box is convex, so a ray's samples inside
  // it are consecutive and their segments and crossings are those of the full visit).
  std::array<double, 3> lo = v.lo, hi = v.hi;
  if (p.clip.box)
    for (std::size_t a = 0; a < 3; ++a) {
      const auto axis = static_cast<glm::length_t>(v.perm[a]);
      lo[a] = std::max(lo[a], p.clip.box->lo[axis] / v.s[a] - kPixelSlack);
      hi[a] = std::min(hi[a], p.clip.box->hi[axis] / v.s[a] + kPixelSlack);
    }
  for (std::size_t mi = 0; mi < v.planes.size(); ++mi) {
    const Plane& pl = v.planes[mi];
    if (pl.w < lo[2] || pl.w > hi[2]) continue;
    for (int y = y0; y < y1; ++y) {
      const double js = pl.av + y * pl.bv;
      if (js < lo[1] - kPixelSlack || js > hi[1] + kPixelSlack) continue;
      const int xa =
          static_cast<int>(std::max(0.0, std::ceil((lo[0] - pl.au) / pl.bu - kPixelSlack)));
      const int xb = static_cast<int>(
          std::min<double>(w, std::floor((hi[0] - pl.au) / pl.bu + kPixelSlack) + 1));
      for (int x = xa; x < xb; ++x) {
        const std::size_t px =
            static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + static_cast<std::size_t>(x);
        float* out = (*g.images)[0].data() + 4 * px;
        if (!project && out[3] >= g.threshold) continue;
        ++samples;  // visited: tested against the clip, then classified unless clipped
        const glm::dvec3 q(pl.au + x * pl.bu, js, pl.w);
        if (v.cut_active && glm::dot(q, v.cut) + v.cut0 < 0) continue;
        const glm::dvec3 world = to_world(q);
        const auto bp = static_cast<std::size_t>((y - y0) * w + x);
        if (!p.clip.keeps(world)) {
          if (surfaces) prev_f[bp] = std::nan("");  // no crossing across what is clipped away
          continue;
        }
        if (surfaces) {
          // The first crossing of each surface between this pixel's previous sample and this
          // one on the trilinear field (sample::iso_crossings), shaded, in ray order.
          const double fb = value(0, q), fa = prev_f[bp];
          const glm::dvec3 qa = prev_q[bp];
          prev_f[bp] = fb, prev_q[bp] = q;
          const std::size_t ns = p.surfaces.size();
          sample::iso_crossings([&](double u) { return value(0, qa + u * (q - qa)); }, fa, fb,
                                p.surfaces, std::span(hit).subspan(bp * ns, ns), found);
          for (const auto& [t, k] : found) {
            const glm::dvec3 qs = qa + t * (q - qa);
            const glm::dvec3 col = sample::shade(p.surfaces[k].color, gradient(0, qs),
                                                 sample::to_eye(p.camera, to_world(qs)), lit,
                                                 g.tables[0]->gradient_floor);
            const auto wgt =
                static_cast<float>((1.0 - out[3]) * sample::iso_opacity(p.surfaces[k]));
            out[0] += wgt * static_cast<float>(col.r), out[1] += wgt * static_cast<float>(col.g);
            out[2] += wgt * static_cast<float>(col.b), out[3] += wgt;
          }
          continue;
        }
        if (segments) {
          // The segment from this pixel's sample on the plane before; where there is none (the
          // ray entered the box or the clip since), half a constant segment (trapezoid rule).
          const int m = static_cast<int>(mi);
          const bool whole = m > 0 && last_m[bp] == m - 1;
          const double len = m == 0 || whole ? g.seg_length[mi] : 0.5 * g.seg_length[mi];
          double* prev = last_v.data() + bp * nc;
          glm::dvec3* prev_g = p.shading.enabled ? last_g.data() + bp * nc : nullptr;
          for (std::size_t c = 0; c < nc; ++c) {
            vals[c] = trilinear(g.data[c], v.n, q);
            if (p.shading.enabled) grads[c] = gradient(c, q);
          }
          if (len > 0)
            composite_segment(whole ? prev : vals.data(), vals.data(),
                              whole ? prev_g : grads.data(), grads.data(), q, kappa[bp] * len, out);
          std::copy(vals.begin(), vals.end(), prev);
          if (prev_g) std::copy(grads.begin(), grads.end(), prev_g);
          last_q[bp] = q, last_m[bp] = m;
          continue;
        }
        const double d = kappa[static_cast<std::size_t>((y - y0) * w + x)] * pl.thickness;  // units
        if (project) {
          for (std::size_t c = 0; c < nc; ++c) {
            const double m = value(c, q);
            if (std::isnan(m)) continue;
            float* acc = (*g.images)[c].data() + 4 * px;
            sample::ray_value_add(p.mode, acc[0], acc[1], static_cast<float>(m),
                                  static_cast<float>(d));
            acc[3] = 1.0f;
          }
          continue;
        }
        sample::Mixer mix;
        for (std::size_t c = 0; c < nc; ++c) {
          glm::dvec4 e(g.tables[c]->classified.rgba(trilinear(g.data[c], v.n, q)));
          if (g.gradient) e.a *= g.boundary(trilinear(g.gradient, v.n, q));
          if (!(e.a > 0)) continue;
          glm::dvec3 rgb(e);
          if (p.shading.enabled)
            rgb = sample::shade(rgb, gradient(c, q), sample::to_eye(p.camera, world), p.shading,
                                g.tables[c]->gradient_floor);
          mix.add(rgb, sample::corrected_opacity(e.a, d));
        }
        const glm::dvec4 m = mix.result();
        if (!(m.a > 0)) continue;
        const auto wgt = static_cast<float>((1.0 - out[3]) * m.a);
        out[0] += wgt * static_cast<float>(m.r), out[1] += wgt * static_cast<float>(m.g);
        out[2] += wgt * static_cast<float>(m.b), out[3] += wgt;
      }
    }
  }
  // Rays that left the box (or the clip) after their last sample: it stands for half of the
  // next plane's segment.
  const int last_plane = static_cast<int>(v.planes.size()) - 1;
  for (std::size_t bp = 0; bp < seg_px; ++bp) {
    const int m = last_m[bp];
    if (m < 0 || m >= last_plane) continue;
    const std::size_t px = static_cast<std::size_t>(y0) * static_cast<std::size_t>(w) + bp;
    const double* prev = last_v.data() + bp * nc;
    const glm::dvec3* prev_g = p.shading.enabled ? last_g.data() + bp * nc : nullptr;
    composite_segment(prev, prev, prev_g, prev_g, last_q[bp],
                      kappa[bp] * 0.5 * g.seg_length[static_cast<std::size_t>(m + 1)],
                      (*g.images)[0].data() + 4 * px);
  }
  return samples;
}

}  // namespace

using namespace shearwarp::detail;

RenderResult ShearWarpRenderer::render_general(const RenderInput& input, const RenderParams& p,
                                               const View& view, int threads,
                                               Clock::time_point start) {
  Cache& c = *cache_;
  const std::vector<ChannelView> views = channel_views(input, p);
  const auto prep = Clock::now();
  // Float copies in the axis' order, kept for the last few fields.
  auto floats = [&](const Field& f) -> const float* {
    const auto key = std::make_pair(f.id, view.axis);
    auto it = c.floats.find(key);
    if (it == c.floats.end()) {
      if (c.floats.size() >= 8) c.floats.clear();
      it = c.floats.emplace(key, shearwarp::permute_as_float(f, view.perm)).first;
    }
    return it->second.data();
  };
  General g;
  g.view = &view;
  g.p = &p;
  std::vector<sample::ChannelTables> tables;
  for (const ChannelView& v : views)
    tables.push_back(sample::make_tables(v, p, options_.table_size));
  for (std::size_t i = 0; i < views.size(); ++i) {
    g.data.push_back(floats(*views[i].field));
    g.tables.push_back(&tables[i]);
    g.point_maps.push_back(views[i].point_map);
  }
  std::vector<std::shared_ptr<const sample::SegmentTable>> segment_tables;  // for this frame
  if (preintegrates(p, true) && !view.planes.empty()) {
    // Segment tables by classification table and rounded length (cached).
    g.seg_length = segment_lengths(view);
    const double length = segment_table_length(view, g.seg_length);
    for (const sample::ChannelTables& t : tables)
      segment_tables.push_back(
          c.general_segments.get(t.classified, length, sample::segment_tolerance(p)));
    for (const auto& t : segment_tables) g.segments.push_back(t.get());
  }
  if (p.mode == Mode::boundary) {
    g.gradient = floats(*input.gradient);
    g.boundary = sample::boundary_factor(p.boundary, *input.gradient);
  }
  const bool project = sample::is_projection(p.mode);
  g.threshold = options_.early_termination && !project
                    ? static_cast<float>(options_.opacity_threshold)
                    : 2.0f;
  c.general_images.resize(project ? views.size() : 1);
  for (auto& im : c.general_images)
    im.assign(static_cast<std::size_t>(view.width) * static_cast<std::size_t>(view.height) * 4,
              0.0f);
  g.images = &c.general_images;
  stats_.prepare_ms = ms_since(prep);

  const auto comp = Clock::now();
  if (!view.planes.empty())
    stats_.samples += for_each_band(threads, view.height, p.cancelled,
                                    [&](int y0, int y1) { return general_band(g, y0, y1); });
  stats_.composite_ms = ms_since(comp);

  const auto bg = glm::vec3(p.background);
  const auto pixel = [&](const Homography& h, int x, int y) {
    float s[4];
    if (view.width <= 0) return bg;
    if (!project) {
      if (!warp_fetch(c.general_images[0], view.width, view.height, h, x, y, s)) return bg;
      return glm::vec3(s[0], s[1], s[2]) + (1.0f - s[3]) * bg;
    }
    // Each channel's ray value (weighted by how much of the pixel saw the volume), then added.
    std::array<glm::dvec4, 16> rgba;
    std::size_t n = 0;
    for (std::size_t ch = 0; ch < views.size() && ch < rgba.size(); ++ch) {
      if (!warp_fetch(c.general_images[ch], view.width, view.height, h, x, y, s) || !(s[3] > 0))
        continue;
      const double value = p.mode == Mode::average ? s[0] / s[1] : s[0] / s[3];
      glm::dvec4 col(tables[ch].colors.rgba(value));
      col.a *= s[3];
      rgba[n++] = col;
    }
    return glm::vec3(sample::combine_projection({rgba.data(), n}, p.background));
  };
  RenderResult result =
      warp_frame(view, threads, p.width, p.height, stats_.planes, stats_.warp_ms, pixel);
  result.render_ms = ms_since(start);
  return result;
}

}  // namespace ivie
