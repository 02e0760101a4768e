// Accuracy and numerical stability of slices2d against the reference ray caster (and, for a
// constant density, against Beer-Lambert). Failing cases leave PNGs in $TMPDIR/ivie_accuracy.
// Depends on: renderer/slices2d, renderer/gl, renderer/reference, metrics, imageio, volume.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <optional>

#include "renderer/core/errors.h"
#include "renderer/filters/evaluator.h"
#include "renderer/imageio/imageio.h"
#include "renderer/metrics/metrics.h"
#include "renderer/reference/reference.h"
#include "renderer/slices2d/slices2d.h"
#include "renderer/volume/demo.h"
#include "renderer/volume/load.h"
#include "renderer/volume/synthetic.h"

using namespace ivie;

namespace {

// One GL context and renderer for the whole suite: stacks stay resident between cases.
struct Gpu {
  gl::Context context;
  Slices2dRenderer renderer;
  explicit Gpu(gl::Context c) : context(std::move(c)), renderer(context) {}
};

class Accuracy : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    try {
      gpu_ = std::make_unique<Gpu>(gl::Context::create());
      std::printf("GL renderer: %s\n", gpu_->context.renderer().c_str());
    } catch (const UserError& e) {
      skip_reason_ = e.what();
    }
  }
  static void TearDownTestSuite() { gpu_.reset(); }
  void SetUp() override {
    if (!gpu_) GTEST_SKIP() << "no GL context: " << skip_reason_;
  }

  struct Pair {
    Image reference, slices2d;
    double psnr = 0;
    int slices = 0, axis = -1;
  };

  // Renders both, checks the reference is finite, reports the PSNR and leaves PNGs when `min_psnr`
  // is not met.
  static Pair compare(const std::string& name, const RenderInput& in, const RenderParams& p, double min_psnr) {
    const ReferenceImage ref = ReferenceRenderer().render_linear(in, p);
    for (float v : ref.linear.rgba) EXPECT_TRUE(std::isfinite(v)) << name << ": reference not finite";
    Pair out;
    out.reference = to_image8(ref.linear);
    const RenderResult r = gpu_->renderer.render(in, p);
    out.slices2d = r.image;
    out.slices = r.slices;
    out.axis = gpu_->renderer.stats().axis;
    out.psnr = metrics::psnr(out.reference, out.slices2d);
    std::printf("%-36s slices %5d axis %d  PSNR %6.2f dB  (max err %d, threshold %.0f)\n", name.c_str(),
                out.slices, out.axis, out.psnr, metrics::max_abs_error(out.reference, out.slices2d), min_psnr);
    EXPECT_GE(out.psnr, min_psnr) << name;
    if (out.psnr < min_psnr || std::getenv("IVIE_ACCURACY_SAVE")) save(name, out.reference, out.slices2d);
    return out;
  }

  static void save(const std::string& name, const Image& ref, const Image& s2d) {
    const auto dir = std::filesystem::temp_directory_path() / "ivie_accuracy";
    std::filesystem::create_directories(dir);
    imageio::write_image((dir / (name + "_reference.png")).string(), ref);
    imageio::write_image((dir / (name + "_slices2d.png")).string(), s2d);
    imageio::write_image((dir / (name + "_diff8x.png")).string(), metrics::difference_image(ref, s2d, 8));
    std::printf("  wrote %s/%s_*.png\n", dir.c_str(), name.c_str());
  }

  static RenderParams view(const Field& f, double az, double el, double zoom, Projection proj, int size,
                           ColorMap map) {
    RenderParams p;
    p.camera = orbit_camera(f.box(), az, el, zoom, proj);
    p.width = p.height = size;
    p.colormap = std::move(map);
    return p;
  }

  static std::unique_ptr<Gpu> gpu_;
  static std::string skip_reason_;
};

std::unique_ptr<Gpu> Accuracy::gpu_;
std::string Accuracy::skip_reason_;

