// What a volume looks like before anyone touches a control: each channel in its own colour (the
// file's where its metadata names one, else green, magenta, cyan, yellow, ...) with an automatic
// contrast from the 0.1 and 99.9 percentiles of its samples. Depends on: renderer/volume,
// nlohmann-json.
#pragma once
#include <array>
#include <nlohmann/json.hpp>
#include <vector>

#include "renderer/volume/volume.h"

namespace ivie::display {

using Rgb = std::array<double, 3>;

// The fluorescence palette for channel c: green, magenta, cyan, yellow, red, blue, orange, white,
// then round again.
Rgb palette_color(int c);

// Channel c's colour: file_colors[c] where the file gave one, else palette_color(c).
Rgb channel_color(const std::vector<Rgb>& file_colors, int c);
// Every channel's colour (channel_color for 0..channels-1).
std::vector<Rgb> channel_colors(const std::vector<Rgb>& file_colors, int channels);

// The sample values at percentiles `lo` and `hi` (0..100) of a field: exact (nearest rank) from
// a histogram for 8- and 16-bit samples, from every sample for float.
std::array<double, 2> percentile_range(const Field& field, double lo = 0.1, double hi = 99.9);

// The opacity per unit distance at a channel's 99.9th percentile in the default colour map.
constexpr double kDefaultOpacity = 0.3;

// The scene's `channels` (CONTRACT "Microscopy scene fields") for a volume: per channel its
// colour, opacity rising from 0 at the 0.1th percentile to kDefaultOpacity at the 99.9th as
// t^3 (t the position in that window; control points at t = 0, 1/2, 3/4, 1), no chain, visible.
// A linear ramp gave the dim background (a widefield channel's haze, most of the voxels) enough
// opacity to hide what lies behind it: on the dna stack the widefield channel's shell hid the
// confocal nucleus inside; the cube keeps a voxel at 10% of the window at 0.1% of the top.
nlohmann::json default_channels(const Volume& volume);

// True when a scene document (the JSON a render or session starts from) leaves the channels to
// IVIE on this volume: it has several channels and the document names no `channels`, `transfer`
// or `volume.channel`. Then default_channels() is what it shows.
bool wants_default_channels(const nlohmann::json& scene, const Volume& volume);

}  // namespace ivie::display
