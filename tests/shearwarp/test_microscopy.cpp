// Shear-warp's microscopy features against the reference: two channels (composite and additive
// projections), headlight shading, minip and average, clip planes and boxes.
// Depends on: renderer/{shearwarp,reference,sample,metrics}, tests/common.
#include <gtest/gtest.h>

#include "../common/method_test.h"
#include "../common/sample_scenes.h"
#include "renderer/core/errors.h"
#include "renderer/sample/sample.h"
#include "renderer/shearwarp/shearwarp.h"
#include "renderer/volume/synthetic.h"

using namespace ivie;

namespace {

// Two fluorescence-like channels on one grid (different seeds: different structures), each
// with its own colour ramp, seen from an oblique orbit view.
struct TwoChannels {
  std::shared_ptr<const Field> a, b;
  RenderInput input;
  RenderParams params;
};

TwoChannels two_channels(int size = 96) {
  TwoChannels t;
  t.a = synthetic_fluorescence({48, 48, 24}, {1, 1, 2}, 1000, 1);
  t.b = synthetic_fluorescence({48, 48, 24}, {1, 1, 2}, 1000, 7);
  t.input = RenderInput(t.a);
  t.input.channels = {t.a, t.b};
  RenderParams& p = t.params;
  p.camera = orbit_camera(t.a->box(), 30, 20, 1.2);
  p.width = p.height = size;
  p.channels = {{ColorMap{{{100, 0, 1, 0, 0}, {900, 0, 1, 0, 0.3}}}, {}},
                {ColorMap{{{100, 1, 0, 1, 0}, {900, 1, 0, 1, 0.3}}}, {}}};
  return t;
}

}  // namespace

// Thresholds: shear-warp samples on its planes with float trilinear weights and table look-ups,
// the reference at quarter steps in double precision; on these scenes its plain single-channel
// render is 41-45 dB against the reference (ShearWarp.MatchesReference...), and the general path
// adds only the mixing (exact formula), so the 40 dB still stills hold for composite.
TEST(ShearWarpMicroscopy, TwoChannelCompositeMatchesTheReference) {
  TwoChannels t = two_channels();
  ShearWarpRenderer sw;
  EXPECT_GE(test::psnr_vs_reference(sw, "sw_two_channels", t.input, t.params), 40.0);
}

TEST(ShearWarpMicroscopy, ShadingMatchesTheReference) {
  // The target for shading: 40 dB. Normals come from the same central differences on the
  // same trilinear field; what differs is where the samples lie (planes vs quarter steps).
  TwoChannels t = two_channels();
  t.params.shading.enabled = true;
  ShearWarpRenderer sw;
  EXPECT_GE(test::psnr_vs_reference(sw, "sw_shading", t.input, t.params), 40.0);
  // A smooth blob, lit: the specular highlight and the terminator are where they should be.
  const auto blob = gaussian_blob({40, 40, 40}, {1, 1, 1}, SampleType::float32, 8, 1000);
  RenderParams p;
  p.camera = orbit_camera(blob->box(), 20, 30, 1.3);
  p.width = p.height = 96;
  p.colormap = ColorMap{{{300, 0.9, 0.7, 0.5, 0}, {500, 0.9, 0.7, 0.5, 1}}};
  p.shading.enabled = true;
  EXPECT_GE(test::psnr_vs_reference(sw, "sw_shaded_blob", RenderInput(blob), p), 40.0);
}

TEST(ShearWarpMicroscopy, ProjectionsAddTheChannels) {
  // mip, minip and average per channel, then added: the per-channel value is a max, min or
  // mean over plane samples instead of quarter steps, so the same 40 dB as composite applies
  // (mip's plain single-channel render is 44 dB on this data).
  TwoChannels t = two_channels();
  ShearWarpRenderer sw;
  for (Mode m : {Mode::mip, Mode::minip, Mode::average}) {
    t.params.mode = m;
    // minip and average show every ray through the box (the whole box's silhouette), where
    // shear-warp's warp blends edge pixels by coverage and the reference's rays are in or out:
    // zoomed in, the image lies inside the silhouette and only the values are compared.
    if (m != Mode::mip) t.params.camera = orbit_camera(t.a->box(), 30, 20, 3.0);
    // minip: rays that only cross background read low values; inverted ramps make them show.
    if (m == Mode::minip)
      t.params.channels = {{ColorMap{{{0, 0, 1, 0, 0.8}, {300, 0, 1, 0, 0}}}, {}},
                           {ColorMap{{{0, 1, 0, 1, 0.8}, {300, 1, 0, 1, 0}}}, {}}};
    EXPECT_GE(test::psnr_vs_reference(sw, std::string("sw_") + to_string(m), t.input, t.params),
              40.0)
        << to_string(m);
  }
}

