// The boundary histogram (the paper's iso-value search): the histogram of the values of
// boundary voxels (gradient magnitude above a threshold), smoothed, and the iso-values its
// maxima and the maxima of the boundary voxels' mean gradient per value propose, ranked by how
// many boundary voxels and how steep; the same at several pre-smoothing scales. Depends on:
// renderer/filters (ops, evaluator), renderer/volume, nlohmann-json.
#pragma once
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "renderer/volume/volume.h"

namespace ivie::filters {

struct BoundaryOptions {
  // Percentile (0..100) of |grad| when `percentile`, else absolute. Default 0: the `relative`
  // floor alone decides (a percentile of all voxels lies in a flat background's noise).
  double threshold = 0;
  bool percentile = true;        // (absolute: physical units, i.e. data units per µm)
  int bins = 256;                // over the input field's value range
  double smoothing = 2;          // Gaussian sigma of the histogram's smoothing, in bins (0: none)
  double presmooth = 1;          // Gaussian sigma (voxels) applied to the field first (0: none)
  double min_prominence = 0.05;  // keep maxima at least this fraction of the highest one's prominence
  // Boundary voxels also need |grad| >= relative x the 99.9th percentile of |grad| (0: off): the
  // volume's steepest edges set the scale, so noise in a flat background (most of a microscopy
  // volume) is not taken for boundaries the way a percentile of all voxels takes it.
  double relative = 0.1;
  // Keep only voxels where |grad| is a maximum along the gradient direction (non-maximum
  // suppression, as in Canny): their values sit on the boundary's middle, so one boundary
  // gives one peak at its iso-value instead of a band of values on either side of it.
  bool thin = true;
  bool operator==(const BoundaryOptions&) const = default;
};

struct IsoValue {
  double value = 0;          // bin centre, data units
  double prominence = 0;     // of the curve that proposed it: smoothed counts or mean gradient
  double height = 0;         // smoothed count at the value
  double mean_gradient = 0;  // the boundary voxels' mean |grad| at the value (physical units)
  // The rank: height / the highest count times mean_gradient / the steepest mean gradient, so
  // a boundary needs both area and contrast (Kindlmann & Durkin: at a boundary's middle value
  // the gradient peaks).
  double score = 0;
};

struct BoundaryHistogram {
  double lo = 0, hi = 0;  // value range; bin b covers [lo + b w, lo + (b+1) w), w = (hi-lo)/bins
  int bins = 0;
  double presmooth = 0;
  double threshold = 0;  // the absolute gradient threshold used
  std::int64_t boundary_voxels = 0;
  std::vector<double> counts;     // boundary voxels per bin (by pre-smoothed value)
  std::vector<double> smoothed;   // counts smoothed by a Gaussian of `smoothing` bins
  // The boundary voxels' mean |grad| per bin (the same smoothing on the sums; 0 where the
  // smoothed count is under 1% of its maximum, too few voxels for a mean).
  std::vector<double> mean_gradient;
  // Local maxima of `smoothed` and of `mean_gradient` (one per boundary: a candidate within
  // 2 x smoothing bins of a higher-scored one is dropped), highest score first.
  std::vector<IsoValue> iso_values;
};

// The boundary histogram of `field` (any sample type).
BoundaryHistogram boundary_histogram(const Field& field, const BoundaryOptions& options);
// The same for each pre-smoothing sigma (multiscale iso-values); options.presmooth is ignored.
std::vector<BoundaryHistogram> boundary_histograms(const Field& field, const BoundaryOptions& options,
                                                   const std::vector<double>& presmooth_sigmas);
// Validates options from JSON keys threshold, percentile, bins, smoothing, presmooth,
// min_prominence, relative, thin (all optional); errors name "<field>.<key>".
BoundaryOptions parse_boundary_options(const nlohmann::json& j, const std::string& field);
nlohmann::json to_json(const BoundaryHistogram& h);
nlohmann::json to_json(const BoundaryOptions& o);

// The local maxima of a 1-D curve (plateaus count once, at their middle) with their
// topographic prominence, most prominent first; indices as doubles (a plateau's middle).
std::vector<std::pair<double, double>> prominent_maxima(const std::vector<double>& curve);

}  // namespace ivie::filters
