// Field and volume basics. Depends on: renderer/core.
#include "renderer/volume/volume.h"

#include <algorithm>
#include <atomic>
#include <cassert>
#include <cmath>
#include <limits>
#include <string>

namespace ivie {

std::size_t sample_size(SampleType t) {
  switch (t) {
    case SampleType::uint8: return 1;
    case SampleType::uint16: return 2;
    case SampleType::float32: return 4;
  }
  return 0;
}

const char* to_string(SampleType t) {
  switch (t) {
    case SampleType::uint8: return "uint8";
    case SampleType::uint16: return "uint16";
    case SampleType::float32: return "float32";
  }
  return "?";
}

std::uint64_t next_field_id() {
  static std::atomic<std::uint64_t> counter{1};
  return counter.fetch_add(1);
}

double Field::at(std::int64_t i, std::int64_t j, std::int64_t k) const {
  assert(i >= 0 && j >= 0 && k >= 0 && i < dims[0] && j < dims[1] && k < dims[2] &&
         "Field::at(): index out of range");
  const auto idx = static_cast<std::size_t>((k * dims[1] + j) * dims[0] + i);
  switch (type) {
    case SampleType::uint8: return samples<std::uint8_t>()[idx];
    case SampleType::uint16: return samples<std::uint16_t>()[idx];
    case SampleType::float32: return samples<float>()[idx];
  }
  return 0.0;
}

Box Field::box() const {
  Box b;
  for (int a = 0; a < 3; ++a) b.hi[a] = static_cast<double>(dims[a] - 1) * spacing[a];
  return b;
}

double Field::unit() const { return std::min({spacing[0], spacing[1], spacing[2]}); }

Box render_box(const Field& field) {
  Box b = field.box();
  const double unit = field.unit();
  for (int a = 0; a < 3; ++a) {
    if (field.dims[a] != 1) continue;
    b.lo[a] -= 0.5 * unit;
    b.hi[a] += 0.5 * unit;
  }
  return b;
}

Field make_field(Dims dims, Spacing spacing, SampleType type) {
  Field f;
  f.dims = dims;
  f.spacing = spacing;
  f.type = type;
  f.bytes.assign(static_cast<std::size_t>(f.voxel_count()) * sample_size(type), std::byte{0});
  f.id = next_field_id();
  return f;
}

namespace {
template <class T>
std::array<double, 2> minmax_of(std::span<const T> s) {
  if (s.empty()) return {0, 0};
  auto [lo, hi] = std::minmax_element(s.begin(), s.end());
  return {static_cast<double>(*lo), static_cast<double>(*hi)};
}

// Float samples: the range of the finite ones (NaN compares false and would make min/max
// depend on where it lies; +-Inf would make every range-based table useless) and the counts of
// the others.
std::array<double, 2> finite_minmax(std::span<const float> s, Field::NonFinite& counts) {
  counts = {};
  float lo = HUGE_VALF, hi = -HUGE_VALF;
  for (const float v : s) {
    if (std::isfinite(v)) {
      lo = std::min(lo, v);
      hi = std::max(hi, v);
    } else if (std::isnan(v)) {
      ++counts.nan;
    } else {
      ++(v > 0 ? counts.pos_inf : counts.neg_inf);
    }
  }
  if (lo > hi) return {0, 0};  // nothing finite
  return {lo, hi};
}
}  // namespace

void finish_field(Field& f) {
  f.nonfinite = {};
  switch (f.type) {
    case SampleType::uint8: f.range = minmax_of(f.samples<std::uint8_t>()); break;
    case SampleType::uint16: f.range = minmax_of(f.samples<std::uint16_t>()); break;
    case SampleType::float32: f.range = finite_minmax(f.samples<float>(), f.nonfinite); break;
  }
  f.id = next_field_id();
}

std::string to_string(const LevelRegion& r) {
  std::string out = std::to_string(r.level);
  for (const Dims& corner : {r.lo, r.hi})
    for (const std::int64_t v : corner) out += " " + std::to_string(v);
  return out;
}

std::optional<LevelRegion> region_for_view(const std::vector<LevelInfo>& levels, int resident,
                                           const Box& visible, double footprint, int halo,
                                           std::int64_t max_voxels) {
  const int n = static_cast<int>(levels.size());
  if (resident <= 0 || resident >= n) return std::nullopt;
  const auto region = [&](int level) {
    const LevelInfo& l = levels[static_cast<std::size_t>(level)];
    LevelRegion r{level, {}, {}};
    for (std::size_t a = 0; a < 3; ++a) {
      const double s = l.spacing[a] > 0 ? l.spacing[a] : 1.0;
      const auto lo = static_cast<std::int64_t>(std::floor(visible.lo[static_cast<int>(a)] / s));
      const auto hi = static_cast<std::int64_t>(std::ceil(visible.hi[static_cast<int>(a)] / s));
      r.lo[a] = std::clamp<std::int64_t>(lo - halo, 0, l.dims[a] - 1);
      r.hi[a] = std::clamp<std::int64_t>(hi + 1 + halo, r.lo[a] + 1, l.dims[a]);
    }
    return r;
  };
  const auto unit = [&](int level) {
    const Spacing& s = levels[static_cast<std::size_t>(level)].spacing;
    return std::min({s[0], s[1], s[2]});
  };
  if (unit(resident) <= footprint) return std::nullopt;  // the resident level is fine enough
  int level = 0;
  for (int l = resident - 1; l >= 0; --l)
    if (unit(l) <= footprint) {
      level = l;
      break;
    }
  for (; level < resident; ++level)
    if (const LevelRegion r = region(level); r.voxels() <= max_voxels) return r;
  return std::nullopt;
}

}  // namespace ivie
