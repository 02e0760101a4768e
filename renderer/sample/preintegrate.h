// Pre-integrated classification (Engel, Kraus & Ertl, Graphics Hardware 2001): the colour and
// opacity of a whole ray segment over which the sampled value runs linearly from a front value
// to a back value, integrated once per colour map (in double precision) instead of classifying
// the two end samples alone. What a segment is, for every method that samples slab by slab
// (shear-warp on the CPU, the GL methods through a 2-D texture of the same table).
// Depends on: renderer/sample (Table, Mixer, shade).
#pragma once
#include <algorithm>
#include <cmath>
#include <glm/glm.hpp>
#include <memory>
#include <span>
#include <utility>
#include <vector>

#include "renderer/sample/sample.h"

namespace ivie::sample {

// Entries per axis of a segment table: 256 x 256 (1 MiB of floats). Both axes span the
// classification table's interval, so 8-bit data over its whole range is exact at integers.
constexpr int kSegmentTableSize = 256;

// The classification of a ray segment from value f (front) to value b (back), the value linear
// along it (CONTRACT's emission-absorption, integrated along the segment): entry (f, b) holds
// the segment's colour (light emitted toward the eye divided by its opacity) and its mean
// extinction e per unit distance, so that a segment of length d (units) has opacity
// 1 − exp(−e·d), exactly for any d, and that colour (exact for the table's `length`; the colour
// of a segment depends on its length only through the attenuation inside it).
struct SegmentTable {
  int n = 0;                  // >= 2 once built
  double lo = 0, hi = 0;      // the input interval of both axes (clamped outside)
  double length = 0;          // the segment length (units) the colours were integrated for
  std::vector<float> values;  // n x n x (r, g, b, e): entry (f, b) at (b * n + f) * 4

  // The input's fractional entry index in [0, n − 1] (clamped); NaN for NaN.
  double position(double v) const;
  // The bilinear entry (r, g, b, e) at (f, b), each clamped into [lo, hi].
  glm::vec4 entry(double f, double b) const;
  // The segment f -> b of length d units as (r, g, b, opacity); zero when either end is NaN.
  // Inside [lo, hi], one entry; a segment that leaves the interval is cut where it crosses lo
  // and hi, the pieces outside classified as the nearer end and composited front to back (so a
  // map over part of the data range stays right for segments that reach beyond it).
  glm::dvec4 segment(double f, double b, double d) const;
};

// A segment's opacity from its mean extinction per unit `e` and its length `d` in units.
inline double segment_opacity(double e, double d) { return opacity_of_log(-e * d); }

// The lookup of a segment table, for SegmentTable and for the fast paths' tables derived from
// one (shear-warp's per-length opacities): entry (pf, pb) of an n x n table of 4 floats per
// entry (entry (f, b) at (b * n + f) * 4), bilinear; n >= 2, positions within [0, n − 1].
template <class T>
inline void segment_entry(const float* t, int n, T pf, T pb, float* out) {
  const int i = std::min(static_cast<int>(pf), n - 2), j = std::min(static_cast<int>(pb), n - 2);
  const auto tx = static_cast<float>(pf - static_cast<T>(i));
  const auto ty = static_cast<float>(pb - static_cast<T>(j));
  const float* a =
      t +
      (static_cast<std::size_t>(j) * static_cast<std::size_t>(n) + static_cast<std::size_t>(i)) * 4;
  const float* b = a + static_cast<std::size_t>(n) * 4;
  for (int k = 0; k < 4; ++k) {
    const float front = a[k] + tx * (a[4 + k] - a[k]), back = b[k] + tx * (b[4 + k] - b[k]);
    out[k] = front + ty * (back - front);
  }
}

// The rule at a table's ends: a segment from entry position pf to pb (unclamped, finite) cut
// where it crosses 0 and `top` (= n − 1, the ends of the table's interval), the pieces outside
// constant at the nearer end's entry. Fills `pieces` front to back with (front, back, share of
// the segment's length), positions within [0, top]; returns how many (1 to 3). A segment
// wholly beyond one end (or of zero span) is one piece at that end.
template <class T>
inline int cut_segment(T pf, T pb, T top, T (&pieces)[3][3]) {
  const T c0 = std::clamp(pf, T(0), top), c1 = std::clamp(pb, T(0), top);
  const T span = std::abs(pb - pf);
  if (!(span > 0) || (c0 == c1 && (c0 == pf || c1 == pb || (pf < 0) == (pb < 0)))) {
    pieces[0][0] = c0, pieces[0][1] = c1, pieces[0][2] = T(1);
    return 1;
  }
  const T parts[3][3] = {
      {c0, c0, std::abs(c0 - pf)}, {c0, c1, std::abs(c1 - c0)}, {c1, c1, std::abs(pb - c1)}};
  int count = 0;
  for (const auto& part : parts)
    if (part[2] > 0) {
      pieces[count][0] = part[0], pieces[count][1] = part[1], pieces[count][2] = part[2] / span;
      ++count;
    }
  return count;
}

// The segment table of a classification table (`classified`: raw value -> (r, g, b, opacity per
// unit distance), as make_tables() gives it) for segments of `length` units. Extinction is
// −ln(1 − a), capped at kMaxExtinction where a = 1.
SegmentTable pre_integrate(const Table& classified, double length, int n = kSegmentTableSize);

// Segment tables by classification table and length, the last `capacity` kept: a table costs
// tens of milliseconds, a frame that changes only the camera rebuilds none. A table handed out
// stays valid while its holder keeps it, whatever the cache drops since.
class SegmentCache {
 public:
  explicit SegmentCache(std::size_t capacity = 8) : capacity_(capacity) {}
  // The table for `length`; with `tolerance` > 1, a kept table whose length is within that
  // ratio of it serves instead (the nearest), and only when none is a table built.
  std::shared_ptr<const SegmentTable> get(const Table& classified, double length,
                                          double tolerance = 1.0);

