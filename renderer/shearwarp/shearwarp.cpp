// Shear-warp: classification tables, front-to-back compositing of the planes into the intermediate
// image (bands of rows on threads), and the bilinear warp to the output. Depends on: renderer/core,
// renderer/volume, renderer/shearwarp (factor, skip).
#include "renderer/shearwarp/shearwarp.h"

#include <algorithm>
#include <atomic>
#include <bit>
#include <cassert>
#include <chrono>
#include <cmath>
#include <map>
#include <thread>

#include "renderer/core/clock.h"
#include "renderer/sample/preintegrate.h"
#include "renderer/sample/sample.h"
#include "renderer/shearwarp/classify.h"
#include "renderer/shearwarp/factor.h"
#include "renderer/shearwarp/skip.h"

namespace ivie {

namespace {

using shearwarp::Plane;
using shearwarp::Table;
using shearwarp::View;
using Clock = std::chrono::steady_clock;

// Runs f(thread index) on `threads` threads (the caller's included).
template <class F>
void on_threads(int threads, F&& f) {
  std::vector<std::jthread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(f, t);
  f(0);
}

// Rows of the intermediate image per unit of work handed to a thread.
constexpr int kBandRows = 8;
// Planes between two refreshes of a row's list of non-opaque spans.
constexpr int kSpanRefresh = 4;
// Slack (in pixels) when mapping a run's voxel interval to pixels: the sampler clamps anyway.
constexpr double kPixelSlack = 1e-6;
// The most planes x intermediate pixels x channels a general-path frame refines by the footprint
// rule (the accuracy suite's float volumes at 160²: about 2e6; the lit demo at 512²: 1.5e8
// unrefined).
constexpr double kGeneralFootprintSamples = 3.2e7;
// The fewest intermediate pixels per voxel of a frame below full quality.
constexpr double kMotionMinOversample = 0.125;

struct Span {
  int x0, x1;  // [x0, x1)
};

// The table with opacity corrected for a ray length of `k` units per sample.
std::vector<float> corrected_table(const Table& t, double k) {
  std::vector<float> out = t.rgba;
  for (std::size_t i = 3; i < out.size(); i += 4)
    out[i] = static_cast<float>(sample::corrected_opacity<double>(t.rgba[i], k));
  return out;
}

// The table with ln(1 - opacity) (sample::transmittance_log) in place of opacity: perspective
// rays correct per pixel (sample::opacity_of_log).
std::vector<float> log_table(const Table& t) {
  std::vector<float> out = t.rgba;
  for (std::size_t i = 3; i < out.size(); i += 4)
    out[i] = static_cast<float>(
        std::max(sample::transmittance_log<double>(t.rgba[i]), sample::kOpaqueLog));
  return out;
}

// Pre-integration: each plane's segment, from the plane before it, in voxels of w; the first
// plane's is the constant stretch its slab reaches beyond it (0 but for an eye inside the
// volume, whose first plane also stands for the part up to the eye).
std::vector<float> segment_lengths(const View& view) {
  const auto& pl = view.planes;
  const double delta = pl.size() > 1 ? std::abs(pl[1].w - pl[0].w) : 0.0;
  std::vector<float> out;
  for (std::size_t m = 0; m < pl.size(); ++m)
    out.push_back(static_cast<float>(m == 0 ? std::max(0.0, pl[0].thickness - 0.5 * delta)
                                            : std::abs(pl[m].w - pl[m - 1].w)));
  return out;
}

// The segment length (units) a view's segment tables are built for: the plane spacing (its
// `lengths`, segment_lengths()) along the central ray, rounded (sample::segment_table_length).
double segment_table_length(const View& view, const std::vector<float>& lengths) {
  const double delta = lengths.size() > 1 ? lengths[1] : lengths.front();
  return sample::segment_table_length(delta *
                                      view.length_per_w(0.5 * view.width, 0.5 * view.height));
}

// Everything the compositing threads share for one frame.
struct Frame {
  const View* view = nullptr;
  const shearwarp::Runs* runs = nullptr;  // null: no empty-space skipping
  shearwarp::Quantizer q;
  Mode mode = Mode::composite;
  std::vector<const float*> plane_table;  // orthographic: per plane, opacity corrected
  const float* log_rgba = nullptr;        // perspective
  const float* mapped = nullptr;          // mip with a point map: mapped value per index
  // boundary: the permuted gradient magnitude, the uncorrected table, and the factor
  // clamp((g - threshold) * inv_scale, 0, 1) (inv_scale 0: the step g > threshold).
  const float* gradient = nullptr;
  const float* rgba = nullptr;
  float g_threshold = 0, g_inv_scale = 0;
  float threshold = 1.0f;               // early termination (> 1: never)
  std::vector<float>* image = nullptr;  // intermediate RGBA (mip: max value, -, -, hit)
  // Pre-integrated composite (seg_n > 0): the segment between a pixel's samples on consecutive
  // planes is classified whole from a segment table of seg_n x seg_n entries, read at (previous
  // sample, this sample). Orthographic: per plane, (r, g, b, opacity) for the length of the
  // segment ending there (null: none ends there). Perspective: one table of (r, g, b, ln
  // transmittance per unit) and per plane the segment's length in voxels of w. Where a ray enters
  // or leaves the box between two planes (through a side), the sample inside stands for half its
  // segment, as in the trapezoid rule: seg_half holds the tables for half of each plane's length.
  int seg_n = 0;
  float seg_scale = 0, seg_offset = 0;  // sample value -> entry position
  // Entry positions outside [seg_lo, seg_hi] are transparent: a segment with both ends below
  // seg_lo (or both above seg_hi) is transparent along its whole length.
  float seg_lo = 0, seg_hi = 0;
  std::vector<const float*> seg_table, seg_half;
  const float* seg_log = nullptr;    // ln transmittance per unit (segments cut at the ends)
  float seg_kappa = 0;               // orthographic: ray length per voxel of w
  std::vector<float> seg_length;
};

// Composites segment (pf -> pb) of table t over intermediate pixel px, front to back. `units` < 0:
// t holds opacities; else t holds ln transmittance per unit and the segment is `units` long.
inline void composite_segment(const float* t, int n, float pf, float pb, float units, float* px) {
  float e[4];
  sample::segment_entry(t, n, pf, pb, e);
  if (!(e[3] != 0.0f)) return;  // transparent (both forms hold 0 there)
  const float a = units >= 0 ? sample::opacity_of_log(units * e[3]) : e[3];
  if (!(a > 0.0f)) return;
  const float wgt = (1.0f - px[3]) * a;
  px[0] += wgt * e[0], px[1] += wgt * e[1], px[2] += wgt * e[2], px[3] += wgt;
}

// Composites the segment from entry position pf to pb when one or both lie outside the table's
// [0, n - 1] (the value crosses an end of the table's interval: its map's first or last control
// point) by sample::cut_segment, each piece front to back for its share of the segment's
// `units` through the ln table.
inline void composite_cut_segment(const float* log_t, int n, float pf, float pb, float units,
                                  float* px) {
  float pieces[3][3];
  const int count = sample::cut_segment(pf, pb, static_cast<float>(n - 1), pieces);
  for (int k = 0; k < count; ++k)
    composite_segment(log_t, n, pieces[k][0], pieces[k][1], units * pieces[k][2], px);
}

// Bilinear (tw = 0) or trilinear sample values of slice rows along one intermediate row.
template <class T>
struct Rows {
  const T* r00;  // slice k, row j
  const T* r01;  // slice k, row j + 1 (or j at the last row)
  const T* r10;  // slice k + 1, row j (trilinear only)
  const T* r11;
  int di;    // 1, or 0 when the slice has one column
  int imax;  // last valid cell index
  float tv, tw;
};

template <class T, bool Trilinear>
void sample_row(const Rows<T>& r, float au, float bu, int x0, int x1, float* out) {
  for (int x = x0; x < x1; ++x) {
    const float is = au + bu * static_cast<float>(x);
    const int i = std::clamp(static_cast<int>(is), 0, r.imax);
    const float t = std::clamp(is - static_cast<float>(i), 0.0f, 1.0f);
    auto lerp = [](float a, float b, float f) { return a + f * (b - a); };
    auto row = [&](const T* p) {
      return lerp(static_cast<float>(p[i]), static_cast<float>(p[i + r.di]), t);
    };
    float v = lerp(row(r.r00), row(r.r01), r.tv);
    if constexpr (Trilinear) v = lerp(v, lerp(row(r.r10), row(r.r11), r.tv), r.tw);
    out[x - x0] = v;
  }
}

// sample_row() where a pixel is one voxel (orthographic, oversample 1): the interpolation weights
// are the same for the whole row (Lacroute–Levoy's constant per-slice weights) and the loads
// contiguous, so the loop vectorises. The ends, where clamping matters, go through sample_row().
template <class T, bool Trilinear>
void sample_row_unit(const Rows<T>& r, float au, int x0, int x1, float* out) {
  const float fa = std::floor(au);
  const int ia = static_cast<int>(fa);
  const float t = au - fa;
  const int xs = std::clamp(-ia, x0, x1), xe = std::clamp(r.imax - ia + 1, xs, x1);
  if (r.di == 0 || xs >= xe) return sample_row<T, Trilinear>(r, au, 1.0f, x0, x1, out);
  sample_row<T, Trilinear>(r, au, 1.0f, x0, xs, out);
  const T *a = r.r00 + ia, *b = r.r01 + ia, *c = r.r10 + ia, *d = r.r11 + ia;
  const float tv = r.tv, tw = r.tw;
  float* o = out - x0;
  for (int x = xs; x < xe; ++x) {
    auto lerp = [](float p, float q, float f) { return p + f * (q - p); };
    float v = lerp(lerp(static_cast<float>(a[x]), static_cast<float>(a[x + 1]), t),
                   lerp(static_cast<float>(b[x]), static_cast<float>(b[x + 1]), t), tv);
    if constexpr (Trilinear)
      v = lerp(v,
               lerp(lerp(static_cast<float>(c[x]), static_cast<float>(c[x + 1]), t),
                    lerp(static_cast<float>(d[x]), static_cast<float>(d[x + 1]), t), tv),
               tw);
    o[x] = v;
  }
  sample_row<T, Trilinear>(r, au, 1.0f, xe, x1, out + (xe - x0));
}

// The sample rows of slice k, row j of a permuted volume (nu x nv per slice).
template <class T>
Rows<T> rows_at(const T* data, const Plane& pl, std::int64_t j, std::int64_t nu, std::int64_t nv,
                float tv) {
  Rows<T> rows;
  rows.r00 = data + (pl.k * nv + j) * nu;
  rows.r01 = rows.r00 + (nv > 1 ? nu : 0);
  rows.r10 = rows.r00 + nv * nu;
  rows.r11 = rows.r01 + nv * nu;
  rows.di = nu > 1 ? 1 : 0;
  rows.imax = static_cast<int>(std::max<std::int64_t>(nu - 2, 0));
  rows.tv = tv;
  rows.tw = pl.tw;
  return rows;
}

// Samples pixels [x0, x1) of one intermediate row of plane `pl` into out[0, x1 - x0).
template <class T>
void sample_span(const Rows<T>& rows, const Plane& pl, bool unit_step, int x0, int x1, float* out) {
  const auto au = static_cast<float>(pl.au), bu = static_cast<float>(pl.bu);
  if (unit_step) {
    if (pl.tw > 0)
      sample_row_unit<T, true>(rows, au, x0, x1, out);
    else
      sample_row_unit<T, false>(rows, au, x0, x1, out);
  } else if (pl.tw > 0) {
    sample_row<T, true>(rows, au, bu, x0, x1, out);
  } else {
    sample_row<T, false>(rows, au, bu, x0, x1, out);
  }
}

// The table entry of sample v, clamped at both ends before the conversion (a value far beyond
// a narrow table's interval overflows the product).
int table_index(float v, float qs, float qo, int nmax) {
  const float x = v * qs + qo;
  if (!(x > 0.0f)) return 0;
  return x >= static_cast<float>(nmax) ? nmax : static_cast<int>(x);
}

// Composites one band of intermediate rows through every plane, front to back.
template <class T>
std::int64_t composite_band(const Frame& f, const T* data, int y0, int y1) {
  const View& v = *f.view;
  const std::int64_t nu = v.n[0], nv = v.n[1];
  const int w = v.width;
  std::vector<float>& img = *f.image;
  std::vector<std::vector<Span>> active(static_cast<std::size_t>(y1 - y0),
                                        std::vector<Span>{{0, w}});
  // Per row, the pixels composited since the spans were last refreshed: only they can have
  // turned opaque, so only they are rescanned.
  std::vector<Span> dirty(static_cast<std::size_t>(y1 - y0), Span{w, 0});
  std::vector<float> vals(static_cast<std::size_t>(w)), gvals(f.gradient ? vals.size() : 0);
  // Pre-integration: per pixel of the band, its last sample's entry position and the plane it
  // was taken on (a segment is composited only between samples of consecutive planes).
  std::vector<float> prev(f.seg_n > 0 ? static_cast<std::size_t>((y1 - y0) * w) : 0);
  std::vector<int> prev_plane(prev.size(), -2);
  const float seg_max = static_cast<float>(f.seg_n - 1), seg_far = 1e6f * std::max(seg_max, 1.0f);
  // Perspective and boundary mode: ray length per voxel of w, per pixel of the band (boundary
  // corrects opacity per sample since its factor comes before the correction).
  std::vector<float> kappa;
  if (v.perspective || f.gradient) {
    kappa.resize(static_cast<std::size_t>((y1 - y0) * w));
    for (int y = y0; y < y1; ++y)
      for (int x = 0; x < w; ++x)
        kappa[static_cast<std::size_t>((y - y0) * w + x)] =
            static_cast<float>(v.length_per_w(x, y));
  }
  const float qs = static_cast<float>(f.q.scale), qo = static_cast<float>(0.5 - f.q.lo * f.q.scale);
  const int nmax = f.q.n - 1;
  const std::int64_t nb =
      std::max<std::int64_t>(1, (nu - 1 + shearwarp::kBlock - 1) / shearwarp::kBlock);
  std::int64_t samples = 0;
  std::vector<Span> segs;

  for (std::size_t m = 0; m < v.planes.size(); ++m) {
    const Plane& pl = v.planes[m];
    const bool unit_step = std::abs(pl.bu - 1.0) < 1e-9;
    bool any_active = false;
    for (int y = y0; y < y1; ++y) {
      const std::vector<Span>& act = active[static_cast<std::size_t>(y - y0)];
      if (act.empty()) continue;
      any_active = true;
      const double js = pl.av + y * pl.bv;
      if (js < v.lo[1] - kPixelSlack || js > v.hi[1] + kPixelSlack) continue;
      const auto j = std::clamp<std::int64_t>(static_cast<std::int64_t>(std::floor(js)), 0,
                                              std::max<std::int64_t>(nv - 2, 0));
      const auto tv = static_cast<float>(std::clamp(js - static_cast<double>(j), 0.0, 1.0));
      const Rows<T> rows = rows_at(data, pl, j, nu, nv, tv);

      // Pixels this row can touch: the view cut (orthographic camera inside the volume)...
      double cx0 = 0, cx1 = w;
      if (v.cut_active) {
        const double alpha = v.cut.x * pl.au + v.cut.y * js + v.cut.z * pl.w + v.cut0;
        const double beta = v.cut.x * pl.bu;
        if (beta > 0)
          cx0 = std::max(cx0, std::ceil(-alpha / beta));
        else if (beta < 0)
          cx1 = std::min(cx1, std::floor(-alpha / beta) + 1);
        else if (alpha < 0)
          continue;
      }
      // ...and the runs of blocks that can be visible.
      segs.clear();
      auto add_run = [&](double ua, double ub) {
        const double xa = std::max(cx0, std::ceil((ua - pl.au) / pl.bu - kPixelSlack));
        const double xb = std::min(cx1, std::floor((ub - pl.au) / pl.bu + kPixelSlack) + 1);
        if (xb <= xa) return;
        const int a = static_cast<int>(xa), b = static_cast<int>(xb);
        for (const Span& s : act) {
          const int lo = std::max(a, s.x0), hi = std::min(b, s.x1);
          if (lo < hi) segs.push_back({lo, hi});
        }
      };
      if (f.runs) {
        for (const auto& run : f.runs->at(pl.k, j))
          add_run(run[0] == 0 ? v.lo[0] : static_cast<double>(run[0] * shearwarp::kBlock),
                  run[1] == nb ? v.hi[0] : static_cast<double>(run[1] * shearwarp::kBlock));
      } else {
        add_run(v.lo[0], v.hi[0]);
      }

      float* irow = img.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(w) * 4;
      if (!segs.empty()) {
        Span& d = dirty[static_cast<std::size_t>(y - y0)];
        d.x0 = std::min(d.x0, segs.front().x0);
        d.x1 = std::max(d.x1, segs.back().x1);
      }
      for (const Span& s : segs) {
        sample_span(rows, pl, unit_step, s.x0, s.x1, vals.data());
        samples += s.x1 - s.x0;
        if (f.mode == Mode::mip) {
          for (int x = s.x0; x < s.x1; ++x) {
            float val = vals[static_cast<std::size_t>(x - s.x0)];
            if (f.mapped) val = f.mapped[table_index(val, qs, qo, nmax)];
            float* px = irow + 4 * x;
            // px[3], the hit flag the warp weighs by, is the state's length: 1 once hit.
            sample::ray_value_add(Mode::mip, px[0], px[3], val, 1.0f - px[3]);
          }
        } else if (f.gradient) {
          sample_span(rows_at(f.gradient, pl, j, nu, nv, tv), pl, unit_step, s.x0, s.x1,
                      gvals.data());
          const float* kap = kappa.data() + static_cast<std::size_t>((y - y0) * w);
          const auto thick = static_cast<float>(pl.thickness);
          for (int x = s.x0; x < s.x1; ++x) {
            const auto i = static_cast<std::size_t>(x - s.x0);
            const float* e = f.rgba + 4 * table_index(vals[i], qs, qo, nmax);
            const float g = gvals[i] - f.g_threshold;
            const float b = f.g_inv_scale > 0 ? std::clamp(g * f.g_inv_scale, 0.0f, 1.0f)
                                              : (g > 0 ? 1.0f : 0.0f);
            const float a0 = e[3] * b;
            if (!(a0 > 0.0f)) continue;
            const float a = sample::corrected_opacity(a0, kap[x] * thick);
            float* px = irow + 4 * x;
            const float wgt = (1.0f - px[3]) * a;
            px[0] += wgt * e[0], px[1] += wgt * e[1], px[2] += wgt * e[2], px[3] += wgt;
          }
        } else if (f.seg_n > 0) {
          const auto row = static_cast<std::size_t>((y - y0) * w);
          float* pv = prev.data() + row;
          int* pp = prev_plane.data() + row;
          const float* kap = v.perspective ? kappa.data() + row : nullptr;
          const float len = f.seg_length[m];
          const int mi = static_cast<int>(m);
          for (int x = s.x0; x < s.x1; ++x) {
            const float val = vals[static_cast<std::size_t>(x - s.x0)];
            if (std::isnan(val)) {  // NaN is transparent: no segment touches it
              pp[x] = -2;
              continue;
            }
            // The entry position, unclamped but finite (a segment that crosses an end of the
            // table is cut there).
            const float back = std::clamp(val * f.seg_scale + f.seg_offset, -seg_far, seg_far);
            // The first plane: the constant stretch before it, if any. Later planes: the segment
            // from the previous plane's sample, or, where the ray entered the box since (or left
            // skipped space, where the segment is transparent anyway), half a constant segment.
            const bool whole = mi > 0 && pp[x] == mi - 1;
            const float front = whole ? pv[x] : back;
            pv[x] = back;
            pp[x] = mi;
            const float cf = std::clamp(front, 0.0f, seg_max), cb = std::clamp(back, 0.0f, seg_max);
            if (std::max(cf, cb) < f.seg_lo || std::min(cf, cb) > f.seg_hi) continue;
            const float l = mi == 0 || whole ? len : 0.5f * len;
            if (!(l > 0)) continue;
            const float units = v.perspective ? kap[x] * l : f.seg_kappa * l;
            if ((cf != front || cb != back) &&
                !((front < 0 && back < 0) || (front > seg_max && back > seg_max))) {
              composite_cut_segment(f.seg_log, f.seg_n, front, back, units, irow + 4 * x);
              continue;
            }
            const float* t = v.perspective      ? f.seg_log
                             : mi == 0 || whole ? f.seg_table[m]
                                                : f.seg_half[m];
            composite_segment(t, f.seg_n, cf, cb, v.perspective ? units : -1.0f, irow + 4 * x);
          }
        } else if (v.perspective) {
          const float* kap = kappa.data() + static_cast<std::size_t>((y - y0) * w);
          const auto thick = static_cast<float>(pl.thickness);
          for (int x = s.x0; x < s.x1; ++x) {
            const float* e = f.log_rgba + 4 * table_index(vals[static_cast<std::size_t>(x - s.x0)],
                                                          qs, qo, nmax);
            if (e[3] == 0.0f) continue;
            const float a = sample::opacity_of_log(kap[x] * thick * e[3]);
            float* px = irow + 4 * x;
            const float wgt = (1.0f - px[3]) * a;
            px[0] += wgt * e[0], px[1] += wgt * e[1], px[2] += wgt * e[2], px[3] += wgt;
          }
        } else {
          const float* table = f.plane_table[m];
          for (int x = s.x0; x < s.x1; ++x) {
            const float* e =
                table + 4 * table_index(vals[static_cast<std::size_t>(x - s.x0)], qs, qo, nmax);
            float* px = irow + 4 * x;
            const float wgt = (1.0f - px[3]) * e[3];
            px[0] += wgt * e[0], px[1] += wgt * e[1], px[2] += wgt * e[2], px[3] += wgt;
          }
        }
      }
    }
    if (!any_active) break;
    if (f.threshold <= 1.0f && m % kSpanRefresh == kSpanRefresh - 1) {
      // Drop the pixels that became opaque from the rows' span lists.
      for (int y = y0; y < y1; ++y) {
        Span& d = dirty[static_cast<std::size_t>(y - y0)];
        if (d.x1 <= d.x0) continue;
        std::vector<Span>& act = active[static_cast<std::size_t>(y - y0)];
        const float* irow =
            img.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(w) * 4;
        std::vector<Span> next;
        auto keep = [&](int x0, int x1) {
          if (!next.empty() && next.back().x1 == x0)
            next.back().x1 = x1;
          else
            next.push_back({x0, x1});
        };
        for (const Span& s : act) {
          if (s.x1 <= d.x0 || s.x0 >= d.x1) {
            keep(s.x0, s.x1);
            continue;
          }
          if (s.x0 < d.x0) keep(s.x0, d.x0);
          const int end = std::min(s.x1, d.x1);
          int start = -1;
          for (int x = std::max(s.x0, d.x0); x < end; ++x) {
            const bool open = irow[4 * x + 3] < f.threshold;
            if (open && start < 0) start = x;
            if (!open && start >= 0) keep(start, x), start = -1;
          }
          if (start >= 0) keep(start, end);
          if (s.x1 > d.x1) keep(d.x1, s.x1);
        }
        act = std::move(next);
        d = {w, 0};
      }
    }
  }
  // Rays that left the box through a side after their last sample: that sample stands for half
  // of the next plane's segment (nothing lies behind it on this pixel's ray).
  if (f.seg_n > 0) {
    const int last = static_cast<int>(v.planes.size()) - 1;
    for (int y = y0; y < y1; ++y) {
      const auto row = static_cast<std::size_t>((y - y0) * w);
      float* irow = img.data() + static_cast<std::size_t>(y) * static_cast<std::size_t>(w) * 4;
      for (int x = 0; x < w; ++x) {
        const int m = prev_plane[row + static_cast<std::size_t>(x)];
        if (m < 0 || m >= last) continue;
        const auto next = static_cast<std::size_t>(m + 1);
        const float l = 0.5f * f.seg_length[next];
        const float at = std::clamp(prev[row + static_cast<std::size_t>(x)], 0.0f, seg_max);
        composite_segment(v.perspective ? f.seg_log : f.seg_half[next], f.seg_n, at, at,
                          v.perspective ? kappa[row + static_cast<std::size_t>(x)] * l : -1.0f,
                          irow + 4 * x);
      }
    }
  }
  return samples;
}

// The general path (several channels, shading, clipping, minip, average): every sample through
// renderer/sample, on float copies of the channels in the axis' order. Slower than the tabled
// single-channel loops above, which stay the path of plain scenes.
struct General {
  const View* view = nullptr;
  const RenderParams* p = nullptr;
  std::vector<const float*> data;  // per channel, permuted float samples
  std::vector<const sample::ChannelTables*> tables;
  std::vector<const PointMap*> point_maps;
  const float* gradient = nullptr;  // boundary mode
  double boundary_scale = 0;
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
          if (g.gradient) {
            const double gm = trilinear(g.gradient, v.n, q) - p.boundary.threshold;
            e.a *= g.boundary_scale > 0 ? std::clamp(gm / g.boundary_scale, 0.0, 1.0)
                                        : (gm > 0 ? 1.0 : 0.0);
          }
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

// Output pixel (x, y) -> intermediate (xi, yi) = (n0 . q, n1 . q) / (d . q), q = (x, y, 1);
// affine when orthographic (d = (0, 0, 1)). The ray exists where d . q > 0.
struct Homography {
  glm::dvec3 n0, n1, d;
};

Homography warp_homography(const View& v) {
  Homography h;
  if (v.perspective) {
    // xi = ((eye.x - u0) a.z + (w0 - eye.z) a.x) / (p a.z) for the ray direction a(x, y).
    const double k = (v.w0 - v.eye.z) / v.p;
    const double sign = k >= 0 ? 1.0 : -1.0;  // so that the ray's t > 0 reads d . q > 0
    for (int c = 0; c < 3; ++c) {
      const glm::dvec3 a = c == 0 ? v.warp_ox : c == 1 ? v.warp_oy : v.warp_o;
      h.n0[c] = sign * ((v.eye.x - v.u0) / v.p * a.z + k * a.x);
      h.n1[c] = sign * ((v.eye.y - v.v0) / v.p * a.z + k * a.y);
      h.d[c] = sign * a.z;
    }
    return h;
  }
  double x0, y0, x1, y1, x2, y2;
  v.to_intermediate(0, 0, x0, y0);
  v.to_intermediate(1, 0, x1, y1);
  v.to_intermediate(0, 1, x2, y2);
  h.n0 = {x1 - x0, x2 - x0, x0};
  h.n1 = {y1 - y0, y2 - y0, y0};
  h.d = {0, 0, 1};
  return h;
}

// The bilinear sample of the intermediate image for output pixel (x, y); false outside it (the
// background exactly, as the reference's rays that miss the box: blending with zero there would
// smear face-on edges).
bool warp_fetch(const std::vector<float>& img, int w, int h, const Homography& m, int x, int y,
                float out[4]) {
  const glm::dvec3 q(x, y, 1.0);
  const double den = glm::dot(m.d, q);
  if (!(den > 0)) return false;
  const double xi = glm::dot(m.n0, q) / den, yi = glm::dot(m.n1, q) / den;
  if (!(xi >= 0 && yi >= 0 && xi <= w - 1 && yi <= h - 1)) return false;
  const int x0 = std::min(static_cast<int>(xi), std::max(w - 2, 0));
  const int y0 = std::min(static_cast<int>(yi), std::max(h - 2, 0));
  const int dx = w > 1 ? 4 : 0;
  const std::size_t dy = h > 1 ? static_cast<std::size_t>(w) * 4 : 0;
  const auto tx = static_cast<float>(xi - x0), ty = static_cast<float>(yi - y0);
  const float* p = img.data() + (static_cast<std::size_t>(y0) * static_cast<std::size_t>(w) +
                                 static_cast<std::size_t>(x0)) *
                                    4;
  for (int k = 0; k < 4; ++k) {
    const float top = p[k] + tx * (p[k + dx] - p[k]);
    const float bot = p[k + dy] + tx * (p[k + dy + dx] - p[k + dy]);
    out[k] = top + ty * (bot - top);
  }
  return true;
}

// Fills `out` with pixel(h, x, y) (linear RGB, then to bytes) on `threads` threads: the warp
// shared by both paths.
template <class F>
void warp_image(const View& view, int threads, Image& out, F&& pixel);

// round(clamp(v, 0, 1) * 255) (to_byte() without its double and lround).
std::uint8_t fast_byte(float v) {
  if (!(v > 0.0f)) return 0;
  return static_cast<std::uint8_t>(std::min(v, 1.0f) * 255.0f + 0.5f);
}

template <class F>
void warp_image(const View& view, int threads, Image& out, F&& pixel) {
  const Homography h = warp_homography(view);
  std::atomic<int> next_row{0};
  on_threads(threads, [&](int) {
    for (int y = next_row++; y < out.height; y = next_row++) {
      std::uint8_t* o = out.pixel(0, y);
      for (int x = 0; x < out.width; ++x, o += 4) {
        const glm::vec3 rgb = pixel(h, x, y);
        for (int k = 0; k < 3; ++k) o[k] = fast_byte(rgb[k]);
        o[3] = 255;
      }
    }
  });
}

// The pre-integrated forms of one classification table: its segment table, built for a
// rounded segment length (sample::segment_table_length), and what the loops read: (r, g, b,
// opacity) per segment length (orthographic) or (r, g, b, ln transmittance per unit).
class PlainSegments {
 public:
  // Fills f's seg_* fields for `view`, whose planes' segments are `lengths` voxels of w.
  // `tolerance`: sample::SegmentCache::get's.
  void prepare(const Table& table, const shearwarp::Quantizer& q, const View& view,
               std::vector<float> lengths, double tolerance, Frame& f) {
    if (classified_.n == 0) {  // once: a new classification table makes a new PlainSegments
      classified_.n = q.n, classified_.components = 4, classified_.lo = q.lo;
      classified_.hi = q.scale > 0 ? q.lo + (q.n - 1) / q.scale : q.lo;
      classified_.values = table.rgba;
    }
    // A rotating camera's segment length moves between rounded lengths: their tables are kept
    // (one kept alone was rebuilt, 26 ms, every other motion frame of a drag at 256^3).
    const auto got = cache_.get(classified_, segment_table_length(view, lengths), tolerance);
    if (got != held_) {
      held_ = got;
      alpha_.clear();
      log_.clear();
    }
    const sample::SegmentTable& seg = *held_;
    const int n = seg.n;
    f.seg_n = n;
    f.seg_scale = seg.hi > seg.lo
                      ? static_cast<float>((n - 1) / (seg.hi - seg.lo))
                      : 0.0f;
    f.seg_offset = static_cast<float>(-seg.lo * f.seg_scale);
    // The visible entries of the classification table, as segment table positions (widened by
    // one entry: the segment table interpolates).
    int first = q.n, last = -1;
    for (int i = 0; i < q.n; ++i)
      if (table.visible[static_cast<std::size_t>(i)]) first = std::min(first, i), last = i;
    const double per_entry = q.n > 1 ? (n - 1) / static_cast<double>(q.n - 1) : 0.0;
    f.seg_lo = static_cast<float>(first * per_entry - 1.0);
    f.seg_hi = static_cast<float>(last < 0 ? -2.0 : last * per_entry + 1.0);
    if (log_.empty()) {
      log_ = seg.values;
      for (std::size_t i = 3; i < log_.size(); i += 4) log_[i] = -seg.values[i];
    }
    f.seg_log = log_.data();
    if (!view.perspective) {
      const double kappa = view.length_per_w(0, 0);
      f.seg_kappa = static_cast<float>(kappa);
      if (alpha_.size() > 24) alpha_.clear();
      auto find = [&](double d) {
        return std::find_if(alpha_.begin(), alpha_.end(),
                            [&](const auto& e) { return e.first == d; });
      };
      for (const float len : lengths)
        for (const double d : {len * kappa, 0.5 * len * kappa}) {
          if (!(d > 0) || find(d) != alpha_.end()) continue;
          std::vector<float> a = seg.values;
          for (std::size_t i = 3; i < a.size(); i += 4)
            a[i] = static_cast<float>(sample::segment_opacity(seg.values[i], d));
          alpha_.emplace_back(d, std::move(a));
        }
      // Pointers only once the cache stops growing.
      for (const float len : lengths) {
        f.seg_table.push_back(len > 0 ? find(len * kappa)->second.data() : nullptr);
        f.seg_half.push_back(len > 0 ? find(0.5 * len * kappa)->second.data() : nullptr);
      }
    }
    f.seg_length = std::move(lengths);
  }

