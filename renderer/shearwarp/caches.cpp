// Shear-warp's caches: what a renderer keeps between frames, rebuilt only when what it is made of
// changes. Depends on: renderer/sample, renderer/shearwarp (caches.h, classify, skip).
#include "renderer/shearwarp/caches.h"

#include <algorithm>
#include <cmath>

#include "renderer/sample/sample.h"

namespace ivie::shearwarp::detail {

// The table with opacity corrected for a ray length of `k` units per sample.
std::vector<float> corrected_table(const Table& t, double k) {
  std::vector<float> out = t.rgba;
  for (std::size_t i = 3; i < out.size(); i += 4)
    out[i] = static_cast<float>(sample::corrected_opacity<double>(t.rgba[i], k));
  return out;
}

// The table with ln(1 - opacity) (sample::transmittance_log) in place of opacity: perspective
// rays correct per pixel (sample::opacity_of_log).
std::vector<float> log_table(const Table& t) {
  std::vector<float> out = t.rgba;
  for (std::size_t i = 3; i < out.size(); i += 4)
    out[i] = static_cast<float>(
        std::max(sample::transmittance_log<double>(t.rgba[i]), sample::kOpaqueLog));
  return out;
}

// Pre-integration: each plane's segment, from the plane before it, in voxels of w; the first
// plane's is the constant stretch its slab reaches beyond it (0 but for an eye inside the
// volume, whose first plane also stands for the part up to the eye).
std::vector<float> segment_lengths(const View& view) {
  const auto& pl = view.planes;
  const double delta = pl.size() > 1 ? std::abs(pl[1].w - pl[0].w) : 0.0;
  std::vector<float> out;
  for (std::size_t m = 0; m < pl.size(); ++m)
    out.push_back(static_cast<float>(m == 0 ? std::max(0.0, pl[0].thickness - 0.5 * delta)
                                            : std::abs(pl[m].w - pl[m - 1].w)));
  return out;
}

// The segment length (units) a view's segment tables are built for: the plane spacing (its
// `lengths`, segment_lengths()) along the central ray, rounded (sample::segment_table_length).
double segment_table_length(const View& view, const std::vector<float>& lengths) {
  const double delta = lengths.size() > 1 ? lengths[1] : lengths.front();
  return sample::segment_table_length(delta *
                                      view.length_per_w(0.5 * view.width, 0.5 * view.height));
}

void PlainSegments::prepare(const Table& table, const shearwarp::Quantizer& q, const View& view,
                            std::vector<float> lengths, double tolerance, Frame& f) {
  if (classified_.n == 0) {  // once: a new classification table makes a new PlainSegments
    classified_.n = q.n, classified_.components = 4, classified_.lo = q.lo;
    classified_.hi = q.scale > 0 ? q.lo + (q.n - 1) / q.scale : q.lo;
    classified_.values = table.rgba;
  }
  // A rotating camera's segment length moves between rounded lengths: their tables are kept
  // (one kept alone was rebuilt, 26 ms, every other motion frame of a drag at 256^3).
  const auto got = cache_.get(classified_, segment_table_length(view, lengths), tolerance);
  if (got != held_) {
    held_ = got;
    alpha_.clear();
    log_.clear();
  }
  const sample::SegmentTable& seg = *held_;
  const int n = seg.n;
  f.seg_n = n;
  f.seg_scale = seg.hi > seg.lo ? static_cast<float>((n - 1) / (seg.hi - seg.lo)) : 0.0f;
  f.seg_offset = static_cast<float>(-seg.lo * f.seg_scale);
  // The visible entries of the classification table, as segment table positions (widened by
  // one entry: the segment table interpolates).
  int first = q.n, last = -1;
  for (int i = 0; i < q.n; ++i)
    if (table.visible[static_cast<std::size_t>(i)]) first = std::min(first, i), last = i;
  const double per_entry = q.n > 1 ? (n - 1) / static_cast<double>(q.n - 1) : 0.0;
  f.seg_lo = static_cast<float>(first * per_entry - 1.0);
  f.seg_hi = static_cast<float>(last < 0 ? -2.0 : last * per_entry + 1.0);
  if (log_.empty()) {
    log_ = seg.values;
    for (std::size_t i = 3; i < log_.size(); i += 4) log_[i] = -seg.values[i];
  }
  f.seg_log = log_.data();
  if (!view.perspective) {
    const double kappa = view.length_per_w(0, 0);
    f.seg_kappa = static_cast<float>(kappa);
    if (alpha_.size() > 24) alpha_.clear();
    auto find = [&](double d) {
      return std::find_if(alpha_.begin(), alpha_.end(),
                          [&](const auto& e) { return e.first == d; });
    };
    for (const float len : lengths)
      for (const double d : {len * kappa, 0.5 * len * kappa}) {
        if (!(d > 0) || find(d) != alpha_.end()) continue;
        std::vector<float> a = seg.values;
        for (std::size_t i = 3; i < a.size(); i += 4)
          a[i] = static_cast<float>(sample::segment_opacity(seg.values[i], d));
        alpha_.emplace_back(d, std::move(a));
      }
    // Pointers only once the cache stops growing.
    for (const float len : lengths) {
      f.seg_table.push_back(len > 0 ? find(len * kappa)->second.data() : nullptr);
      f.seg_half.push_back(len > 0 ? find(0.5 * len * kappa)->second.data() : nullptr);
    }
  }
  f.seg_length = std::move(lengths);
}

}  // namespace ivie::shearwarp::detail

