// Shear-warp's plain loop: one channel composited through its classification tables.
// Depends on: renderer/sample, renderer/shearwarp (internal.h, rows.h, skip).
#include <algorithm>
#include <cmath>
#include <vector>

#include "renderer/sample/preintegrate.h"
#include "renderer/sample/sample.h"
#include "renderer/shearwarp/internal.h"
#include "renderer/shearwarp/rows.h"

namespace ivie::shearwarp::detail {

namespace {

// Planes between two refreshes of a row's list of non-opaque spans.
constexpr int kSpanRefresh = 4;

struct Span {
  int x0, x1;  // [x0, x1)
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
            const float a0 = e[3] * f.boundary(gvals[i]);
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

}  // namespace

std::int64_t composite_band(const Frame& f, std::span<const std::byte> samples, SampleType type,
                            int y0, int y1) {
  switch (type) {
    case SampleType::uint8:
      return composite_band(f, reinterpret_cast<const std::uint8_t*>(samples.data()), y0, y1);
    case SampleType::uint16:
      return composite_band(f, reinterpret_cast<const std::uint16_t*>(samples.data()), y0, y1);
    case SampleType::float32:
      return composite_band(f, reinterpret_cast<const float*>(samples.data()), y0, y1);
  }
  return 0;
}

}  // namespace ivie::shearwarp::detail
