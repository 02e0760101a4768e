// The demo volume: a cell drawn with analytic shapes and a seeded hash, then "imaged" with shot
// noise, a camera offset and photobleaching. Depends on: demo.h, GLM.
#include "renderer/volume/demo.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <glm/glm.hpp>
#include <numbers>
#include <vector>

namespace ivie {
namespace {

// splitmix64's finaliser: a well-mixed 64-bit hash, so every voxel's noise depends only on the
// seed and its index (deterministic on every platform, no ordering between voxels).
std::uint64_t mix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// A standard-normal-like number from one hash: the sum of its four 16-bit parts (Irwin-Hall with
// n = 4, rescaled to unit variance). Its tails stop at ±3.5, which is fine for image noise.
double normalish(std::uint64_t h) {
  const auto sum = (h & 0xFFFF) + ((h >> 16) & 0xFFFF) + ((h >> 32) & 0xFFFF) + (h >> 48);
  constexpr double scale = 1.7320508075688772 / 65535.0;  // sqrt(3) per unit of the 16-bit sum
  return (static_cast<double>(sum) - 2.0 * 65535.0) * scale;
}

// A small sequential generator for the shapes (filament paths, nucleoli).
class Rng {
 public:
  explicit Rng(std::uint64_t seed) : state_(seed) {}
  double uniform() { return static_cast<double>(mix(state_++) >> 11) * 0x1.0p-53; }
  double normal() { return normalish(mix(state_++)); }

