// Shear-warp's caches: what a renderer keeps between frames (samples, skipping, tables, images).
// Depends on: renderer/core, renderer/sample, renderer/shearwarp (classify, skip, internal.h).
#pragma once
#include <array>
#include <cstddef>
#include <cstdint>
#include <map>
#include <memory>
#include <span>
#include <utility>
#include <vector>

#include "renderer/sample/preintegrate.h"
#include "renderer/shearwarp/classify.h"
#include "renderer/shearwarp/internal.h"
#include "renderer/shearwarp/shearwarp.h"
#include "renderer/shearwarp/skip.h"

namespace ivie::shearwarp::detail {

// The table with opacity corrected for a ray length of `k` units per sample.
std::vector<float> corrected_table(const Table& t, double k);

// The table with ln(1 - opacity) (sample::transmittance_log) in place of opacity: perspective
// rays correct per pixel (sample::opacity_of_log).
std::vector<float> log_table(const Table& t);

// Pre-integration: each plane's segment, from the plane before it, in voxels of w; the first
// plane's is the constant stretch its slab reaches beyond it (0 but for an eye inside the
// volume, whose first plane also stands for the part up to the eye).
std::vector<float> segment_lengths(const View& view);

// The segment length (units) a view's segment tables are built for: the plane spacing (its
// `lengths`, segment_lengths()) along the central ray, rounded (sample::segment_table_length).
double segment_table_length(const View& view, const std::vector<float>& lengths);

// The pre-integrated forms of one classification table: its segment table, built for a
// rounded segment length (sample::segment_table_length), and what the loops read: (r, g, b,
// opacity) per segment length (orthographic) or (r, g, b, ln transmittance per unit).
class PlainSegments {
 public:
  // Fills f's seg_* fields for `view`, whose planes' segments are `lengths` voxels of w.
  // `tolerance`: sample::SegmentCache::get's.
  void prepare(const Table& table, const shearwarp::Quantizer& q, const View& view,
               std::vector<float> lengths, double tolerance, Frame& f);

 private:
  sample::Table classified_;  // `table` as the sample model's, the segment tables' input
  sample::SegmentCache cache_;
  std::shared_ptr<const sample::SegmentTable> held_;  // the one alpha_ and log_ are made from
  std::vector<std::pair<double, std::vector<float>>> alpha_;
  std::vector<float> log_;
};

}  // namespace ivie::shearwarp::detail

namespace ivie {

struct ShearWarpRenderer::Cache {
  // Per principal axis: the permuted samples and the skipping structures built on them.
  struct Axis {
    std::uint64_t field_id = 0;
    std::vector<std::byte> permuted;  // empty for z: the field is already in that order
    std::uint64_t gradient_id = 0;    // boundary mode: the gradient permuted as floats
    std::vector<float> gradient;
    int ranges_n = 0;  // table size the ranges were quantised for (0: not built)
    shearwarp::BlockRanges ranges;
    std::vector<std::uint8_t> runs_visible;  // the classification the runs were built for
    shearwarp::Runs runs;
    // Pre-integration: the ranges dilated by (dk, dj, db) and their runs, the most recently
    // used first. Two, so that a drag's motion frames (planes several voxels apart) and the
    // still after it (one apart) each find theirs.
    struct Dilated {
      std::array<int, 3> dilation{-1, -1, -1};
      shearwarp::BlockRanges ranges;
      std::vector<std::uint8_t> visible;
      shearwarp::Runs runs;
    };
    std::vector<Dilated> dilated;

    // The runs of blocks that can be visible under `visible` (per index of quantiser q) in the
    // permuted `samples` of `view`; with `dilation` (pre-integration), of the ranges dilated by
    // it. Counts what it (re)builds in `builds`.
    const shearwarp::Runs& runs_for(std::span<const std::byte> samples, SampleType type,
                                    const shearwarp::View& view, const shearwarp::Quantizer& q,
                                    const std::vector<std::uint8_t>& visible,
                                    const std::array<int, 3>* dilation, int& builds);
    // Boundary mode: the gradient `g` in the axis' order, as floats.
    const float* permuted_gradient(const Field& g, const shearwarp::View& view);
  };
  static constexpr std::size_t kDilations = 2;
  Axis axes[3];
  // The last classification table and what it was made from.
  std::uint64_t table_field = 0;
  int table_n = 0;
  ColorMap colormap;
  PointMap point_map;
  Mode mode = Mode::composite;
  IsoParams iso;
  shearwarp::Table table;
  std::vector<std::uint8_t> skip_visible;  // table.visible per index of the block ranges
  std::vector<std::pair<double, std::vector<float>>> corrected;  // by ray length per sample
  shearwarp::detail::PlainSegments segments;
  std::vector<float> image;  // the intermediate image
  // The general path: float copies of channels in each axis' order, by field id; its images.
  std::map<std::pair<std::uint64_t, int>, std::vector<float>> floats;
  std::vector<std::vector<float>> general_images;
  sample::SegmentCache general_segments;  // the general path's segment tables

  // Rebuilds the classification table (and drops what was made from it) when the field, the
  // table size or the parameters it is made from changed; `sq` quantises skipping's ranges.
  void refresh_table(const Field& field, const RenderParams& p, int table_size,
                     const shearwarp::Quantizer& sq);
  // The axis of `view`, reset for a new field (its samples permuted unless the axis is z).
  Axis& axis(const Field& field, const shearwarp::View& view);
  // Per plane of `view` (orthographic), the table with opacity corrected for its thickness.
  std::vector<const float*> plane_tables(const shearwarp::View& view);
};

}  // namespace ivie
