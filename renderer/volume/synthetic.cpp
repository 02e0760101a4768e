// Analytic and synthetic volumes. Depends on: synthetic.h, GLM.
#include "renderer/volume/synthetic.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <random>
#include <thread>
#include <vector>

namespace ivie {

namespace {

template <class T>
void fill(Field& f, const std::function<double(const glm::dvec3&)>& fn) {
  auto out = f.samples_mut<T>();
  // Not a structured binding: clang 14 (the fuzz and ASan build) cannot capture one in a lambda.
  const std::int64_t nx = f.dims[0], ny = f.dims[1], nz = f.dims[2];
  // Slabs of z in parallel: large synthetic volumes are made per test and per benchmark run.
  auto work = [&](std::int64_t k0, std::int64_t k1) {
    for (std::int64_t k = k0; k < k1; ++k)
      for (std::int64_t j = 0; j < ny; ++j)
        for (std::int64_t i = 0; i < nx; ++i) {
          const glm::dvec3 x(static_cast<double>(i) * f.spacing[0],
                             static_cast<double>(j) * f.spacing[1],
                             static_cast<double>(k) * f.spacing[2]);
          double v = fn(x);
          if constexpr (std::is_integral_v<T>)
            v = std::clamp(std::round(v), 0.0, static_cast<double>(std::numeric_limits<T>::max()));
          out[static_cast<std::size_t>((k * ny + j) * nx + i)] = static_cast<T>(v);
        }
  };
  const std::int64_t threads = std::max(1u, std::thread::hardware_concurrency());
  std::vector<std::jthread> pool;
  for (std::int64_t t = 0; t < threads; ++t)
    pool.emplace_back(work, nz * t / threads, nz * (t + 1) / threads);
}

}  // namespace

std::shared_ptr<const Field> sampled_field(Dims dims, Spacing spacing, SampleType type,
                                           const std::function<double(const glm::dvec3&)>& fn) {
  Field f = make_field(dims, spacing, type);
  switch (type) {
    case SampleType::uint8:
      fill<std::uint8_t>(f, fn);
      break;
    case SampleType::uint16:
      fill<std::uint16_t>(f, fn);
      break;
    case SampleType::float32:
      fill<float>(f, fn);
      break;
  }
  finish_field(f);
  return std::make_shared<const Field>(std::move(f));
}

std::shared_ptr<const Field> gaussian_blob(Dims dims, Spacing spacing, SampleType type,
                                           double sigma, double peak) {
  Field probe;
  probe.dims = dims;
  probe.spacing = spacing;
  const glm::dvec3 c = probe.box().center();
  return sampled_field(dims, spacing, type, [&](const glm::dvec3& x) {
    const glm::dvec3 d = x - c;
    return peak * std::exp(-glm::dot(d, d) / (2 * sigma * sigma));
  });
}

std::shared_ptr<const Field> synthetic_fluorescence(Dims dims, Spacing spacing, double peak,
                                                    std::uint32_t seed) {
  Field probe;
  probe.dims = dims;
  probe.spacing = spacing;
  const Box box = probe.box();
  const glm::dvec3 c = box.center(), half = 0.5 * (box.hi - box.lo);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  // Filaments: helices around the cell centre with random phase, pitch and radius.
  struct Filament {
    double phase, pitch, radius;
  };
  std::vector<Filament> filaments;
  for (int i = 0; i < 6; ++i)
    filaments.push_back({std::numbers::pi * u(rng), 2.0 + u(rng), 0.55 + 0.2 * u(rng)});
  const glm::dvec3 nucleus = c + 0.15 * half * glm::dvec3(u(rng), u(rng), 0.0);

  return sampled_field(dims, spacing, SampleType::uint16, [&](const glm::dvec3& x) {
    const glm::dvec3 q = (x - c) / half;  // [-1, 1]^3 over the box
    const double r_cell = glm::length(q * glm::dvec3(1.0, 1.2, 1.6));
    double v = r_cell < 0.9 ? 0.12 : 0.0;  // cytoplasm
    const glm::dvec3 qn = (x - nucleus) / half;
    const double r_nuc = glm::length(qn * glm::dvec3(2.6, 2.8, 3.2));
    if (r_nuc < 1.0) v += 0.45 * (1.0 - 0.5 * r_nuc * r_nuc);
    for (const Filament& f : filaments) {
      const double a = f.phase + f.pitch * q.z * std::numbers::pi;
      const glm::dvec2 axis = f.radius * glm::dvec2(std::cos(a), std::sin(a));
      const double d = glm::length(glm::dvec2(q.x, q.y) - axis);
      v += 0.8 * std::exp(-d * d / (2 * 0.03 * 0.03));
    }
    // Photobleaching: fades with depth.
    v *= std::exp(-0.6 * (q.z + 1.0));
    // Deterministic per-voxel noise (a hash, so the fill can run in parallel), shot-noise-like.
    std::uint32_t h = seed * 0x9E3779B1u;
    for (int a = 0; a < 3; ++a) {
      h ^= static_cast<std::uint32_t>(std::lround(x[a] / spacing[static_cast<std::size_t>(a)])) +
           0x7F4A7C15u + (h << 6) + (h >> 2);
      h *= 0x85EBCA6Bu;
    }
    const double noise = (static_cast<double>(h >> 8) / 16777216.0 - 0.5) * 0.04;
    return std::max(0.0, (v + noise) * peak + 0.02 * peak);
  });
}

std::shared_ptr<const Field> binary_skeleton(Dims dims) {
  Field f = make_field(dims, {1, 1, 1}, SampleType::uint8);
  auto s = f.samples_mut<std::uint8_t>();
  auto set = [&](glm::dvec3 q) {
    const auto i = static_cast<std::int64_t>(std::lround(q.x)),
               j = static_cast<std::int64_t>(std::lround(q.y)),
               k = static_cast<std::int64_t>(std::lround(q.z));
    if (i < 0 || j < 0 || k < 0 || i >= dims[0] || j >= dims[1] || k >= dims[2]) return;
    s[static_cast<std::size_t>((k * dims[1] + j) * dims[0] + i)] = 255;
  };
  const glm::dvec3 n(static_cast<double>(dims[0]), static_cast<double>(dims[1]),
                     static_cast<double>(dims[2]));
  const glm::dvec3 lines[][2] = {{{0.1, 0.2, 0.5}, {0.9, 0.8, 0.5}},
                                 {{0.5, 0.1, 0.2}, {0.5, 0.9, 0.8}},
                                 {{0.2, 0.5, 0.1}, {0.8, 0.5, 0.9}},
                                 {{0.1, 0.9, 0.1}, {0.9, 0.1, 0.9}},
                                 {{0.3, 0.3, 0.2}, {0.3, 0.3, 0.8}}};
  for (const auto& l : lines)
    for (int t = 0; t <= 400; ++t) set(glm::mix(l[0], l[1], t / 400.0) * (n - 1.0));
  for (std::int64_t k = 0; k < dims[2]; ++k)
    for (std::int64_t j = 0; j < dims[1]; ++j)
      for (std::int64_t i = 0; i < dims[0]; ++i) {
        const glm::dvec3 q =
            glm::dvec3(static_cast<double>(i), static_cast<double>(j), static_cast<double>(k)) /
            (n - 1.0);
        if (glm::length(q - glm::dvec3(0.7, 0.3, 0.6)) < 0.12) set(q * (n - 1.0));
      }
  finish_field(f);
  return std::make_shared<const Field>(std::move(f));
}

}  // namespace ivie
