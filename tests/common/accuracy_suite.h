// Issue 10's accuracy suite: scenes nobody tuned a method for, which tests/accuracy's suite and
// bench_methods --suite render with every method. Depends on: tests/common/sample_scenes.h.
#pragma once
#include <memory>
#include <string>
#include <vector>

#include "renderer/volume/synthetic.h"
#include "tests/common/sample_scenes.h"

namespace ivie::test {

// One scene of the suite. `truth` is what the reference renders (the input itself but for the
// non-finite case, where IVIE's rule clamps ±Inf before interpolating and the reference is given
// the clamped field: tests/raycast NonFiniteAndWideRange).
struct SuiteCase {
  RenderInput input, truth;
  RenderParams params;
};

// An orbit view of `f` under `map`.
inline RenderParams suite_view(const Field& f, double az, double el, double zoom, Projection proj, ColorMap map,
                               int size) {
  RenderParams p;
  p.camera = orbit_camera(render_box(f), az, el, zoom, proj);
  p.width = p.height = size;
  p.colormap = std::move(map);
  return p;
}

// A ramp from transparent at `lo` to colour `rgb` at opacity `a` at `hi`, then flat.
inline ColorMap ramp(double lo, double hi, glm::dvec3 rgb, double a) {
  return ColorMap{{{lo, 0, 0, 0, 0}, {hi, rgb.r, rgb.g, rgb.b, a}}};
}

// Scene `name` (one of kSuiteCases) at size x size pixels.
inline SuiteCase suite_case(const std::string& name, int size) {
  SuiteCase c;
  const auto simple = [&](std::shared_ptr<const Field> f, RenderParams p) {
    c.input = c.truth = RenderInput(f);
    c.params = std::move(p);
  };
  const std::vector<glm::dvec4> blobs{{0.35, 0.4, 0.5, 0.16}, {0.68, 0.62, 0.45, 0.1}};
  if (name == "binary") {
    // One-voxel lines of 0 and 255 (a skeleton as Fiji saves it): every layer jumps between
    // transparent and opaque, which one post-classified sample per layer over-weights.
    auto f = binary_skeleton({96, 96, 96});
    simple(f, suite_view(*f, 30, 20, 1.0, Projection::orthographic, ramp(0, 255, {1, 0.9, 0.6}, 0.8), size));
  } else if (name == "anisotropic") {
    // 2 x 2 x 53 units per voxel seen nearly from the side: one z-voxel spans ~20 pixels at 160².
    auto f = spots({128, 128, 10}, {2, 2, 53}, SampleType::uint8, blobs);
    simple(f, suite_view(*f, 70, 20, 1.0, Projection::orthographic, ramp(40, 240, {0.3, 1, 0.5}, 0.6), size));
  } else if (name == "zoom4") {
    // Magnified 4x under a sharp map (opacity from 0 to 0.9 over 8% of the range): each voxel
    // layer covers several pixels, where one slice per layer leaves stripes.
    auto f = spots({48, 44, 40}, {1, 1, 1}, SampleType::uint8, blobs);
    simple(f, suite_view(*f, 35, 25, 4.0, Projection::perspective, ramp(120, 140, {1, 0.7, 0.3}, 0.9), size));
  } else if (name == "nonfinite") {
    // 0.2% NaN, 0.2% +Inf, 0.2% -Inf voxels over smooth spots.
    auto f = nonfinite_spots({40, 36, 28});
    const double top = 60000;
    c.input = RenderInput(f);
    c.truth = RenderInput(clamp_infinities(*f));
    c.params = suite_view(*f, 30, 20, 1.0, Projection::perspective,
                          ColorMap{{{0.1 * top, 0, 0, 0, 0}, {0.5 * top, 1, 0.6, 0.2, 0.15}, {top, 0.3, 0.8, 1, 0.5}}},
                          size);
  } else if (name == "wide_range") {
    // Values over 1e-30 .. 1e30, a map over [1e-12, 1e-10].
    auto f = wide_range_spots({40, 36, 28});
    simple(f, suite_view(*f, 30, 20, 1.0, Projection::perspective,
                         ColorMap{{{1e-12, 0, 0, 0, 0}, {5e-11, 0.2, 0.5, 1, 0.1}, {1e-10, 1, 0.9, 0.5, 0.3}}}, size));
  } else if (name == "one_voxel") {
    // A 1x1x1 volume: a unit cube of one value (docs/reference.md: a dimension 1 is one unit).
    Field f = make_field({1, 1, 1}, {1, 1, 1}, SampleType::uint8);
    f.samples_mut<std::uint8_t>()[0] = 200;
    finish_field(f);
    auto shared = std::make_shared<const Field>(std::move(f));
    simple(shared, suite_view(*shared, 30, 20, 1.0, Projection::perspective,
                              ColorMap{{{0, 0, 0, 0, 0}, {255, 1, 0.8, 0.4, 0.6}}}, size));
  } else if (name == "one_layer") {
    // 1 x 64 x 64: a single layer seen obliquely.
    auto f = spots({1, 64, 64}, {1, 1, 1}, SampleType::uint8, {{0, 0.4, 0.5, 0.2}, {0, 0.7, 0.3, 0.1}});
    simple(f, suite_view(*f, 60, 20, 1.0, Projection::perspective, ramp(20, 240, {0.4, 0.8, 1}, 0.9), size));
  } else if (name == "isosurface") {
    // Two shaded iso-surfaces, the outer one semi-transparent.
    auto f = spots({48, 44, 40}, {1, 1, 1}, SampleType::uint8, blobs);
    RenderParams p = suite_view(*f, 30, 20, 1.0, Projection::perspective, ramp(0, 255, {1, 1, 1}, 0.5), size);
    p.mode = Mode::isosurface;
    p.shading.enabled = true;
    p.surfaces = {{80, {0.9, 0.8, 0.3}, 0.4}, {180, {0.3, 0.6, 1.0}, 1.0}};
    simple(f, p);
  }
  return c;
}

// The scenes by name, for suite_case().
inline const std::vector<std::string> kSuiteCases{"binary",     "anisotropic", "zoom4",     "nonfinite",
                                                  "wide_range", "one_voxel",   "one_layer", "isosurface"};

}  // namespace ivie::test
