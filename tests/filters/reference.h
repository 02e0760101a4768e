// Test helpers: random and analytic fields, and brute-force reference operators (direct m^3
// loops in double precision with replicate borders), independent of the library's kernels.
// Depends on: renderer/volume, GoogleTest-free standard C++.
#pragma once
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <random>
#include <vector>

#include "renderer/volume/volume.h"

namespace ivie::test {

using I = std::int64_t;

// A double-precision copy of a field with clamped (replicate) addressing.
struct Ref {
  Dims d{0, 0, 0};
  Spacing s{1, 1, 1};
  std::vector<double> v;
  explicit Ref(const Field& f) : d(f.dims), s(f.spacing), v(static_cast<std::size_t>(f.voxel_count())) {
    for (I k = 0; k < d[2]; ++k)
      for (I j = 0; j < d[1]; ++j)
        for (I i = 0; i < d[0]; ++i) v[idx(i, j, k)] = f.at(i, j, k);
  }
  Ref(Dims dims, Spacing sp) : d(dims), s(sp), v(static_cast<std::size_t>(dims[0] * dims[1] * dims[2]), 0.0) {}
  std::size_t idx(I i, I j, I k) const { return static_cast<std::size_t>((k * d[1] + j) * d[0] + i); }
  double at(I i, I j, I k) const {
    return v[idx(std::clamp<I>(i, 0, d[0] - 1), std::clamp<I>(j, 0, d[1] - 1), std::clamp<I>(k, 0, d[2] - 1))];
  }
  double& operator()(I i, I j, I k) { return v[idx(i, j, k)]; }
  // out(i,j,k) = f(*this, i, j, k) for every voxel.
  Ref map(const std::function<double(const Ref&, I, I, I)>& f) const {
    Ref out(d, s);
    for (I k = 0; k < d[2]; ++k)
      for (I j = 0; j < d[1]; ++j)
        for (I i = 0; i < d[0]; ++i) out(i, j, k) = f(*this, i, j, k);
    return out;
  }
};

// Samples of a window of half-width r (x fastest), replicate borders.
inline std::vector<double> window(const Ref& g, I i, I j, I k, I r) {
  std::vector<double> w;
  for (I c = -r; c <= r; ++c)
    for (I b = -r; b <= r; ++b)
      for (I a = -r; a <= r; ++a) w.push_back(g.at(i + a, j + b, k + c));
  return w;
}

// A field of the given type with uniform random samples in [lo, hi] (integers for int types).
inline Field random_field(Dims dims, Spacing spacing, SampleType type, double lo, double hi, unsigned seed) {
  Field f = make_field(dims, spacing, type);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(lo, hi);
  const auto n = static_cast<std::size_t>(f.voxel_count());
  for (std::size_t i = 0; i < n; ++i) {
    const double x = u(rng);
    switch (type) {
      case SampleType::uint8: f.samples_mut<std::uint8_t>()[i] = static_cast<std::uint8_t>(std::lround(x)); break;
      case SampleType::uint16: f.samples_mut<std::uint16_t>()[i] = static_cast<std::uint16_t>(std::lround(x)); break;
      case SampleType::float32: f.samples_mut<float>()[i] = static_cast<float>(x); break;
    }
  }
  finish_field(f);
  return f;
}

// A float field from a function of the voxel index.
inline Field function_field(Dims dims, Spacing spacing, const std::function<double(I, I, I)>& fn) {
  Field f = make_field(dims, spacing, SampleType::float32);
  auto s = f.samples_mut<float>();
  for (I k = 0; k < dims[2]; ++k)
    for (I j = 0; j < dims[1]; ++j)
      for (I i = 0; i < dims[0]; ++i) s[static_cast<std::size_t>((k * dims[1] + j) * dims[0] + i)] = static_cast<float>(fn(i, j, k));
  finish_field(f);
  return f;
}

// Largest |a - b| over all voxels.
inline double max_abs_diff(const Field& a, const Ref& b) {
  double m = 0;
  for (I k = 0; k < b.d[2]; ++k)
    for (I j = 0; j < b.d[1]; ++j)
      for (I i = 0; i < b.d[0]; ++i) m = std::max(m, std::abs(a.at(i, j, k) - b.at(i, j, k)));
  return m;
}

// The test's own sampled Gaussian weights for offsets -r..r, r = ceil(4 sigma), normalised.
inline std::vector<double> ref_gaussian(double sigma) {
  const auto r = static_cast<I>(std::ceil(4 * sigma));
  std::vector<double> w;
  double sum = 0;
  for (I x = -r; x <= r; ++x) {
    w.push_back(sigma > 0 ? std::exp(-double(x * x) / (2 * sigma * sigma)) : 1.0);
    sum += w.back();
  }
  for (double& x : w) x /= sum;
  return w;
}

}  // namespace ivie::test