 private:
  sample::Table classified_;  // `table` as the sample model's, the segment tables' input
  sample::SegmentCache cache_;
  std::shared_ptr<const sample::SegmentTable> held_;  // the one alpha_ and log_ are made from
  std::vector<std::pair<double, std::vector<float>>> alpha_;
  std::vector<float> log_;
};

}  // namespace

struct ShearWarpRenderer::Cache {
  // Per principal axis: the permuted samples and the skipping structures built on them.
  struct Axis {
    std::uint64_t field_id = 0;
    std::vector<std::byte> permuted;  // empty for z: the field is already in that order
    std::uint64_t gradient_id = 0;    // boundary mode: the gradient permuted as floats
    std::vector<float> gradient;
    int ranges_n = 0;  // table size the ranges were quantised for (0: not built)
    shearwarp::BlockRanges ranges;
    std::vector<std::uint8_t> runs_visible;  // the classification the runs were built for
    shearwarp::Runs runs;
    // Pre-integration: the ranges dilated by (dk, dj, db) and their runs, the most recently
    // used first. Two, so that a drag's motion frames (planes several voxels apart) and the
    // still after it (one apart) each find theirs.
    struct Dilated {
      std::array<int, 3> dilation{-1, -1, -1};
      shearwarp::BlockRanges ranges;
      std::vector<std::uint8_t> visible;
      shearwarp::Runs runs;
    };
    std::vector<Dilated> dilated;
  };
  static constexpr std::size_t kDilations = 2;
  Axis axes[3];
  // The last classification table and what it was made from.
  std::uint64_t table_field = 0;
  int table_n = 0;
  ColorMap colormap;
  PointMap point_map;
  Mode mode = Mode::composite;
  IsoParams iso;
  Table table;
  std::vector<std::uint8_t> skip_visible;  // table.visible per index of the block ranges
  std::vector<std::pair<double, std::vector<float>>> corrected;  // by ray length per sample
  PlainSegments segments;
  std::vector<float> image;  // the intermediate image
  // The general path: float copies of channels in each axis' order, by field id; its images.
  std::map<std::pair<std::uint64_t, int>, std::vector<float>> floats;
  std::vector<std::vector<float>> general_images;
  sample::SegmentCache general_segments;  // the general path's segment tables
};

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
  const double min_oversample = p.slices > 0 || options_.plane_factor < 1.0 ? kMotionMinOversample : 1.0;
  const auto factor = [&](bool finer, int max_footprint) {
    return shearwarp::factor_view(field, p.camera, p.width, p.height, p.slices, options_.oversample,
                                  options_.plane_factor * std::max(p.slice_factor, 1.0), finer ? 2.0 : 1.0,
                                  max_footprint, min_oversample);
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
  if (c.table_field != field.id || c.table_n != options_.table_size || !(c.colormap == p.colormap) ||
      !(c.point_map == p.point_map) || c.mode != p.mode || !(c.iso == p.iso)) {
    c.table = shearwarp::make_table(field, p, options_.table_size);
    c.skip_visible = shearwarp::visible_per_index(c.table, sq);
    c.corrected.clear();
    c.segments = {};  // made from the table
    c.table_field = field.id, c.table_n = options_.table_size, c.colormap = p.colormap;
    c.point_map = p.point_map, c.mode = p.mode, c.iso = p.iso;
  }
  const shearwarp::Quantizer& q = c.table.q;

  // The intermediate image lives in the cache: a fresh allocation each frame costs page faults.
  std::vector<float>& img = c.image;
  img.assign(static_cast<std::size_t>(view.width) * static_cast<std::size_t>(view.height) * 4,
             0.0f);
  if (!view.planes.empty()) {
    // Samples in the axis' order, and the runs under this classification (cached).
    Cache::Axis& ax = c.axes[view.axis];
    if (ax.field_id != field.id) {
      ax = {};
      ax.field_id = field.id;
      if (view.axis != 2) ax.permuted = shearwarp::permute_samples(field, view.perm);
    }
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
    if (skip) {
      if (ax.ranges_n != sq.n) {
        ax.ranges = shearwarp::block_ranges(samples, field.type, view.n, sq);
        ax.ranges_n = sq.n;
        ax.runs_visible.clear();
        ax.dilated.clear();
        ++stats_.skip_builds;
      }
      if (!preintegrate && ax.runs_visible != c.skip_visible) {
        ax.runs = shearwarp::build_runs(ax.ranges, c.skip_visible);
        ax.runs_visible = c.skip_visible;
        ++stats_.skip_builds;
      }
      if (preintegrate) {
        auto it = std::find_if(ax.dilated.begin(), ax.dilated.end(),
                               [&](const auto& d) { return d.dilation == dilation; });
        if (it == ax.dilated.end()) {
          // A new one, or the least recently used one's storage reused.
          if (ax.dilated.size() < Cache::kDilations) ax.dilated.emplace_back();
          it = std::prev(ax.dilated.end());
          it->dilation = dilation;
          it->visible.clear();
          shearwarp::dilate(ax.ranges, dilation[0], dilation[1], dilation[2], it->ranges);
          ++stats_.skip_builds;
        }
        std::rotate(ax.dilated.begin(), it, std::next(it));  // now the most recently used
        it = ax.dilated.begin();
        if (it->visible != c.skip_visible) {
          it->runs = shearwarp::build_runs(it->ranges, c.skip_visible);
          it->visible = c.skip_visible;
          ++stats_.skip_builds;
        }
      }
    }

    Frame f;
    f.view = &view;
    f.runs = skip ? (preintegrate ? &ax.dilated.front().runs : &ax.runs) : nullptr;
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
      const Field& g = *input.gradient;
      if (ax.gradient_id != g.id) {
        ax.gradient = shearwarp::permute_as_float(g, view.perm);
        ax.gradient_id = g.id;
      }
      // The reference's factor: scale 0 means (max gradient - threshold); <= 0 there: a step.
      const double scale =
          p.boundary.scale > 0 ? p.boundary.scale : g.range[1] - p.boundary.threshold;
      f.gradient = ax.gradient.data();
      f.rgba = c.table.rgba.data();
      f.g_threshold = static_cast<float>(p.boundary.threshold);
      f.g_inv_scale = scale > 0 ? static_cast<float>(1.0 / scale) : 0.0f;
    } else if (preintegrate) {
      c.segments.prepare(c.table, q, view, std::move(seg_length), sample::segment_tolerance(p), f);
    } else if (view.perspective) {
      logs = log_table(c.table);
      f.log_rgba = logs.data();
    } else {
      const double kappa = view.length_per_w(0, 0);
      // A frame needs two or three lengths (end planes are half as thick); a few views' worth
      // stay cached, so a still camera rebuilds nothing.
      if (c.corrected.size() > 16) c.corrected.clear();
      for (const Plane& pl : view.planes) {
        const double k = pl.thickness * kappa;
        auto it = std::find_if(c.corrected.begin(), c.corrected.end(),
                               [&](const auto& e) { return e.first == k; });
        if (it == c.corrected.end())
          it = c.corrected.insert(c.corrected.end(), {k, corrected_table(c.table, k)});
        f.plane_table.push_back(nullptr);
      }
      // Pointers only once the cache stops growing.
      for (std::size_t m = 0; m < view.planes.size(); ++m) {
        const double k = view.planes[m].thickness * kappa;
        f.plane_table[m] = std::find_if(c.corrected.begin(), c.corrected.end(), [&](const auto& e) {
                             return e.first == k;
                           })->second.data();
      }
    }
    stats_.prepare_ms = ms_since(prep);

    const auto comp = Clock::now();
    std::atomic<int> next{0};
    std::vector<std::int64_t> counts(static_cast<std::size_t>(threads), 0);
    on_threads(threads, [&](int t) {
      for (int band = next++; band * kBandRows < view.height; band = next++) {
        if (p.cancelled && p.cancelled()) return;  // the image is discarded
        const int y0 = band * kBandRows, y1 = std::min(view.height, y0 + kBandRows);
        std::int64_t n = 0;
        switch (field.type) {
          case SampleType::uint8:
            n = composite_band(f, reinterpret_cast<const std::uint8_t*>(samples.data()), y0, y1);
            break;
          case SampleType::uint16:
            n = composite_band(f, reinterpret_cast<const std::uint16_t*>(samples.data()), y0, y1);
            break;
          case SampleType::float32:
            n = composite_band(f, reinterpret_cast<const float*>(samples.data()), y0, y1);
            break;
        }
        counts[static_cast<std::size_t>(t)] += n;
      }
    });
    for (auto n : counts) stats_.samples += n;
    stats_.composite_ms = ms_since(comp);
  } else {
    stats_.prepare_ms = ms_since(prep);
  }