 private:
  std::size_t capacity_;
  std::vector<std::pair<Table, std::shared_ptr<const SegmentTable>>> entries_;  // recent last
};

// One channel of a pre-integrated segment: its tables, the raw values at the segment's ends and,
// shaded, the gradients there.
struct SegmentChannel {
  const SegmentTable* segments = nullptr;
  const Table* classified = nullptr;  // the sample tables' (opacity at each end, for shading)
  double gradient_floor = 0;
  double front = 0, back = 0;
  glm::dvec3 g_front{0.0}, g_back{0.0};
};

// The pre-integrated sample of a segment `units` long over every channel, mixed like
// sample::Mixer: (colour, opacity). Shaded (shading.enabled), each channel's colour is lit at
// its two ends (headlight `l`) and the two weighted by the ends' opacities per unit, so a segment
// from a clear end to an opaque one is lit as its opaque end (the GLSL form: glsl.h
// segment_composite()).
glm::dvec4 mix_segment(std::span<const SegmentChannel> channels, double units, const glm::dvec3& l,
                       const Shading& shading);

// The extinction per unit distance an opacity of 1 stands for (opacity 1 − e^−1e4 per unit).
constexpr double kMaxExtinction = 1e4;

// The segment length a table is built for when a frame's length is `d`: d rounded to a step of
// 2^(1/8) (9%), so that a rotating camera, whose slab length changes every frame, reuses tables.
// Opacities stay exact for every d; only the weighting of colours inside a segment is that of
// the rounded length.
double segment_table_length(double d);

// The tolerance (SegmentCache::get) for the frame of `p`: a motion frame (p.slices > 0) takes
// any kept table within 2^(1/2) of its length, so that a drag, whose segment length changes
// every frame, builds almost none (one costs 25-35 ms on 2 cores, ten motion frames); its
// opacities stay exact, only the weighting of colours inside a segment is that of the kept
// length. A still takes its own rounded length's.
inline double segment_tolerance(const RenderParams& p) {
  return p.slices > 0 ? std::sqrt(2.0) : 1.0;
}

}  // namespace ivie::sample
