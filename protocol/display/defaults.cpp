// Default channel colours and automatic contrast. Depends on: renderer/volume, nlohmann-json.
#include "protocol/display/defaults.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <mutex>

namespace ivie::display {

namespace {

// Nearest-rank percentile p of counts over values 0..counts.size()-1.
double rank_in(const std::vector<std::uint64_t>& counts, std::uint64_t total, double p) {
  const auto rank = static_cast<std::uint64_t>(std::ceil(p / 100.0 * static_cast<double>(total)));
  std::uint64_t seen = 0;
  for (std::size_t v = 0; v < counts.size(); ++v) {
    seen += counts[v];
    if (seen >= std::max<std::uint64_t>(rank, 1)) return static_cast<double>(v);
  }
  return static_cast<double>(counts.size() - 1);
}

template <class T>
std::array<double, 2> integer_percentiles(std::span<const T> samples, double lo, double hi) {
  std::vector<std::uint64_t> counts(std::size_t{1} << (8 * sizeof(T)), 0);
  for (const T v : samples) ++counts[v];
  return {rank_in(counts, samples.size(), lo), rank_in(counts, samples.size(), hi)};
}

// percentile_range() with the default percentiles, remembered per field content: stateless
// renders of a multi-channel volume ask for it on every frame.
std::array<double, 2> cached_percentile_range(const Field& f) {
  static std::mutex mutex;
  static std::deque<std::pair<std::uint64_t, std::array<double, 2>>> recent;
  {
    const std::lock_guard lock(mutex);
    for (const auto& [id, range] : recent)
      if (id == f.id) return range;
  }
  const auto range = percentile_range(f);
  const std::lock_guard lock(mutex);
  recent.emplace_front(f.id, range);
  if (recent.size() > 64) recent.pop_back();
  return range;
}

}  // namespace

Rgb palette_color(int c) {
  static constexpr Rgb kPalette[] = {{0, 1, 0}, {1, 0, 1}, {0, 1, 1},   {1, 1, 0},
                                     {1, 0, 0}, {0, 0, 1}, {1, 0.5, 0}, {1, 1, 1}};
  constexpr int n = static_cast<int>(std::size(kPalette));
  return kPalette[((c % n) + n) % n];
}

Rgb channel_color(const std::vector<Rgb>& file_colors, int c) {
  if (c >= 0 && static_cast<std::size_t>(c) < file_colors.size())
    return file_colors[static_cast<std::size_t>(c)];
  return palette_color(c);
}

std::vector<Rgb> channel_colors(const std::vector<Rgb>& file_colors, int channels) {
  std::vector<Rgb> out;
  for (int c = 0; c < channels; ++c) out.push_back(channel_color(file_colors, c));
  return out;
}

std::array<double, 2> percentile_range(const Field& f, double lo, double hi) {
  if (f.voxel_count() == 0) return {0, 0};
  switch (f.type) {
    case SampleType::uint8:
      return integer_percentiles(f.samples<std::uint8_t>(), lo, hi);
    case SampleType::uint16:
      return integer_percentiles(f.samples<std::uint16_t>(), lo, hi);
    case SampleType::float32:
      break;
  }
  std::vector<float> v(f.samples<float>().begin(), f.samples<float>().end());
  std::erase_if(v, [](float x) { return !std::isfinite(x); });
  if (v.empty()) return {0, 0};
  auto at = [&](double p) {
    const auto rank =
        static_cast<std::size_t>(std::ceil(p / 100.0 * static_cast<double>(v.size())));
    const std::size_t k = std::clamp<std::size_t>(rank, 1, v.size()) - 1;
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(k), v.end());
    return static_cast<double>(v[k]);
  };
  return {at(lo), at(hi)};
}

nlohmann::json default_channels(const Volume& volume) {
  nlohmann::json out = nlohmann::json::array();
  for (int c = 0; c < volume.channel_count(); ++c) {
    const Rgb rgb = channel_color(volume.channel_colors, c);
    auto [lo, hi] = cached_percentile_range(volume.channel(c));
    if (!(hi > lo)) hi = lo + 1;  // a constant channel: any ramp shows it
    nlohmann::json map = nlohmann::json::array();
    for (const double t : {0.0, 0.5, 0.75, 1.0})
      map.push_back({lo + t * (hi - lo), rgb[0], rgb[1], rgb[2], t * t * t * kDefaultOpacity});
    out.push_back({{"channel", c},
                   {"colormap", map},
                   {"chain", nlohmann::json::array()},
                   {"visible", true}});
  }
  return out;
}

bool wants_default_channels(const nlohmann::json& scene, const Volume& volume) {
  if (volume.channel_count() < 2 || !scene.is_object()) return false;
  const auto v = scene.find("volume");
  const bool channel = v != scene.end() && v->is_object() && v->contains("channel");
  return !scene.contains("channels") && !scene.contains("transfer") && !channel;
}

}  // namespace ivie::display