  // The warp: each output pixel's ray meets the base plane; bilinear in the intermediate image;
  // the background blended under last.
  const auto warp = Clock::now();
  RenderResult result;
  result.image = Image(p.width, p.height);
  result.slices = stats_.planes;
  const auto bg = glm::vec3(p.background);
  warp_image(view, threads, result.image, [&](const Homography& h, int x, int y) {
    float s[4];
    if (!(view.width > 0 && warp_fetch(img, view.width, view.height, h, x, y, s))) return bg;
    if (p.mode != Mode::mip) return glm::vec3(s[0], s[1], s[2]) + (1.0f - s[3]) * bg;
    if (!(s[3] > 0)) return bg;
    const glm::dvec4 col = p.colormap.at(s[0] / s[3]);
    const auto a = static_cast<float>(std::clamp(col.a, 0.0, 1.0)) * s[3];
    return a * glm::vec3(col) + (1.0f - a) * bg;
  });
  stats_.warp_ms = ms_since(warp);
  result.render_ms = ms_since(start);
  return result;
}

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
    g.boundary_scale =
        p.boundary.scale > 0 ? p.boundary.scale : input.gradient->range[1] - p.boundary.threshold;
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
  std::atomic<int> next{0};
  std::vector<std::int64_t> counts(static_cast<std::size_t>(threads), 0);
  if (!view.planes.empty())
    on_threads(threads, [&](int t) {
      for (int band = next++; band * kBandRows < view.height; band = next++) {
        if (p.cancelled && p.cancelled()) return;  // the image is discarded
        counts[static_cast<std::size_t>(t)] +=
            general_band(g, band * kBandRows, std::min(view.height, (band + 1) * kBandRows));
      }
    });
  for (auto n : counts) stats_.samples += n;
  stats_.composite_ms = ms_since(comp);

  const auto warp = Clock::now();
  RenderResult result;
  result.image = Image(p.width, p.height);
  result.slices = stats_.planes;
  const auto bg = glm::vec3(p.background);
  warp_image(view, threads, result.image, [&](const Homography& h, int x, int y) {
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
  });
  stats_.warp_ms = ms_since(warp);
  result.render_ms = ms_since(start);
  return result;
}

}  // namespace ivie