std::shared_ptr<const Field> load(const std::string& name) {
  return load_volume(std::string(IVIE_SHARED_DATA) + "/" + name).channels.at(0);
}

ColorMap warm_map(double lo, double hi, double max_opacity) {
  const double m = 0.5 * (lo + hi);
  return ColorMap{{{lo, 0, 0, 0, 0}, {m, 0.9, 0.4, 0.2, 0.3 * max_opacity}, {hi, 1, 1, 0.9, max_opacity}}};
}

// Length of the ray inside the box from t = 0 on (an independent slab intersection), and the axes
// of the faces it enters and leaves through.
struct Crossing {
  double length = 0;
  int entry_axis = -1, exit_axis = -1;
};
Crossing cross_box(const Box& b, const Ray& r) {
  double t0 = 0, t1 = HUGE_VAL;
  Crossing c;
  for (int a = 0; a < 3; ++a) {
    if (r.dir[a] == 0) {
      if (r.origin[a] <= b.lo[a] || r.origin[a] >= b.hi[a]) return c;
      continue;
    }
    const double ta = (b.lo[a] - r.origin[a]) / r.dir[a], tb = (b.hi[a] - r.origin[a]) / r.dir[a];
    if (std::min(ta, tb) > t0) t0 = std::min(ta, tb), c.entry_axis = a;
    if (std::max(ta, tb) < t1) t1 = std::max(ta, tb), c.exit_axis = a;
  }
  c.length = std::max(0.0, t1 - t0);
  return c;
}

}  // namespace


// Where the thresholds come from. slices2d samples the field only on its slice planes (one per
// voxel layer by default, end slices weighted by half: the trapezoid rule), the reference at the
// midpoints of quarter-unit steps: both approximate the same emission-absorption integral, and
// their difference is the quadrature error of one sample per voxel layer. It is set by how much
// the classified data change between two layers: tiny for a smooth blob, several 8-bit steps
// for noisy confocal data where the colour map is steep. Each threshold is the PSNR measured on
// llvmpipe (in the comment) less 3 dB (1.4x the RMSE), the room another GL implementation's
// texture filtering (GPUs interpolate with 8-bit sub-texel weights) and float rounding may take.
// PSNR is over the whole image, background included.

// A real confocal nucleus at 512^2, the object filling most of the frame.
TEST_F(Accuracy, RealVolume512) {
  const auto f = load("dna_confocal.nrrd");
  for (Projection proj : {Projection::perspective, Projection::orthographic}) {
    const RenderParams p = view(*f, 30, 20, 2.5, proj, 512, warm_map(2000, 40000, 0.5));
    // Measured 43.2 (perspective) and 42.9 dB (orthographic): voxel-scale noise, 45 slices.
    compare(std::string("dna_confocal_512_") + (proj == Projection::perspective ? "persp" : "ortho"), {f, nullptr},
            p, 40);
  }
}

// A smooth analytic field: the quadrature error nearly vanishes and what is left is rounding.
TEST_F(Accuracy, GaussianBlob) {
  const auto f = gaussian_blob({48, 48, 48}, {1, 1, 1}, SampleType::float32, 9.0, 100.0);
  for (Projection proj : {Projection::perspective, Projection::orthographic}) {
    const RenderParams p = view(*f, 30, 20, 1.5, proj, 160, warm_map(5, 100, 0.3));
    // Measured 64.7 and 63.8 dB (max error 1 step). 50 dB still fails any systematic error: every
    // pixel off by one step is 48.1 dB; it allows a GPU's coarser interpolation weights to flip a
    // few times more roundings than llvmpipe does.
    compare(std::string("blob_") + (proj == Projection::perspective ? "persp" : "ortho"), {f, nullptr}, p, 50);
  }
}

