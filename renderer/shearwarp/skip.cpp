// Empty-space skipping structures: permuted samples, block min-max, visible runs.
// Depends on: renderer/volume.
#include "renderer/shearwarp/skip.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <functional>

namespace ivie::shearwarp {

int Quantizer::operator()(double v) const {
  const double x = (v - lo) * scale + 0.5;
  if (!(x > 0.0)) return 0;  // also NaN
  return x >= n - 1 ? n - 1 : static_cast<int>(x);
}

Quantizer make_quantizer(const Field& field, int n) {
  assert(n >= 2 && "shearwarp::make_quantizer(): a table needs two entries");
  const double span = field.range[1] - field.range[0];
  return {field.range[0], span > 0 ? (n - 1) / span : 0.0, n};
}

namespace {

// Reorders f's samples of type T into `out` (of type O: T itself, or float for the gradient).
template <class T, class O>
void permute_typed(const Field& f, const std::array<int, 3>& perm, std::span<O> out) {
  const std::span<const T> in = f.samples<T>();
  const std::int64_t stride[3] = {1, f.dims[0], f.dims[0] * f.dims[1]};
  const std::int64_t nu = f.dims[static_cast<std::size_t>(perm[0])];
  const std::int64_t nv = f.dims[static_cast<std::size_t>(perm[1])];
  const std::int64_t nw = f.dims[static_cast<std::size_t>(perm[2])];
  const std::int64_t su = stride[perm[0]], sv = stride[perm[1]], sw = stride[perm[2]];
  std::size_t o = 0;
  for (std::int64_t w = 0; w < nw; ++w)
    for (std::int64_t v = 0; v < nv; ++v) {
      const T* src = in.data() + w * sw + v * sv;
      for (std::int64_t u = 0; u < nu; ++u) out[o++] = static_cast<O>(src[u * su]);
    }
}

template <class T>
BlockRanges block_ranges_typed(std::span<const T> s, const std::array<std::int64_t, 3>& n,
                               const Quantizer& q) {
  BlockRanges r;
  r.nu = n[0], r.nv = n[1], r.nw = n[2];
  r.nb = std::max<std::int64_t>(1, (r.nu - 1 + kBlock - 1) / kBlock);
  const auto cells = static_cast<std::size_t>(r.nw * r.nv * r.nb);
  r.lo.resize(cells);
  r.hi.resize(cells);
  std::vector<T> mn(static_cast<std::size_t>(r.nu)), mx(static_cast<std::size_t>(r.nu));
  for (std::int64_t k = 0; k < r.nw; ++k)
    for (std::int64_t j = 0; j < r.nv; ++j) {
      // The four rows a cell of (k, j) touches, clamped at the last slice and row.
      const std::int64_t k1 = std::min(k + 1, r.nw - 1), j1 = std::min(j + 1, r.nv - 1);
      const T* rows[4] = {s.data() + (k * r.nv + j) * r.nu, s.data() + (k * r.nv + j1) * r.nu,
                          s.data() + (k1 * r.nv + j) * r.nu, s.data() + (k1 * r.nv + j1) * r.nu};
      for (std::int64_t u = 0; u < r.nu; ++u) {
        const auto uu = static_cast<std::size_t>(u);
        mn[uu] = std::min(std::min(rows[0][u], rows[1][u]), std::min(rows[2][u], rows[3][u]));
        mx[uu] = std::max(std::max(rows[0][u], rows[1][u]), std::max(rows[2][u], rows[3][u]));
      }
      for (std::int64_t b = 0; b < r.nb; ++b) {
        const std::int64_t first = b * kBlock, last = std::min(r.nu, (b + 1) * kBlock + 1);
        const auto c = static_cast<std::size_t>((k * r.nv + j) * r.nb + b);
        r.lo[c] = static_cast<std::uint16_t>(
            q(static_cast<double>(*std::min_element(mn.begin() + first, mn.begin() + last))));
        r.hi[c] = static_cast<std::uint16_t>(
            q(static_cast<double>(*std::max_element(mx.begin() + first, mx.begin() + last))));
      }
    }
  return r;
}

}  // namespace

std::vector<std::byte> permute_samples(const Field& field, const std::array<int, 3>& perm) {
  std::vector<std::byte> out(field.bytes.size());
  switch (field.type) {
    case SampleType::uint8:
      permute_typed<std::uint8_t>(
          field, perm,
          std::span<std::uint8_t>(reinterpret_cast<std::uint8_t*>(out.data()), out.size()));
      break;
    case SampleType::uint16:
      permute_typed<std::uint16_t>(
          field, perm,
          std::span<std::uint16_t>(reinterpret_cast<std::uint16_t*>(out.data()), out.size() / 2));
      break;
    case SampleType::float32:
      permute_typed<float>(field, perm,
                           std::span<float>(reinterpret_cast<float*>(out.data()), out.size() / 4));
      break;
  }
  return out;
}

std::vector<float> permute_as_float(const Field& field, const std::array<int, 3>& perm) {
  std::vector<float> out(static_cast<std::size_t>(field.voxel_count()));
  switch (field.type) {
    case SampleType::uint8:
      permute_typed<std::uint8_t>(field, perm, std::span<float>(out));
      break;
    case SampleType::uint16:
      permute_typed<std::uint16_t>(field, perm, std::span<float>(out));
      break;
    case SampleType::float32:
      permute_typed<float>(field, perm, std::span<float>(out));
      break;
  }
  // IVIE's rule for infinite voxels: saturated at the finite range before interpolation.
  if (field.nonfinite.pos_inf + field.nonfinite.neg_inf > 0) {
    const auto lo = static_cast<float>(field.range[0]), hi = static_cast<float>(field.range[1]);
    for (float& v : out)
      if (std::isinf(v)) v = v > 0 ? hi : lo;
  }
  return out;
}

BlockRanges block_ranges(std::span<const std::byte> samples, SampleType type,
                         const std::array<std::int64_t, 3>& n, const Quantizer& q) {
  assert(q.n <= 65536 && "shearwarp::block_ranges(): indices must fit 16 bits");
  switch (type) {
    case SampleType::uint8:
      return block_ranges_typed(
          std::span(reinterpret_cast<const std::uint8_t*>(samples.data()), samples.size()), n, q);
    case SampleType::uint16:
      return block_ranges_typed(
          std::span(reinterpret_cast<const std::uint16_t*>(samples.data()), samples.size() / 2), n,
          q);
    case SampleType::float32:
      return block_ranges_typed(
          std::span(reinterpret_cast<const float*>(samples.data()), samples.size() / 4), n, q);
  }
  return {};
}

namespace {

// `v` seen as [outer][count][inner]: each value replaced by the min (Op = less) or max of the
// window [i - radius, i + radius] along the middle axis, cut to the axis' ends. Van Herk and
// Gil-Werman's two passes over blocks of the window's length (three reads a value whatever the
// radius), on kLanes lines at a time copied side by side into scratch padded with `neutral`:
// the slowest axis' lines lie a slice apart (read one value at a time, every read missed the
// cache), and scratch for whole slices cost more in page faults than the passes themselves.
template <class Op>
void dilate_axis(std::vector<std::uint16_t>& v, std::int64_t outer, std::int64_t count,
                 std::int64_t inner, std::int64_t radius, std::uint16_t neutral, Op op) {
  constexpr std::int64_t kLanes = 256;
  const std::int64_t w = 2 * radius + 1, n = count + 2 * radius, lanes = outer * inner;
  std::vector<std::size_t> first(kLanes);  // each line's first value in v
  std::vector<std::uint16_t> p(static_cast<std::size_t>(n * kLanes)), g(p.size()), h(p.size());
  for (std::int64_t l0 = 0; l0 < lanes; l0 += kLanes) {
    const auto m = static_cast<std::size_t>(std::min(kLanes, lanes - l0));
    for (std::size_t l = 0; l < m; ++l) {
      const std::int64_t line = l0 + static_cast<std::int64_t>(l);
      first[l] = static_cast<std::size_t>(line / inner * count * inner + line % inner);
    }
    // Row t of each array: lane l's value t (padded: value t - radius of its line).
    const auto row = [m](std::vector<std::uint16_t>& a, std::int64_t t) {
      return a.data() + static_cast<std::size_t>(t) * m;
    };
    for (std::int64_t t = 0; t < n; ++t) {
      const std::int64_t i = t - radius;
      std::uint16_t* pt = row(p, t);
      if (i < 0 || i >= count) {
        std::fill(pt, pt + m, neutral);
        continue;
      }
      const auto at = static_cast<std::size_t>(i * inner);
      for (std::size_t l = 0; l < m; ++l) pt[l] = v[first[l] + at];
    }
    for (std::int64_t b0 = 0; b0 < n; b0 += w) {
      const std::int64_t b1 = std::min(n, b0 + w) - 1;    // the block [b0, b1]
      std::copy(row(p, b0), row(p, b0) + m, row(g, b0));  // from its start
      for (std::int64_t t = b0 + 1; t <= b1; ++t) {
        const std::uint16_t *prev = row(g, t - 1), *pt = row(p, t);
        std::uint16_t* gt = row(g, t);
        for (std::size_t l = 0; l < m; ++l) gt[l] = std::min(prev[l], pt[l], op);
      }
      std::copy(row(p, b1), row(p, b1) + m, row(h, b1));  // to its end
      for (std::int64_t t = b1 - 1; t >= b0; --t) {
        const std::uint16_t *next = row(h, t + 1), *pt = row(p, t);
        std::uint16_t* ht = row(h, t);
        for (std::size_t l = 0; l < m; ++l) ht[l] = std::min(next[l], pt[l], op);
      }
    }
    // Window i of the padded line is [i, i + w - 1]: one block's end, the next's start.
    for (std::int64_t i = 0; i < count; ++i) {
      const std::uint16_t *hi = row(h, i), *gi = row(g, i + w - 1);
      const auto at = static_cast<std::size_t>(i * inner);
      for (std::size_t l = 0; l < m; ++l) v[first[l] + at] = std::min(hi[l], gi[l], op);
    }
  }
}

}  // namespace

void dilate(const BlockRanges& r, int dk, int dj, int db, BlockRanges& out) {
  out.nu = r.nu, out.nv = r.nv, out.nw = r.nw, out.nb = r.nb;
  out.lo.assign(r.lo.begin(), r.lo.end());  // into out's own storage: no fresh pages
  out.hi.assign(r.hi.begin(), r.hi.end());
  // Separable: along b, then j, then k (each pass reads the last one's result).
  const auto pass = [&](std::int64_t outer, std::int64_t count, std::int64_t inner, int radius) {
    if (radius <= 0 || count <= 1) return;
    dilate_axis(out.lo, outer, count, inner, radius, 0xFFFF, std::less<>{});
    dilate_axis(out.hi, outer, count, inner, radius, 0, std::greater<>{});
  };
  pass(r.nw * r.nv, r.nb, 1, db);
  pass(r.nw, r.nv, r.nb, dj);
  pass(1, r.nw, r.nv * r.nb, dk);
}

Runs build_runs(const BlockRanges& r, const std::vector<std::uint8_t>& visible) {
  // prefix[i] = visible entries below index i: a block is visible iff its range holds one.
  std::vector<std::int32_t> prefix(visible.size() + 1, 0);
  for (std::size_t i = 0; i < visible.size(); ++i) prefix[i + 1] = prefix[i] + (visible[i] ? 1 : 0);
  Runs out;
  out.nv = r.nv;
  out.offsets.reserve(static_cast<std::size_t>(r.nw * r.nv) + 1);
  for (std::int64_t c = 0; c < r.nw * r.nv; ++c) {
    out.offsets.push_back(static_cast<std::uint32_t>(out.runs.size()));
    std::int32_t start = -1;
    for (std::int64_t b = 0; b < r.nb; ++b) {
      const auto i = static_cast<std::size_t>(c * r.nb + b);
      const bool vis = prefix[r.hi[i] + 1u] - prefix[r.lo[i]] > 0;
      if (vis && start < 0) start = static_cast<std::int32_t>(b);
      if (!vis && start >= 0) {
        out.runs.push_back({start, static_cast<std::int32_t>(b)});
        start = -1;
      }
    }
    if (start >= 0) out.runs.push_back({start, static_cast<std::int32_t>(r.nb)});
  }
  out.offsets.push_back(static_cast<std::uint32_t>(out.runs.size()));
  return out;
}

}  // namespace ivie::shearwarp
