// Pre-integrated segment tables against the emission-absorption integral done by brute force.
#include <gtest/gtest.h>

#include <cmath>

#include "renderer/sample/preintegrate.h"

using namespace ivie;
using sample::SegmentTable;
using sample::Table;

namespace {

// A classification table of n entries over [lo, hi] from f(v) -> (r, g, b, a).
template <class F>
Table table(int n, double lo, double hi, F&& f) {
  Table t;
  t.n = n, t.components = 4, t.lo = lo, t.hi = hi;
  for (int i = 0; i < n; ++i) {
    const glm::dvec4 c = f(lo + (hi - lo) * i / (n - 1));
    for (int k = 0; k < 4; ++k) t.values.push_back(static_cast<float>(c[k]));
  }
  return t;
}

// The segment f -> b of length d by brute force: 200000 samples of the table (linear between
// entries), each corrected for its step, composited front to back (CONTRACT "composite").
glm::dvec4 brute_force(const Table& t, double f, double b, double d) {
  const int steps = 200000;
  glm::dvec3 c(0.0);
  double transmit = 1;
  for (int k = 0; k < steps; ++k) {
    const double v = f + (b - f) * (k + 0.5) / steps;
    const glm::vec4 s = t.rgba(v);
    const double a = 1 - std::pow(1 - std::min(static_cast<double>(s.a), 1 - 1e-15), d / steps);
    c += transmit * a * glm::dvec3(s);
    transmit *= 1 - a;
  }
  return {c, 1 - transmit};
}

// The table's segment as (colour · opacity, opacity) for length d.
glm::dvec4 from_table(const SegmentTable& s, double f, double b, double d) {
  const glm::dvec4 e = s.segment(f, b, d);
  return {e.a * glm::dvec3(e), e.a};
}

}  // namespace

TEST(PreIntegrate, AConstantSegmentIsTheCorrectedSample) {
  const Table t = table(
      256, 0, 255, [](double v) { return glm::dvec4(v / 255, 1 - v / 255, 0.5, 0.6 * v / 255); });
  const SegmentTable s = sample::pre_integrate(t, 1.5);
  for (const double v : {17.0, 128.0, 255.0}) {
    const glm::vec4 c = t.rgba(v);
    // The contract's opacity correction a' = 1 - (1 - a)^d, for the table's length and others.
    for (const double d : {1.5, 0.25, 3.0}) {
      const glm::dvec4 e = s.segment(v, v, d);
      EXPECT_NEAR(e.r, c.r, 1e-6);
      EXPECT_NEAR(e.g, c.g, 1e-6);
      EXPECT_NEAR(e.a, 1 - std::pow(1 - c.a, d), 1e-6) << v;
    }
  }
}

TEST(PreIntegrate, RampsMatchTheIntegralAlongTheSegment) {
  // A colour ramp under a peaked opacity: the attenuation inside a segment orders its colours.
  const Table t = table(4096, -10, 30, [](double v) {
    const double a = std::exp(-0.5 * (v - 12) * (v - 12) / 4.0);
    return glm::dvec4(std::clamp(v / 30, 0.0, 1.0), 0.2, 1 - std::clamp(v / 30, 0.0, 1.0), a);
  });
  const double d = 2.0;
  const SegmentTable s = sample::pre_integrate(t, d);
  // Entry values (the table is exact there; between entries it is bilinear).
  const double step = 40.0 / 255;
  for (const auto& [fi, bi] : {std::pair{0, 255}, {255, 0}, {80, 130}, {130, 80}, {100, 101}}) {
    const double f = -10 + fi * step, b = -10 + bi * step;
    const glm::dvec4 want = brute_force(t, f, b, d), got = from_table(s, f, b, d);
    for (int k = 0; k < 4; ++k) EXPECT_NEAR(got[k], want[k], 2e-3) << f << " -> " << b << " " << k;
  }
}

TEST(PreIntegrate, TheFrontOfASegmentHidesItsBack) {
  // Red and opaque at one end, blue and clear at the other: seen from the red end, the red hides
  // the blue; the opacity is the same either way.
  const Table t = table(1024, 0, 1, [](double v) { return glm::dvec4(v, 0, 1 - v, 0.95 * v); });
  const SegmentTable s = sample::pre_integrate(t, 4.0);
  const glm::dvec4 red_first = from_table(s, 1, 0, 4.0), blue_first = from_table(s, 0, 1, 4.0);
  EXPECT_NEAR(red_first.a, blue_first.a, 1e-6);
  EXPECT_GT(red_first.r, blue_first.r + 0.05);
  EXPECT_LT(red_first.b, blue_first.b - 0.05);
  for (const auto& [f, b] : {std::pair{1.0, 0.0}, {0.0, 1.0}}) {
    const glm::dvec4 want = brute_force(t, f, b, 4.0), got = from_table(s, f, b, 4.0);
    for (int k = 0; k < 4; ++k) EXPECT_NEAR(got[k], want[k], 2e-3) << f << " -> " << b << " " << k;
  }
}

