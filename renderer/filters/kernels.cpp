// Internal region kernels of the operators: contiguous x loops the compiler vectorises, rows
// split over z across cores, replicate borders through clamped row addressing.
// Depends on: renderer/filters (ops, parallel).
#include "renderer/filters/kernels.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstring>
#include <map>
#include <mutex>
#include <utility>

#include "renderer/filters/parallel.h"
#include "renderer/filters/scratch.h"

namespace ivie::filters::detail {

namespace {

using I = std::int64_t;

// A block read with replicate addressing: indices outside the volume are clamped to its faces.
struct Src {
  const float* data;
  Region r;
  Dims dims;
  I sx, sxy;
  Src(const BlockView& b, const Dims& d)
      : data(b.data), r(b.region), dims(d), sx(b.region.extent(0)), sxy(b.region.extent(0) * b.region.extent(1)) {}
  I clamp(int a, I v) const { return std::clamp<I>(v, 0, dims[static_cast<std::size_t>(a)] - 1); }
  // Pointer to voxel (x, y, z) with y and z clamped to the volume; x must lie in the block.
  const float* at(I x, I y, I z) const {
    y = clamp(1, y);
    z = clamp(2, z);
    assert(x >= r.lo[0] && x < r.hi[0] && y >= r.lo[1] && y < r.hi[1] && z >= r.lo[2] && z < r.hi[2] &&
           "filters::Src::at(): voxel outside the input block");
    return data + (z - r.lo[2]) * sxy + (y - r.lo[1]) * sx + (x - r.lo[0]);
  }
  // dst[i] = g(clamp(x0 - rad + i), y, z) for i in [0, n + 2 rad).
  void padded_row(I x0, I n, I rad, I y, I z, float* dst) const {
    const I first = std::max<I>(x0 - rad, 0), last = std::min<I>(x0 + n + rad, dims[0]);  // unclamped span
    const float* row = at(r.lo[0], y, z) - r.lo[0];
    assert(first >= r.lo[0] && last <= r.hi[0] && "filters::Src::padded_row(): row outside the input block");
    for (I x = x0 - rad; x < first; ++x) dst[x - x0 + rad] = row[0];
    std::memcpy(dst + (first - x0 + rad), row + first, static_cast<std::size_t>(last - first) * sizeof(float));
    for (I x = last; x < x0 + n + rad; ++x) dst[x - x0 + rad] = row[dims[0] - 1];
  }
};

// Row pointer into a destination dense over `r`.
float* dst_row(float* dst, const Region& r, I y, I z) {
  return dst + ((z - r.lo[2]) * r.extent(1) + (y - r.lo[1])) * r.extent(0);
}

// The innermost loops, compiled twice (AVX2 and baseline x86-64) and picked at load time: the
// build targets any x86-64, the machines that run it mostly have AVX2. Not under ThreadSanitizer:
// the clones' resolvers run while the dynamic loader relocates the program, before the TSan
// runtime is set up, and GCC instruments them, so every program crashed before main().
#if defined(__SANITIZE_THREAD__)
#define IVIE_VECTOR_CLONES
#else
#define IVIE_VECTOR_CLONES __attribute__((target_clones("avx2", "default")))
#endif

IVIE_VECTOR_CLONES void scaled_copy(float* acc, const float* src, float w, I n) {
  for (I i = 0; i < n; ++i) acc[i] = w * src[i];
}
IVIE_VECTOR_CLONES void scaled_add(float* acc, const float* src, float w, I n) {
  for (I i = 0; i < n; ++i) acc[i] += w * src[i];
}
IVIE_VECTOR_CLONES void scaled_add_pair(float* acc, const float* a, const float* b, float w, I n) {
  for (I i = 0; i < n; ++i) acc[i] += w * (a[i] + b[i]);
}
IVIE_VECTOR_CLONES void max_into(float* acc, const float* src, I n) {
  for (I i = 0; i < n; ++i) acc[i] = std::max(acc[i], src[i]);
}
IVIE_VECTOR_CLONES void min_into(float* acc, const float* src, I n) {
  for (I i = 0; i < n; ++i) acc[i] = std::min(acc[i], src[i]);
}

template <Reduce R>
void combine(float* acc, const float* src, float w, I n, bool first) {
  if (first) {
    if constexpr (R == Reduce::sum)
      scaled_copy(acc, src, w, n);
    else
      std::memcpy(acc, src, static_cast<std::size_t>(n) * sizeof(float));
  } else if constexpr (R == Reduce::sum) {
    scaled_add(acc, src, w, n);
  } else if constexpr (R == Reduce::max) {
    max_into(acc, src, n);
  } else {
    min_into(acc, src, n);
  }
}

template <Reduce R>
void line_pass(const BlockView& in, const Dims& dims, const Region& out, float* dst, int axis, std::span<const float> w) {
  const Src s(in, dims);
  const I rad = static_cast<I>(w.size() - 1) / 2, n = out.extent(0);
  // Symmetric weights (Gaussian, box) add mirrored taps first: half the multiplies.
  bool symmetric = R == Reduce::sum;
  for (I k = 0; k < rad; ++k) symmetric = symmetric && w[static_cast<std::size_t>(k)] == w[static_cast<std::size_t>(2 * rad - k)];
  auto row = [&](I y, I z, float* pad) {
    float* o = dst_row(dst, out, y, z);
    if (axis == 0) s.padded_row(out.lo[0], n, rad, y, z, pad);
    auto tap = [&](I k) {
      return axis == 0 ? pad + k : s.at(out.lo[0], y + (axis == 1 ? k - rad : 0), z + (axis == 2 ? k - rad : 0));
    };
    if (symmetric) {
      combine<R>(o, tap(rad), w[static_cast<std::size_t>(rad)], n, true);
      for (I k = 0; k < rad; ++k) scaled_add_pair(o, tap(k), tap(2 * rad - k), w[static_cast<std::size_t>(k)], n);
      return;
    }
    for (I k = 0; k <= 2 * rad; ++k) combine<R>(o, tap(k), w[static_cast<std::size_t>(k)], n, k == 0);
  };
  if (axis == 2) {
    // Along z, consecutive output rows of one y share 2r of their 2r + 1 input rows: walking z
    // innermost keeps a column of rows in cache instead of re-reading 2r + 1 slices per row.
    parallel_for(out.lo[1], out.hi[1], [&](I y0, I y1) {
      for (I y = y0; y < y1; ++y)
        for (I z = out.lo[2]; z < out.hi[2]; ++z) row(y, z, nullptr);
    });
    return;
  }
  parallel_for(out.lo[2], out.hi[2], [&](I z0, I z1) {
    std::vector<float> pad(static_cast<std::size_t>(axis == 0 ? n + 2 * rad : 0));
    for (I z = z0; z < z1; ++z)
      for (I y = out.lo[1]; y < out.hi[1]; ++y) row(y, z, pad.data());
  });
}

template <Reduce R>
void separable_impl(const BlockView& in, const Dims& dims, const Region& out, float* dst,
                    const std::array<std::vector<float>, 3>& k) {
  // x pass over the y/z extent the later passes read, then y over the z extent, then z onto
  // `out`. The input block may be larger (a brick reading a whole-volume buffer).
  Index3 halo;
  for (std::size_t a = 0; a < 3; ++a) halo[a] = static_cast<I>(k[a].size() / 2);
  Region r1 = grow(out, halo, dims);
  r1.lo[0] = out.lo[0];
  r1.hi[0] = out.hi[0];
  Scratch t1(static_cast<std::size_t>(r1.count()));
  line_pass<R>(in, dims, r1, t1.data(), 0, k[0]);
  Region r2 = r1;
  r2.lo[1] = out.lo[1];
  r2.hi[1] = out.hi[1];
  Scratch t2(static_cast<std::size_t>(r2.count()));
  line_pass<R>({t1.data(), r1}, dims, r2, t2.data(), 1, k[1]);
  line_pass<R>({t2.data(), r2}, dims, out, dst, 2, k[2]);
}

// Calls f(n, c, ym, yp, zm, zp, o) per output row: c points at the row's first voxel with
// c[-1] and c[n] valid (replicated), the other pointers at the 4 neighbouring rows.
template <class F>
void stencil6(const BlockView& in, const Dims& dims, const Region& out, float* dst, F f) {
  const Src s(in, dims);
  const I n = out.extent(0), x0 = out.lo[0];
  parallel_for(out.lo[2], out.hi[2], [&](I z0, I z1) {
    std::vector<float> pad(static_cast<std::size_t>(n + 2));
    for (I z = z0; z < z1; ++z)
      for (I y = out.lo[1]; y < out.hi[1]; ++y) {
        s.padded_row(x0, n, 1, y, z, pad.data());
        f(n, pad.data() + 1, s.at(x0, y - 1, z), s.at(x0, y + 1, z), s.at(x0, y, z - 1), s.at(x0, y, z + 1),
          dst_row(dst, out, y, z));
      }
  });
}

// A median-selection network: Batcher's odd-even merge sort on the next power of two, padded
// with -inf/+inf, pruned to the comparators that can reach the median's wire.
struct Network {
  std::vector<std::pair<std::uint16_t, std::uint16_t>> comparators;  // (min wire, max wire)
  int output = 0;
};

Network make_median_network(int count) {
  int n = 1;
  while (n < count) n <<= 1;
  const int pad = n - count, low_pads = pad / 2;
  // Wire w holds buffer phys[w]; buffers 0..count-1 are the inputs, the pads are constants.
  enum State { lo_const, hi_const, var };
  std::vector<State> state(static_cast<std::size_t>(n));
  std::vector<int> phys(static_cast<std::size_t>(n), -1);
  for (int w = 0; w < n; ++w) {
    if (w < low_pads) state[static_cast<std::size_t>(w)] = lo_const;
    else if (w >= low_pads + count) state[static_cast<std::size_t>(w)] = hi_const;
    else {
      state[static_cast<std::size_t>(w)] = var;
      phys[static_cast<std::size_t>(w)] = w - low_pads;
    }
  }
  std::vector<std::pair<int, int>> emitted;
  auto compare = [&](int a, int b) {  // a < b: min to a
    auto sa = static_cast<std::size_t>(a), sb = static_cast<std::size_t>(b);
    if (state[sa] == lo_const || state[sb] == hi_const) return;
    if (state[sa] == hi_const || state[sb] == lo_const) {
      std::swap(state[sa], state[sb]);
      std::swap(phys[sa], phys[sb]);
      return;
    }
    emitted.emplace_back(phys[sa], phys[sb]);
  };
  for (int p = 1; p < n; p <<= 1)
    for (int k = p; k >= 1; k >>= 1)
      for (int j = k % p; j + k < n; j += 2 * k)
        for (int i = 0; i < std::min(k, n - j - k); ++i)
          if ((i + j) / (2 * p) == (i + j + k) / (2 * p)) compare(i + j, i + j + k);
  Network net;
  net.output = phys[static_cast<std::size_t>(low_pads + (count - 1) / 2)];
  std::vector<bool> needed(static_cast<std::size_t>(count), false);
  needed[static_cast<std::size_t>(net.output)] = true;
  for (auto it = emitted.rbegin(); it != emitted.rend(); ++it) {
    auto a = static_cast<std::size_t>(it->first), b = static_cast<std::size_t>(it->second);
    if (!needed[a] && !needed[b]) continue;
    needed[a] = needed[b] = true;
    net.comparators.emplace_back(static_cast<std::uint16_t>(a), static_cast<std::uint16_t>(b));
  }
  std::reverse(net.comparators.begin(), net.comparators.end());
  return net;
}

// Runs the network on `chunk`-wide wires (wire w at wires + w * chunk).
constexpr I kMedianChunk = 64;  // x voxels per pass: a chunk's wires stay in L1/L2
IVIE_VECTOR_CLONES void apply_network(const Network& net, float* wires) {
  for (const auto& [a, b] : net.comparators) {
    float* wa = wires + a * kMedianChunk;
    float* wb = wires + b * kMedianChunk;
    for (I i = 0; i < kMedianChunk; ++i) {
      const float lo = std::min(wa[i], wb[i]), hi = std::max(wa[i], wb[i]);
      wa[i] = lo;
      wb[i] = hi;
    }
  }
}

const Network& median_network(int count) {
  static std::mutex mutex;
  static std::map<int, Network> networks;
  const std::lock_guard lock(mutex);
  auto it = networks.find(count);
  if (it == networks.end()) it = networks.emplace(count, make_median_network(count)).first;
  return it->second;
}

}  // namespace

void copy_region(const BlockView& in, const Region& out, float* dst) {
  assert(in.region.contains(out) && "filters::copy_region(): region outside the block");
  const Dims local{in.region.extent(0), in.region.extent(1), in.region.extent(2)};
  const Src s(in, local);
  for (I z = out.lo[2]; z < out.hi[2]; ++z)
    for (I y = out.lo[1]; y < out.hi[1]; ++y)
      std::memcpy(dst_row(dst, out, y, z), s.data + (z - in.region.lo[2]) * s.sxy + (y - in.region.lo[1]) * s.sx +
                                               (out.lo[0] - in.region.lo[0]),
                  static_cast<std::size_t>(out.extent(0)) * sizeof(float));
}

void separable(const BlockView& in, const Dims& dims, const Region& out, float* dst,
               const std::array<std::vector<float>, 3>& kernels, Reduce reduce) {
  switch (reduce) {
    case Reduce::sum: separable_impl<Reduce::sum>(in, dims, out, dst, kernels); break;
    case Reduce::max: separable_impl<Reduce::max>(in, dims, out, dst, kernels); break;
    case Reduce::min: separable_impl<Reduce::min>(in, dims, out, dst, kernels); break;
  }
}

void laplacian(const BlockView& in, const Dims& dims, const Region& out, float* dst, bool sharpen) {
  const float sign = sharpen ? -1.0f : 1.0f, keep = sharpen ? 1.0f : 0.0f;
  stencil6(in, dims, out, dst, [&](I n, const float* c, const float* ym, const float* yp, const float* zm, const float* zp, float* o) {
    for (I i = 0; i < n; ++i)
      o[i] = keep * c[i] + sign * (c[i - 1] + c[i + 1] + ym[i] + yp[i] + zm[i] + zp[i] - 6.0f * c[i]);
  });
}

void gradient(const BlockView& in, const Dims& dims, const Spacing& spacing, const Region& out, float* dst,
              double threshold) {
  const auto hx = static_cast<float>(0.5 / spacing[0]), hy = static_cast<float>(0.5 / spacing[1]),
             hz = static_cast<float>(0.5 / spacing[2]);
  const auto t = static_cast<float>(threshold);
  const bool keep = threshold >= 0;
  stencil6(in, dims, out, dst, [&](I n, const float* c, const float* ym, const float* yp, const float* zm, const float* zp, float* o) {
    for (I i = 0; i < n; ++i) {
      const float gx = (c[i + 1] - c[i - 1]) * hx, gy = (yp[i] - ym[i]) * hy, gz = (zp[i] - zm[i]) * hz;
      const float m = std::sqrt(gx * gx + gy * gy + gz * gz);
      o[i] = keep ? (m > t ? c[i] : 0.0f) : m;
    }
  });
}

void correlate(const BlockView& in, const Dims& dims, const Region& out, float* dst, std::span<const float> mask,
               int size) {
  const Src s(in, dims);
  const I n = out.extent(0), rad = size / 2, sz = size;
  parallel_for(out.lo[2], out.hi[2], [&](I z0, I z1) {
    std::vector<float> pad(static_cast<std::size_t>(n + 2 * rad));
    for (I z = z0; z < z1; ++z)
      for (I y = out.lo[1]; y < out.hi[1]; ++y) {
        float* o = dst_row(dst, out, y, z);
        std::fill(o, o + n, 0.0f);
        for (I dz = 0; dz < sz; ++dz)
          for (I dy = 0; dy < sz; ++dy) {
            s.padded_row(out.lo[0], n, rad, y + dy - rad, z + dz - rad, pad.data());
            for (I dx = 0; dx < sz; ++dx) {
              const float w = mask[static_cast<std::size_t>((dz * sz + dy) * sz + dx)];
              if (w == 0.0f) continue;
              const float* p = pad.data() + dx;
              for (I i = 0; i < n; ++i) o[i] += w * p[i];
            }
          }
      }
  });
}

void median(const BlockView& in, const Dims& dims, const Region& out, float* dst, int size) {
  const Src s(in, dims);
  const I n = out.extent(0), rad = size / 2, sz = size, count = sz * sz * sz;
  const Network& net = median_network(static_cast<int>(count));
  constexpr I chunk = kMedianChunk;
  parallel_for(out.lo[2], out.hi[2], [&](I z0, I z1) {
    std::vector<float> pad(static_cast<std::size_t>(sz * sz * (n + 2 * rad)));
    std::vector<float> wires(static_cast<std::size_t>(count * chunk));
    for (I z = z0; z < z1; ++z)
      for (I y = out.lo[1]; y < out.hi[1]; ++y) {
        for (I dz = 0; dz < sz; ++dz)
          for (I dy = 0; dy < sz; ++dy)
            s.padded_row(out.lo[0], n, rad, y + dy - rad, z + dz - rad, pad.data() + (dz * sz + dy) * (n + 2 * rad));
        float* o = dst_row(dst, out, y, z);
        for (I x0 = 0; x0 < n; x0 += chunk) {
          const I m = std::min(chunk, n - x0);
          for (I r = 0; r < sz * sz; ++r)
            for (I dx = 0; dx < sz; ++dx)
              std::memcpy(wires.data() + (r * sz + dx) * chunk, pad.data() + r * (n + 2 * rad) + x0 + dx,
                          static_cast<std::size_t>(m) * sizeof(float));
          apply_network(net, wires.data());
          std::memcpy(o + x0, wires.data() + net.output * chunk, static_cast<std::size_t>(m) * sizeof(float));
        }
      }
  });
}

void diffusion(const BlockView& in, const Dims& dims, const Region& out, float* dst, double kappa, int iterations,
               double step) {
  (void)dims;  // the block's own faces act as the borders: exact at the volume's faces, and
               // errors from interior faces travel one voxel per iteration, outside `out`.
  const Region& r = in.region;
  const Dims local{r.extent(0), r.extent(1), r.extent(2)};
  const Region lr = whole_region(local);
  const auto count = static_cast<std::size_t>(r.count());
  Scratch sa(count), sb(count);
  float* a = sa.data();
  float* b = sb.data();
  std::copy(in.data, in.data + count, a);
  const auto inv_k2 = static_cast<float>(1.0 / (kappa * kappa));
  const auto st = static_cast<float>(step);
  auto flux = [inv_k2](float d) { return d * std::exp(-d * d * inv_k2); };
  // c is odd, so the flux a voxel receives from a neighbour is the one that neighbour loses:
  // each face's flux is computed once (3 exponentials per voxel, not 6). Faces of the block
  // carry no flux (replicate border: difference 0).
  const I nx = local[0], ny = local[1], nz = local[2], slice = nx * ny;
  Scratch sz(count);
  float* fz = sz.data();  // fz[v]: flux from the voxel above v (z + 1) into v
  const std::vector<float> zeros(static_cast<std::size_t>(nx), 0.0f);
  for (int it = 0; it < iterations; ++it) {
    parallel_for(0, nz, [&](I z0, I z1) {
      for (I z = z0; z < z1; ++z) {
        float* f = fz + z * slice;
        const float* g = a + z * slice;
        if (z == nz - 1) std::fill(f, f + slice, 0.0f);
        else
          for (I i = 0; i < slice; ++i) f[i] = flux(g[i + slice] - g[i]);
      }
    });
    parallel_for(0, nz, [&](I z0, I z1) {
      std::vector<float> fx(static_cast<std::size_t>(nx + 1), 0.0f), fy(static_cast<std::size_t>(nx)),
          fy_prev(static_cast<std::size_t>(nx));
      for (I z = z0; z < z1; ++z) {
        std::fill(fy_prev.begin(), fy_prev.end(), 0.0f);
        for (I y = 0; y < ny; ++y) {
          const float* c = a + z * slice + y * nx;
          float* o = b + z * slice + y * nx;
          for (I i = 0; i + 1 < nx; ++i) fx[static_cast<std::size_t>(i + 1)] = flux(c[i + 1] - c[i]);
          if (y + 1 < ny)
            for (I i = 0; i < nx; ++i) fy[static_cast<std::size_t>(i)] = flux(c[i + nx] - c[i]);
          else
            std::fill(fy.begin(), fy.end(), 0.0f);
          const float* up = fz + z * slice + y * nx;
          const float* down = z > 0 ? up - slice : zeros.data();
          for (I i = 0; i < nx; ++i) {
            const auto u = static_cast<std::size_t>(i);
            const float right = i + 1 < nx ? fx[u + 1] : 0.0f;
            o[i] = c[i] + st * (right - fx[u] + fy[u] - fy_prev[u] + up[i] - down[i]);
          }
          std::swap(fy, fy_prev);
        }
      }
    });
    std::swap(a, b);
  }
  Region shifted = out;
  for (int k = 0; k < 3; ++k) {
    shifted.lo[static_cast<std::size_t>(k)] -= r.lo[static_cast<std::size_t>(k)];
    shifted.hi[static_cast<std::size_t>(k)] -= r.lo[static_cast<std::size_t>(k)];
  }
  copy_region({a, lr}, shifted, dst);
}

}  // namespace ivie::filters::detail
