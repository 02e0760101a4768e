// The colour/opacity look-up of the contract: control points [value, r, g, b, a], piecewise linear
// in value, clamped outside; opacity per unit distance (its correction for a step is the sample
// model's, renderer/sample). Depends on: GLM.
#pragma once
#include <array>
#include <glm/glm.hpp>
#include <vector>

namespace ivie {

struct ColorMap {
  // Sorted by value (non-decreasing). r, g, b, a in [0, 1]; a is opacity per unit distance.
  std::vector<std::array<double, 5>> points;
  bool operator==(const ColorMap&) const = default;

  // Colour and opacity (per unit distance) at a value; all zero (transparent) for NaN.
  glm::dvec4 at(double value) const;
  // Lowest and highest value where opacity can be non-zero (empty when it is zero everywhere).
  bool opaque_range(double& lo, double& hi) const;
};


}  // namespace ivie
