// Analytic volumes for accuracy tests and benchmarks: fields sampled from a function of the world
// position, a synthetic fluorescence stack and a binary skeleton. Depends on: volume.h, GLM.
#pragma once
#include <cstdint>
#include <functional>
#include <memory>

#include "renderer/volume/volume.h"

namespace ivie {

// A field whose voxel (i, j, k) holds fn(i*sx, j*sy, k*sz), rounded and clamped for integer types;
// fn is called from several threads at once.
std::shared_ptr<const Field> sampled_field(Dims dims, Spacing spacing, SampleType type,
                                           const std::function<double(const glm::dvec3&)>& fn);

// An isotropic Gaussian blob exp(-|x - c|^2 / (2 sigma^2)) * peak centred in the box.
std::shared_ptr<const Field> gaussian_blob(Dims dims, Spacing spacing, SampleType type,
                                           double sigma, double peak);

// A fluorescence-like uint16 stack: a cell body, a brighter nucleus, a few curved filaments and
// Poisson-like noise, deterministic for a seed. Values span about 0..`peak`.
std::shared_ptr<const Field> synthetic_fluorescence(Dims dims, Spacing spacing, double peak,
                                                    std::uint32_t seed = 1);

// A binary skeleton (0 or 255, as Fiji saves a segmentation's skeleton): one-voxel-thick lines
// in several directions and a ball, unit spacing.
std::shared_ptr<const Field> binary_skeleton(Dims dims);

}  // namespace ivie