// Strongly anisotropic spacing (0.5 x 0.5 x 7 mm): the opacity correction must use the true
// distance between slices of whichever stack is drawn.
TEST_F(Accuracy, Anisotropic) {
  const auto f = load("xyz_8bit_calibrated_anisotropic__mri_head.tif");
  ASSERT_EQ(f->spacing[2], 7.0);
  for (Projection proj : {Projection::perspective, Projection::orthographic}) {
    const RenderParams p = view(*f, 60, 25, 1.2, proj, 160, warm_map(30, 255, 0.08));
    // Measured 52.8 dB both ways (x stack, 186 slices).
    compare(std::string("mri_head_") + (proj == Projection::perspective ? "persp" : "ortho"), {f, nullptr}, p, 49);
  }
}

// The quadrature error falls as slices are added: 0.25x, 0.5x, 1x and 2x the voxel layers.
TEST_F(Accuracy, ErrorFallsWithSlices) {
  const auto f = load("dna_confocal.nrrd");
  RenderParams p = view(*f, 20, 15, 2.5, Projection::perspective, 128, warm_map(2000, 40000, 0.5));
  double last = 0;
  for (double per_layer : {0.25, 0.5, 1.0, 2.0}) {
    const int slices = static_cast<int>(std::lround(per_layer * static_cast<double>(f->dims[2])));
    p.slices = slices;
    const Pair pair = compare("dna_slices_" + std::to_string(slices), {f, nullptr}, p, 0);
    ASSERT_EQ(pair.axis, 2);  // the view is near z: the layers counted are z's
    const double db = pair.psnr;
    // Trapezoid sampling of trilinear data is second order (12 dB per doubling when smooth);
    // measured 24.8, 35.7, 43.3, 59.4 dB. Each doubling must gain 3 dB: a method whose error
    // does not fall (wrong interpolation between layers, opacity not corrected) gains ~0.
    if (last > 0) {
      EXPECT_GT(db, last + 3.0) << slices << " slices";
    }
    last = db;
  }
}

// A constant density: both renderers against c * (1 - exp(-tau L)), tau = -ln(1 - a) / unit, L
// the exact path length of each pixel's ray, away from the silhouette (where a pixel is partly
// covered and the two methods legitimately differ).
TEST_F(Accuracy, ConstantDensityIsBeerLambert) {
  const Spacing sp{1.0, 1.0, 1.5};
  const auto f = sampled_field({32, 32, 24}, sp, SampleType::uint8, [](const glm::dvec3&) { return 80; });
  const glm::dvec4 c(1.0, 0.8, 0.6, 0.04);
  const double tau = -std::log(1 - c.a) / f->unit();
  const Box box = f->box();
  struct Case {
    const char* name;
    double az, el;
    Projection proj;
  };
  for (const Case& k : {Case{"face_ortho", 0, 0, Projection::orthographic},
                        Case{"oblique_ortho", 30, 20, Projection::orthographic},
                        Case{"oblique_persp", 30, 20, Projection::perspective},
                        Case{"steep_persp", 70, 50, Projection::perspective}}) {
    const RenderParams p = view(*f, k.az, k.el, 1.3, k.proj, 96, ColorMap{{{0, c.r, c.g, c.b, c.a}}});
    const Pair pair = compare(std::string("constant_") + k.name, {f, nullptr}, p, 0);
    const CameraRays rays(p.camera, 96, 96);
    int through_ends = 0, through_sides = 0, worst_ref = 0, worst_ends = 0, over_bound = 0;
    for (int y = 1; y < 95; ++y)
      for (int x = 1; x < 95; ++x) {
        bool interior = true;  // the rays through the pixel's corners all cross the box
        for (double dy : {-0.5, 0.5})
          for (double dx : {-0.5, 0.5}) interior &= cross_box(box, rays.ray(x + dx, y + dy)).length > 0;
        if (!interior) continue;
        const Ray ray = rays.ray(x, y);
        const Crossing cr = cross_box(box, ray);
        const double alpha = 1 - std::exp(-tau * cr.length);
        // A ray that enters or leaves through a side face of the stack crosses a partial slice
        // interval there that slices2d cannot see: at most one interval at each end, so its
        // error is bounded by the opacity of two intervals along the ray (plus one for rounding).
        const double interval = sp[static_cast<std::size_t>(pair.axis)] / std::abs(ray.dir[pair.axis]);
        const double side_bound = 255 * (1 - std::exp(-tau * 2 * interval)) + 1;
        const bool ends = cr.entry_axis == pair.axis && cr.exit_axis == pair.axis;
        (ends ? through_ends : through_sides)++;
        for (int ch = 0; ch < 3; ++ch) {
          const double want = 255 * c[ch] * alpha;
          const double e_ref = std::abs(pair.reference.pixel(x, y)[ch] - want);
          const double e_s2d = std::abs(pair.slices2d.pixel(x, y)[ch] - want);
          worst_ref = std::max(worst_ref, static_cast<int>(std::ceil(e_ref - 0.5)));
          if (ends) worst_ends = std::max(worst_ends, static_cast<int>(std::ceil(e_s2d - 0.5)));
          over_bound += !ends && e_s2d > side_bound;
        }
      }
    // The reference is exact up to its rounding. slices2d, for rays through the stack's end
    // faces, may be one step off (float accumulation, the GL's interpolation of the per-pixel
    // opacity correction).
    EXPECT_EQ(worst_ref, 0) << k.name;
    EXPECT_LE(worst_ends, 1) << k.name;
    EXPECT_EQ(over_bound, 0) << k.name;
    EXPECT_GT(through_ends, 500) << k.name;  // 680 to 4624 of them: the exact claim is tested
    std::printf("  %d pixels through the end faces, %d through side faces\n", through_ends, through_sides);
  }
}

