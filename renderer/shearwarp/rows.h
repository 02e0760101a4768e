// Shear-warp's row sampling: slice values along one intermediate row (bilinear or trilinear).
// Depends on: renderer/shearwarp (factor.h: Plane).
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "renderer/shearwarp/factor.h"

namespace ivie::shearwarp::detail {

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

}  // namespace ivie::shearwarp::detail