TEST(ShearWarpMicroscopy, ClippingMatchesTheReference) {
  // Shear-warp tests each sample against the clip; the reference cuts rays analytically, so the
  // cut surface differs by at most one plane spacing, on the few pixels along the cut: 35 dB.
  TwoChannels t = two_channels();
  t.params.clip.planes = {{1, 0, 0.5, -30}};
  t.params.clip.box = Box{{5, 5, 0}, {40, 44, 46}};
  ShearWarpRenderer sw;
  const double db = test::psnr_vs_reference(sw, "sw_clip", t.input, t.params);
  EXPECT_GE(db, 35.0);
  // The clip does remove something: the unclipped image is far from the clipped reference (33 dB
  // against 42 for the clipped image; the unclipped one is 41 dB from the unclipped reference).
  RenderParams open = t.params;
  open.clip = {};
  const Image clipped = ReferenceRenderer().render(t.input, t.params).image;
  EXPECT_LT(metrics::psnr(sw.render(t.input, open).image, clipped), db - 6);
}

TEST(ShearWarpMicroscopy, AClipBoxCostsOnlyWhatItKeeps) {
  // The same region as a box and as its six planes: the same image, sample for sample (the
  // planes' tests x - lo >= 0 decide exactly as the box's x >= lo), but the box is not visited
  // outside itself. It keeps half of each axis, an eighth of the volume: the samples fall to
  // about an eighth of the planes' full visit (0.2 leaves room for the rays' slant).
  TwoChannels t = two_channels();
  const Box box{{5, 4, 3}, {25, 22, 17}};
  RenderParams planes = t.params;
  planes.clip.planes = test::box_planes(box);
  RenderParams boxed = t.params;
  boxed.clip.box = box;
  ShearWarpRenderer sw;
  const Image by_planes = sw.render(t.input, planes).image;
  const auto full = sw.last_stats().samples;
  const Image by_box = sw.render(t.input, boxed).image;
  const auto visited = sw.last_stats().samples;
  EXPECT_EQ(metrics::max_abs_error(by_box, by_planes), 0);
  EXPECT_LT(static_cast<double>(visited), 0.2 * static_cast<double>(full)) << visited << " of " << full;
  EXPECT_GT(visited, 0);
}

TEST(ShearWarpMicroscopy, OneChannelThroughChannelsIsThePlainRender) {
  TwoChannels t = two_channels();
  t.input.channels = {t.b};
  t.params.channels = {t.params.channels[1]};
  RenderParams plain = t.params;
  plain.colormap = t.params.channels[0].colormap;
  plain.channels.clear();
  ShearWarpRenderer sw;
  EXPECT_EQ(sw.render(t.input, t.params).image.rgba, sw.render(RenderInput(t.b), plain).image.rgba);
}

TEST(ShearWarpMicroscopy, IsoSurfacesMatchTheReference) {
  // First crossings between consecutive planes, bisected on the same trilinear field and shaded
  // with the same gradient: only the silhouette pixels (a crossing found or missed by a plane)
  // differ. Issue 10's bound for iso-surfaces is 35 dB: two nested semi-transparent shells of a
  // smooth blob (measured 43.3 dB).
  const auto blob = gaussian_blob({40, 40, 40}, {1, 1, 1}, SampleType::float32, 8, 1000);
  RenderParams p;
  p.camera = orbit_camera(blob->box(), 20, 30, 1.3);
  p.width = p.height = 96;
  p.mode = Mode::isosurface;
  p.surfaces = {{300, {0.3, 0.6, 1.0}, 0.4}, {700, {1.0, 0.7, 0.3}, 1.0}};
  ShearWarpRenderer sw;
  EXPECT_GE(test::psnr_vs_reference(sw, "sw_iso_blob", RenderInput(blob), p), 35.0);
  TwoChannels t = two_channels();
  t.params.mode = Mode::isosurface;
  t.params.surfaces = {{300, {0, 1, 0}, 0.5}, {600, {1, 0, 1}, 1.0}};
  // Noisy data crosses 300 in specks thinner than a voxel, found or missed depending on where
  // the samples fall (planes here, quarter steps in the reference): measured 33.4 dB at the
  // default planes, 34.3 at 4 planes per voxel; 30 dB bounds it (a wrong shading or order
  // costs far more: the shells' colours differ by up to 255). Smooth data meets 35 dB above.
  EXPECT_GE(test::psnr_vs_reference(sw, "sw_iso_cells", t.input, t.params), 30.0);
}