// Opacity 1e-4 per unit over a 2048-voxel path drawn with 4096 slices (1e-4 / 2 per slice): an
// 8-bit or half-float accumulator loses such increments; in float the sum must still be right.
TEST_F(Accuracy, TinyOpacityManySlices) {
  const auto f = sampled_field({32, 32, 2048}, {1, 1, 1}, SampleType::uint8, [](const glm::dvec3& x) {
    return 128 + 100 * std::sin(x.z / 300.0) * (x.x / 31.0);
  });
  RenderParams p;
  p.camera.center = f->box().center();
  p.camera.eye = p.camera.center + glm::dvec3(0.4, 0.3, 3000);  // nearly along z, slightly oblique
  p.camera.projection = Projection::orthographic;
  p.camera.parallel_scale = 15;
  p.width = p.height = 32;
  p.colormap = ColorMap{{{28, 0.2, 0.5, 1.0, 0.0}, {228, 1.0, 0.9, 0.5, 1e-4}}};
  p.slices = 4096;
  p.step = 0.5;  // the data vary over hundreds of voxels: a finer reference step changes nothing
  const Pair pair = compare("tiny_opacity_4096", {f, nullptr}, p, 0);  // measured 68.0 dB
  EXPECT_EQ(pair.slices, 4096);
  // Both integrate the same slowly varying field; only rounding may differ.
  EXPECT_LE(metrics::max_abs_error(pair.reference, pair.slices2d), 1);
  // Accumulated opacity reaches ~0.1: tens of 8-bit steps, so a lost sum would show.
  int brightest = 0;
  for (std::size_t i = 0; i < pair.reference.rgba.size(); ++i)
    if (i % 4 != 3) brightest = std::max<int>(brightest, pair.reference.rgba[i]);
  EXPECT_GE(brightest, 20);
}