 private:
  std::uint64_t state_;
};

// Smooth 3-D value noise in [0, 1] with lattice spacing 1.
double value_noise(const glm::dvec3& p, std::uint64_t seed) {
  const glm::dvec3 f = glm::floor(p);
  const glm::dvec3 t = p - f;
  const glm::dvec3 s = t * t * (3.0 - 2.0 * t);
  auto lattice = [&](int dx, int dy, int dz) {
    const auto x = static_cast<std::uint64_t>(static_cast<std::int64_t>(f.x) + dx);
    const auto y = static_cast<std::uint64_t>(static_cast<std::int64_t>(f.y) + dy);
    const auto z = static_cast<std::uint64_t>(static_cast<std::int64_t>(f.z) + dz);
    return static_cast<double>(mix(seed ^ mix(x ^ mix(y ^ mix(z)))) >> 11) * 0x1.0p-53;
  };
  double v = 0;
  for (int c = 0; c < 8; ++c) {
    const int dx = c & 1, dy = (c >> 1) & 1, dz = c >> 2;
    v += lattice(dx, dy, dz) * (dx ? s.x : 1 - s.x) * (dy ? s.y : 1 - s.y) * (dz ? s.z : 1 - s.z);
  }
  return v;
}

// An ellipsoid turned by an angle about z; norm() is 1 on its surface.
struct Ellipsoid {
  Ellipsoid(glm::dvec3 c, glm::dvec3 r, double angle)
      : center(c), radii(r), cos_a(std::cos(angle)), sin_a(std::sin(angle)) {}
  glm::dvec3 center;
  glm::dvec3 radii;
  double cos_a, sin_a;
  // The squared norm's x-y part: voxel loops compute it once per column.
  double planar2(double x, double y) const {
    const double dx = x - center.x, dy = y - center.y;
    const double qx = (cos_a * dx + sin_a * dy) / radii.x,
                 qy = (-sin_a * dx + cos_a * dy) / radii.y;
    return qx * qx + qy * qy;
  }
  double norm_from(double planar2, double z) const {
    const double qz = (z - center.z) / radii.z;
    return std::sqrt(planar2 + qz * qz);
  }
  double norm(const glm::dvec3& p) const { return norm_from(planar2(p.x, p.y), p.z); }
};

// 1 inside, 0 outside, a smooth ramp of relative width `w` at norm 1.
double inside(double norm, double w) {
  const double t = std::clamp((1.0 - norm) / w, 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

struct Cell {
  Ellipsoid body, nucleus;
  std::vector<Ellipsoid> nucleoli;
  glm::dvec3 centrosome;
  std::complex<double> lobes[2];  // phases of the rim's 3- and 5-fold waves
  // The cell's outline is an ellipsoid with a wavy rim, so it does not look like a test shape.
  double body_planar2(double x, double y) const {
    const double dx = x - body.center.x, dy = y - body.center.y;
    const double r = std::hypot(dx, dy);
    const std::complex<double> e = r > 0 ? std::complex<double>(dx, dy) / r : 1.0;
    const std::complex<double> e2 = e * e, e3 = e2 * e, e5 = e3 * e2;
    const double wave = 1.0 + 0.07 * (e3 * lobes[0]).imag() + 0.05 * (e5 * lobes[1]).imag();
    return body.planar2(body.center.x + dx / wave, body.center.y + dy / wave);
  }
  double body_norm(const glm::dvec3& p) const {
    return body.norm_from(body_planar2(p.x, p.y), p.z);
  }
};

Cell make_cell(const glm::dvec3& extent, Rng& rng) {
  const glm::dvec3 mid = 0.5 * extent;
  const Ellipsoid nucleus(mid + extent * glm::dvec3(0.07, -0.04, 0.0),
                          extent * glm::dvec3(0.16, 0.13, 0.14), 0.5);
  Cell cell{Ellipsoid(mid, extent * glm::dvec3(0.44, 0.36, 0.3), 0.25),
            nucleus,
            {},
            // Beside the nucleus, on the side of the cell's larger cytoplasm.
            nucleus.center + glm::dvec3(-1.35 * nucleus.radii.x, 0.2, 0),
            {}};
  for (int i = 0; i < 2; ++i) {
    const glm::dvec3 offset{rng.normal() * 0.3, rng.normal() * 0.3, rng.normal() * 0.2};
    cell.nucleoli.emplace_back(nucleus.center + offset * nucleus.radii,
                               glm::dvec3(0.22, 0.2, 0.25) * nucleus.radii.x, 0.0);
  }
  for (auto& l : cell.lobes) l = std::polar(1.0, rng.uniform() * 2 * std::numbers::pi);
  return cell;
}

// Adds a point source blurred by the microscope's point-spread function: a Gaussian, longer
// along z. It is separable, so a splat costs three short rows of exponentials, not a cube.
class PsfSplat {
 public:
  PsfSplat(Dims dims, glm::dvec3 spacing, glm::dvec3 sigma)
      : dims_(dims), sp_(spacing), sigma_(sigma) {}
  void add(const glm::dvec3& p, double weight, std::vector<float>& out) {
    std::array<std::int64_t, 3> lo{}, hi{};
    for (int a = 0; a < 3; ++a) {
      const double reach = 3 * sigma_[a];
      lo[a] =
          std::max<std::int64_t>(0, static_cast<std::int64_t>(std::ceil((p[a] - reach) / sp_[a])));
      hi[a] = std::min<std::int64_t>(
          dims_[a] - 1, static_cast<std::int64_t>(std::floor((p[a] + reach) / sp_[a])));
      if (hi[a] < lo[a]) return;
      g_[a].clear();
      for (auto i = lo[a]; i <= hi[a]; ++i) {
        const double d = static_cast<double>(i) * sp_[a] - p[a];
        g_[a].push_back(std::exp(-d * d / (2 * sigma_[a] * sigma_[a])));
      }
    }
    for (auto k = lo[2]; k <= hi[2]; ++k)
      for (auto j = lo[1]; j <= hi[1]; ++j) {
        const double wjk = weight * g_[2][static_cast<std::size_t>(k - lo[2])] *
                           g_[1][static_cast<std::size_t>(j - lo[1])];
        float* row = out.data() + (k * dims_[1] + j) * dims_[0];
        for (auto i = lo[0]; i <= hi[0]; ++i)
          row[i] += static_cast<float>(wjk * g_[0][static_cast<std::size_t>(i - lo[0])]);
      }
  }

 private:
  Dims dims_;
  glm::dvec3 sp_, sigma_;
  std::array<std::vector<double>, 3> g_;
};

// Expected photons of the microtubule channel: filaments grow from the centrosome with a
// persistent random curvature, slide around the nucleus and end at the cell's rim.
void draw_microtubules(const Cell& cell, const DemoOptions& o, Rng& rng, std::vector<float>& out) {
  constexpr int filaments = 64;
  constexpr double step = 0.1;               // µm along the filament
  constexpr double peak = 90.0;              // photons on a filament's axis
  const glm::dvec3 sigma{0.18, 0.18, 0.45};  // µm: a high-NA objective's PSF
  PsfSplat psf(o.dims, glm::dvec3(o.spacing[0], o.spacing[1], o.spacing[2]), sigma);
  // Integrating the PSF along the line gives sqrt(2π)·σ per unit weight: divide it out so the
  // axis brightness is `peak` whatever the step.
  const double weight = peak * step / (std::sqrt(2 * std::numbers::pi) * sigma.x);
  for (int f = 0; f < filaments; ++f) {
    const double theta0 = 2 * std::numbers::pi * (f + rng.uniform()) / filaments;
    glm::dvec3 dir =
        glm::normalize(glm::dvec3(std::cos(theta0), std::sin(theta0), 0.25 * rng.normal()));
    glm::dvec3 p = cell.centrosome + 0.3 * dir;
    const double curvature = 0.004 * rng.normal();  // rad per step: radii of 25 µm and more
    for (int s = 0; s < 600 && cell.body_norm(p) < 0.96; ++s) {
      const double turn = curvature + 0.006 * rng.normal();
      const double c = std::cos(turn), sn = std::sin(turn);
      dir = glm::normalize(glm::dvec3(c * dir.x - sn * dir.y, sn * dir.x + c * dir.y,
                                      0.97 * dir.z + 0.01 * rng.normal()));
      // Arch over or under the nucleus instead of crossing it, as microtubules do.
      glm::dvec3 away = glm::normalize((p - cell.nucleus.center) / cell.nucleus.radii);
      away.z += p.z >= cell.nucleus.center.z ? 0.8 : -0.8;
      if (cell.nucleus.norm(p + step * dir) < 1.12 && glm::dot(dir, away) < 0.3)
        dir = glm::normalize(dir + 0.15 * away);
      p += step * dir;
      psf.add(p, weight, out);
    }
  }
}

// The camera: shot noise (Gaussian with variance = mean, fine above a few photons) on the
// bleached signal plus autofluorescence, an offset and read noise; 10 grey levels per photon.
std::uint16_t expose(double photons, double bleach, std::uint64_t h, bool noise) {
  constexpr double gain = 10.0, offset = 100.0, read_noise = 1.5, autofluorescence = 1.0;
  const double lambda = (photons + autofluorescence) * bleach;
  const double counts = noise ? std::max(0.0, lambda + std::sqrt(lambda) * normalish(h) +
                                                  read_noise * normalish(mix(h)))
                              : lambda;
  return static_cast<std::uint16_t>(std::min(65535.0, offset + gain * counts + 0.5));
}

}  // namespace

Volume make_demo_volume(const DemoOptions& o) {
  const auto [nx, ny, nz] = o.dims;
  const glm::dvec3 sp{o.spacing[0], o.spacing[1], o.spacing[2]};
  const glm::dvec3 extent = glm::dvec3(nx - 1, ny - 1, nz - 1) * sp;
  Rng rng(mix(o.seed));
  const Cell cell = make_cell(extent, rng);

  // Filaments first: they are sums of splats, the only part that needs a float buffer.
  std::vector<float> filaments(static_cast<std::size_t>(nx * ny * nz));
  draw_microtubules(cell, o, rng, filaments);

  // The x-y parts of the cell's and the nucleus's norms, once per column.
  std::vector<double> body_xy(static_cast<std::size_t>(nx * ny)), nucleus_xy(body_xy.size());
  for (std::int64_t j = 0; j < ny; ++j)
    for (std::int64_t i = 0; i < nx; ++i) {
      const double x = static_cast<double>(i) * sp.x, y = static_cast<double>(j) * sp.y;
      body_xy[static_cast<std::size_t>(j * nx + i)] = cell.body_planar2(x, y);
      nucleus_xy[static_cast<std::size_t>(j * nx + i)] = cell.nucleus.planar2(x, y);
    }

  Field dna = make_field(o.dims, o.spacing, SampleType::uint16);
  Field tubulin = make_field(o.dims, o.spacing, SampleType::uint16);
  auto dna_out = dna.samples_mut<std::uint16_t>();
  auto tubulin_out = tubulin.samples_mut<std::uint16_t>();
  const std::uint64_t salt[2] = {mix(o.seed ^ 0xD7A), mix(o.seed ^ 0x7B5)};
  const double chromatin_scale = 1.0 / 0.7;  // µm⁻¹: chromatin domains about 0.7 µm across
  for (std::int64_t k = 0; k < nz; ++k) {
    const double bleach = std::exp(-static_cast<double>(k) * sp.z / o.bleach_length);
    for (std::int64_t j = 0; j < ny; ++j)
      for (std::int64_t i = 0; i < nx; ++i) {
        const auto column = static_cast<std::size_t>(j * nx + i);
        const auto idx = static_cast<std::size_t>(k * nx * ny) + column;
        const glm::dvec3 p = glm::dvec3(i, j, k) * sp;
        // Expected photons before bleaching.
        double dna_photons = 0, tubulin_photons = filaments[idx];
        const double body =
            body_xy[column] < 1 ? inside(cell.body.norm_from(body_xy[column], p.z), 0.05) : 0.0;
        if (body > 0) {
          const double rn = cell.nucleus.norm_from(nucleus_xy[column], p.z);
          const double nuc = inside(rn, 0.06);
          double chromatin = 0;
          if (nuc > 0) {
            const glm::dvec3 q = p * chromatin_scale;
            const double texture = 0.6 * value_noise(q, o.seed) +
                                   0.3 * value_noise(2.0 * q, o.seed + 1) +
                                   0.1 * value_noise(4.0 * q, o.seed + 2);
            // Heterochromatin lines the envelope; nucleoli are dark holes.
            double c =
                0.25 + 1.2 * texture * texture + 0.5 * std::exp(-std::pow((1 - rn) / 0.1, 2));
            for (const auto& nl : cell.nucleoli) c *= 1 - 0.75 * inside(nl.norm(p), 0.3);
            chromatin = nuc * c;
          }
          dna_photons = 4.0 * body + 160.0 * chromatin;
          tubulin_photons += 6.0 * body * (1 - 0.7 * nuc);
        }
        dna_out[idx] = expose(dna_photons, bleach, mix(salt[0] ^ idx), o.noise);
        tubulin_out[idx] = expose(tubulin_photons, bleach, mix(salt[1] ^ idx), o.noise);
      }
  }
  Volume v;
  v.name = "demo";
  v.unit = "µm";
  for (Field* f : {&dna, &tubulin}) {
    finish_field(*f);
    v.channels.push_back(std::make_shared<const Field>(std::move(*f)));
  }
  return v;
}

}  // namespace ivie