TEST(PreIntegrate, ABinaryEdgeIsHalfTheSegmentNotItsBrightEnd) {
  // 0 transparent, 255 opacity 0.8 per unit, a sharp step at 127.5 (a binary mask's map): the
  // segment 0 -> 255 is half in the opaque part. Classifying its ends alone would give either
  // nothing or a whole opaque segment.
  const Table t =
      table(4096, 0, 255, [](double v) { return glm::dvec4(1, 1, 1, v > 127.5 ? 0.8 : 0.0); });
  const SegmentTable s = sample::pre_integrate(t, 1.0);
  const double half = 1 - std::pow(1 - 0.8, 0.5);
  EXPECT_NEAR(s.segment(0, 255, 1.0).a, half, 2e-3);
  EXPECT_NEAR(s.segment(255, 0, 1.0).a, half, 2e-3);
}

TEST(PreIntegrate, NaNIsTransparentAndTheEndsClamp) {
  const Table t = table(16, 0, 1, [](double v) { return glm::dvec4(v, v, v, v); });
  const SegmentTable s = sample::pre_integrate(t, 1.0, 64);
  EXPECT_EQ(s.segment(std::nan(""), 0.5, 1.0), glm::dvec4(0.0));
  EXPECT_EQ(s.segment(0.5, std::nan(""), 1.0), glm::dvec4(0.0));
  EXPECT_EQ(s.segment(-5, -1, 1.0), s.segment(0, 0, 1.0));  // wholly below: the first entry
  EXPECT_TRUE(std::isfinite(s.entry(1, 1).a));              // a = 1: the capped extinction
  EXPECT_NEAR(s.segment(1, 1, 1e-3).a, 1.0, 1e-4);
}

TEST(PreIntegrate, TableLengthsAreRoundedToEighthOctaves) {
  EXPECT_DOUBLE_EQ(sample::segment_table_length(1.0), 1.0);
  EXPECT_DOUBLE_EQ(sample::segment_table_length(1.03), 1.0);
  EXPECT_NEAR(sample::segment_table_length(1.1), std::exp2(1.0 / 8), 1e-12);
  EXPECT_DOUBLE_EQ(sample::segment_table_length(0.0), 1.0);
}

TEST(PreIntegrate, SegmentsReachingBeyondTheTableAreCutWhereTheyLeaveIt) {
  // A map over [100, 200] of data over [0, 1000]: the segment 0 -> 300 spends a third of its
  // length inside the map, not all of it (as clamping its ends to [100, 200] would).
  const Table t = table(1024, 100, 200, [](double v) {
    return glm::dvec4((v - 100) / 100, 0.5, 1 - (v - 100) / 100, 0.3 + 0.5 * (v - 100) / 100);
  });
  const SegmentTable s = sample::pre_integrate(t, 3.0);
  for (const auto& [f, b] :
       {std::pair{0.0, 300.0}, {300.0, 0.0}, {150.0, 900.0}, {50.0, 120.0}, {-5.0, -1.0}}) {
    const glm::dvec4 want = brute_force(t, f, b, 3.0), got = from_table(s, f, b, 3.0);
    // Opacity exact; colour within 0.06: the piece inside the map is shorter than the length
    // its colours were integrated for, so the attenuation inside it is overestimated (here
    // 0.3-0.8 opacity per unit over 3 units: the worst case of this approximation).
    EXPECT_NEAR(got.a, want.a, 3e-3) << f << " -> " << b;
    for (int k = 0; k < 3; ++k) EXPECT_NEAR(got[k], want[k], 0.06) << f << " -> " << b << " " << k;
  }
}

// A still takes its own length's table; a motion frame takes the nearest kept table within
// 2^(1/2) (a drag's segment length changes every frame and a table costs tens of ms), and a
// different classification never shares one.
TEST(PreIntegrate, MotionFramesTakeANearbyKeptTable) {
  sample::SegmentCache cache;
  const Table t = table(64, 0, 1, [](double v) { return glm::dvec4(v, 0.5, 1 - v, 0.2 * v); });
  RenderParams still, motion;
  motion.slices = 16;
  const auto at1 = cache.get(t, 1.0, sample::segment_tolerance(still));
  EXPECT_EQ(at1->length, 1.0);
  const double l = sample::segment_table_length(1.2);
  const auto own = cache.get(t, l, sample::segment_tolerance(still));
  EXPECT_EQ(own->length, l) << "a still builds its own length's";
  EXPECT_EQ(cache.get(t, sample::segment_table_length(1.3), sample::segment_tolerance(motion)), own)
      << "the nearest kept";
  EXPECT_EQ(cache.get(t, 0.75, sample::segment_tolerance(motion)), at1);
  const auto far = cache.get(t, 2.0, sample::segment_tolerance(motion));
  EXPECT_EQ(far->length, 2.0) << "nothing kept within 2^(1/2): built";
  Table other = t;
  other.values[3] = 0.9f;
  EXPECT_NE(cache.get(other, 1.0, sample::segment_tolerance(motion)), at1);
}