// Samples spanning the whole 16-bit range 0..65535 (R16 textures, the look-up over the range).
TEST_F(Accuracy, FullRangeSixteenBit) {
  const auto f = sampled_field({40, 36, 32}, {1, 1, 1}, SampleType::uint16, [](const glm::dvec3& x) {
    const glm::dvec3 d = x - glm::dvec3(19.5, 17.5, 15.5);
    return 65535.0 * std::exp(-glm::dot(d, d) / 50.0) + 20000 * (std::sin(x.x * 0.7) * std::sin(x.y * 0.5) > 0.6);
  });
  ASSERT_EQ(f->range[0], 0.0);
  ASSERT_EQ(f->range[1], 65535.0);
  // Measured 48.4 dB: the step edges of the 20000 pattern dominate the quadrature error.
  compare("uint16_full_range", {f, nullptr},
          view(*f, 35, 25, 1.4, Projection::perspective, 128, warm_map(0, 65535, 0.4)), 45);
}

// A narrow 16-bit range above a camera offset (100..3700, like a fluorescence camera's): values
// must be read in data units, not relative to the type's or the data's range.
TEST_F(Accuracy, SixteenBitWithOffset) {
  const auto f = sampled_field({40, 36, 32}, {1, 1, 1}, SampleType::uint16, [](const glm::dvec3& x) {
    const glm::dvec3 d = x - glm::dvec3(19.5, 17.5, 15.5);
    return 100 + 3600 * std::exp(-glm::dot(d, d) / 50.0) + 800 * (std::sin(x.x * 0.7) * std::sin(x.y * 0.5) > 0.6);
  });
  ASSERT_EQ(f->range[0], 100.0);
  // The same field as above at an 18x smaller scale under a proportionally scaled colour map,
  // measured 55.8 dB.
  compare("uint16_offset", {f, nullptr}, view(*f, 35, 25, 1.4, Projection::perspective, 128, warm_map(300, 4500, 0.4)),
          45);
}

// Views exactly along each axis and exactly at 45 degrees between two (a tie between stacks), and
// on both sides of the switch: the images there must be close to each other, not just each to
// the reference.
TEST_F(Accuracy, AxisAndDiagonalViews) {
  const auto f = load("dna_confocal.nrrd");
  const ColorMap map = warm_map(2000, 40000, 0.5);
  struct Case {
    const char* name;
    double az, el;
  };
  // Measured 43.0 (z), 48.4 (x), 45.7 (y), 43.2 (x-z at 45) and 42.1 dB (y-z at 45).
  for (const Case& k : {Case{"axis_z", 0, 0}, Case{"axis_x", 90, 0}, Case{"axis_y", 0, 90},
                        Case{"diag_xz_45", 45, 0}, Case{"diag_yz_45", 0, 45}}) {
    compare(k.name, {f, nullptr}, view(*f, k.az, k.el, 2.5, Projection::perspective, 128, map), 39);
  }
  struct Switch {
    const char* name;
    double az0, el0, az1, el1;
    Projection proj;
  };
  for (const Switch& s : {Switch{"switch_xz", 44.9, 0, 45.1, 0, Projection::perspective},
                          Switch{"switch_yz", 0, 44.9, 0, 45.1, Projection::orthographic}}) {
    // Measured 41.5-43.8 dB against the reference on either side.
    const Pair a = compare(std::string(s.name) + "_before", {f, nullptr},
                           view(*f, s.az0, s.el0, 2.5, s.proj, 128, map), 38);
    const Pair b = compare(std::string(s.name) + "_after", {f, nullptr},
                           view(*f, s.az1, s.el1, 2.5, s.proj, 128, map), 38);
    EXPECT_NE(a.axis, b.axis) << s.name << ": the stack must switch between the two views";
    // 0.2 degrees move the reference by 54-55 dB; the switch adds the change of sampling pattern,
    // measured 43.0-43.2 dB between the two slices2d images: no worse than either side's error.
    const double pair_db = metrics::psnr(a.slices2d, b.slices2d);
    std::printf("  %s: stacks %d -> %d, slices2d across the switch %.2f dB, reference %.2f dB\n", s.name, a.axis,
                b.axis, pair_db, metrics::psnr(a.reference, b.reference));
    EXPECT_GE(pair_db, 39.0) << s.name;
  }
}