namespace ivie {

using namespace shearwarp::detail;
using shearwarp::Plane;
using shearwarp::View;

void ShearWarpRenderer::Cache::refresh_table(const Field& field, const RenderParams& p,
                                             int table_size, const shearwarp::Quantizer& sq) {
  Cache& c = *this;
  if (c.table_field != field.id || c.table_n != table_size || !(c.colormap == p.colormap) ||
      !(c.point_map == p.point_map) || c.mode != p.mode || !(c.iso == p.iso)) {
    c.table = shearwarp::make_table(field, p, table_size);
    c.skip_visible = shearwarp::visible_per_index(c.table, sq);
    c.corrected.clear();
    c.segments = {};  // made from the table
    c.table_field = field.id, c.table_n = table_size, c.colormap = p.colormap;
    c.point_map = p.point_map, c.mode = p.mode, c.iso = p.iso;
  }
}

ShearWarpRenderer::Cache::Axis& ShearWarpRenderer::Cache::axis(const Field& field,
                                                               const View& view) {
  Axis& ax = axes[view.axis];
  if (ax.field_id != field.id) {
    ax = {};
    ax.field_id = field.id;
    if (view.axis != 2) ax.permuted = shearwarp::permute_samples(field, view.perm);
  }
  return ax;
}

const shearwarp::Runs& ShearWarpRenderer::Cache::Axis::runs_for(
    std::span<const std::byte> samples, SampleType type, const View& view,
    const shearwarp::Quantizer& sq, const std::vector<std::uint8_t>& visible,
    const std::array<int, 3>* dilation_of, int& builds) {
  Axis& ax = *this;
  const bool preintegrate = dilation_of != nullptr;
  if (ax.ranges_n != sq.n) {
    ax.ranges = shearwarp::block_ranges(samples, type, view.n, sq);
    ax.ranges_n = sq.n;
    ax.runs_visible.clear();
    ax.dilated.clear();
    ++builds;
  }
  if (!preintegrate && ax.runs_visible != visible) {
    ax.runs = shearwarp::build_runs(ax.ranges, visible);
    ax.runs_visible = visible;
    ++builds;
  }
  if (!preintegrate) return ax.runs;
  const std::array<int, 3>& dilation = *dilation_of;
  auto it = std::find_if(ax.dilated.begin(), ax.dilated.end(),
                         [&](const auto& d) { return d.dilation == dilation; });
  if (it == ax.dilated.end()) {
    // A new one, or the least recently used one's storage reused.
    if (ax.dilated.size() < Cache::kDilations) ax.dilated.emplace_back();
    it = std::prev(ax.dilated.end());
    it->dilation = dilation;
    it->visible.clear();
    shearwarp::dilate(ax.ranges, dilation[0], dilation[1], dilation[2], it->ranges);
    ++builds;
  }
  std::rotate(ax.dilated.begin(), it, std::next(it));  // now the most recently used
  it = ax.dilated.begin();
  if (it->visible != visible) {
    it->runs = shearwarp::build_runs(it->ranges, visible);
    it->visible = visible;
    ++builds;
  }
  return ax.dilated.front().runs;
}

const float* ShearWarpRenderer::Cache::Axis::permuted_gradient(const Field& g, const View& view) {
  if (gradient_id != g.id) {
    gradient = shearwarp::permute_as_float(g, view.perm);
    gradient_id = g.id;
  }
  return gradient.data();
}

std::vector<const float*> ShearWarpRenderer::Cache::plane_tables(const View& view) {
  Cache& c = *this;
  std::vector<const float*> out;
  const double kappa = view.length_per_w(0, 0);
  // A frame needs two or three lengths (end planes are half as thick); a few views' worth
  // stay cached, so a still camera rebuilds nothing.
  if (c.corrected.size() > 16) c.corrected.clear();
  for (const Plane& pl : view.planes) {
    const double k = pl.thickness * kappa;
    auto it = std::find_if(c.corrected.begin(), c.corrected.end(),
                           [&](const auto& e) { return e.first == k; });
    if (it == c.corrected.end())
      it = c.corrected.insert(c.corrected.end(), {k, corrected_table(c.table, k)});
    out.push_back(nullptr);
  }
  // Pointers only once the cache stops growing.
  for (std::size_t m = 0; m < view.planes.size(); ++m) {
    const double k = view.planes[m].thickness * kappa;
    out[m] = std::find_if(c.corrected.begin(), c.corrected.end(), [&](const auto& e) {
               return e.first == k;
             })->second.data();
  }
  return out;
}

}  // namespace ivie