// The eye inside the volume (perspective): slices behind the eye are cut, those in front drawn.
TEST_F(Accuracy, CameraInsideThePerspectiveVolume) {
  const auto f = load("dna_confocal.nrrd");
  RenderParams p;
  p.camera.eye = f->box().center() + glm::dvec3(3, 2, 4);
  p.camera.center = p.camera.eye + glm::dvec3(-0.3, -0.2, -1.0);
  p.camera.fov_y_deg = 70;
  p.width = p.height = 128;
  p.colormap = warm_map(2000, 40000, 0.5);
  // Measured 34.8 dB: close to the eye one voxel layer spans many pixels, so the per-layer
  // quadrature error is magnified there.
  compare("camera_inside", {f, nullptr}, p, 31);
}

// Dimensions of 1 (a slab one unit thick, docs/reference.md) and 2, face-on, oblique, near edge-on.
TEST_F(Accuracy, ThinVolumes) {
  for (std::int64_t nz : {1, 2}) {
    const auto f = sampled_field({64, 48, nz}, {0.5, 0.5, 0.8}, SampleType::uint8, [](const glm::dvec3& x) {
      return 128 + 120 * std::sin(x.x * 0.4) * std::cos(x.y * 0.3 + x.z);
    });
    for (double az : {0.0, 35.0, 80.0}) {
      // One plane: measured 53.1, 39.3, 41.5 dB, the error all on the slab's edges. Two planes,
      // two slices: 33.6, 33.3, 41.2 dB: the trapezoid over one cell whose values swing by
      // 0.8 rad of the cosine, against the reference's 4 samples per unit.
      const double min_db = nz == 1 ? (az == 0 ? 50 : 36) : (az == 80 ? 38 : 30);
      compare("thin_nz" + std::to_string(nz) + "_az" + std::to_string(static_cast<int>(az)), {f, nullptr},
              view(*f, az, 20, 1.2, Projection::perspective, 96, warm_map(20, 250, 0.6)), min_db);
    }
  }
}

// mip, iso and boundary modes on the real nucleus.
TEST_F(Accuracy, Modes) {
  const auto f = load("dna_confocal.nrrd");
  RenderParams p = view(*f, 30, 20, 2.5, Projection::perspective, 128, warm_map(2000, 40000, 0.5));
  p.mode = Mode::mip;
  compare("mode_mip", {f, nullptr}, p, 41);  // measured 44.6 dB
  p.mode = Mode::iso;
  p.iso.values = {15000};
  p.iso.width = 3000;
  compare("mode_iso", {f, nullptr}, p, 38);  // measured 41.4 dB
  p.mode = Mode::boundary;
  p.boundary.threshold = 2000;
  compare("mode_boundary", {f, filters::gradient_magnitude(*f)}, p, 44);  // measured 47.3 dB
}

// The embedded demo volume as deploy/run.sh shows it (tools/demo_scene.json's transfer function).
TEST_F(Accuracy, DemoVolume) {
  const Volume v = make_demo_volume();
  const ColorMap map{{{160, 0, 0, 0, 0}, {250, 0.6, 0.1, 0, 0.08}, {450, 1, 0.6, 0.1, 0.4}, {900, 1, 1, 0.7, 0.9}}};
  RenderParams p = view(*v.channels[1], 25, 35, 1.5, Projection::perspective, 128, map);
  // Filaments about one voxel thick under a steep colour map (opacity 0 to 0.9 over 740 data
  // units), layers 2.5 units apart: the hardest case for one slice per layer. Measured 29.7 dB
  // with one slice per layer (48) and 47.7 dB with the default, one per unit distance (119):
  // the default must keep at least 44 dB (3.7 below measured) and gain 10 dB over the layers.
  p.slices = 48;
  const double at_layers = compare("demo_microtubules_48", {v.channels[1], nullptr}, p, 26).psnr;
  p.slices = 0;
  compare("demo_microtubules_default", {v.channels[1], nullptr}, p, std::max(44.0, at_layers + 10));
}
