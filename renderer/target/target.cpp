// The error target: the sparse-ray estimate, the ladder of rungs and the search along it.
// Depends on: renderer/core, renderer/volume, renderer/methods, renderer/reference.
#include "renderer/target/target.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <random>
#include <vector>

#include "renderer/core/clock.h"
#include "renderer/core/errors.h"
#include "renderer/methods/methods.h"
#include "renderer/sample/sample.h"

namespace ivie::target {

namespace {

double db_of(double mse) {
  return mse > 0 ? std::min(kExactDb, 10.0 * std::log10(255.0 * 255.0 / mse)) : kExactDb;
}

// The pixels [x0, x1) x [y0, y1) outside which the volume's box cannot be seen (its corners'
// projection, a pixel of margin); the whole image where a corner lies behind a perspective eye.
struct Rect {
  int x0, y0, x1, y1;
  bool contains(int x, int y) const { return x >= x0 && x < x1 && y >= y0 && y < y1; }
  std::int64_t area() const { return static_cast<std::int64_t>(x1 - x0) * (y1 - y0); }
};
Rect footprint(const Box& box, const RenderParams& p) {
  const Rect whole{0, 0, p.width, p.height};
  const CameraRays rays(p.camera, p.width, p.height);
  const glm::dmat4 m = rays.projection_matrix(1e-3, 1e9) * rays.view_matrix();
  double x0 = HUGE_VAL, y0 = HUGE_VAL, x1 = -HUGE_VAL, y1 = -HUGE_VAL;
  for (int c = 0; c < 8; ++c) {
    const glm::dvec4 q = m * glm::dvec4(c & 1 ? box.hi.x : box.lo.x, c & 2 ? box.hi.y : box.lo.y,
                                        c & 4 ? box.hi.z : box.lo.z, 1.0);
    if (!(q.w > 1e-9)) return whole;
    const double px = (q.x / q.w + 1) * 0.5 * p.width, py = (1 - q.y / q.w) * 0.5 * p.height;
    x0 = std::min(x0, px), x1 = std::max(x1, px), y0 = std::min(y0, py), y1 = std::max(y1, py);
  }
  auto clampi = [](double v, int hi) {
    return static_cast<int>(std::clamp(v, 0.0, static_cast<double>(hi)));
  };
  Rect r{clampi(std::floor(x0) - 1, p.width), clampi(std::floor(y0) - 1, p.height),
         clampi(std::ceil(x1) + 1, p.width), clampi(std::ceil(y1) + 1, p.height)};
  return r.area() > 0 ? r : Rect{0, 0, 0, 0};
}

// Squared difference of a pixel's RGB to `ref` (8-bit values), averaged over the channels.
double squared_error(const std::uint8_t* px, const int ref[3]) {
  double s = 0;
  for (int k = 0; k < 3; ++k) s += (px[k] - ref[k]) * static_cast<double>(px[k] - ref[k]);
  return s / 3;
}
int to8(double v) { return static_cast<int>(std::lround(std::clamp(v, 0.0, 1.0) * 255)); }

// `p` with cancelled() recorded in `cut`: whether the work it was polled by was cut short. A
// render that was never told to stop is whole, however late it ended (a 64² GL frame is one
// draw that polls nothing; it may wait seconds behind another context's in llvmpipe). The
// reference's workers poll it from their own threads.
RenderParams watched(const RenderParams& p, std::atomic<bool>& cut) {
  RenderParams q = p;
  if (p.cancelled)
    q.cancelled = [&p, &cut] {
      if (!cut.load() && p.cancelled()) cut.store(true);
      return cut.load();
    };
  return q;
}

}  // namespace

Estimate estimate(const ReferenceRenderer& reference, const RenderInput& input,
                  const RenderParams& p, const Image& frame, int rays, std::uint64_t seed) {
  const auto t0 = std::chrono::steady_clock::now();
  if (frame.width != p.width || frame.height != p.height)
    throw UserError("bad_image", "image", "target::estimate(): the frame is not the scene's size");
  const Rect rect = footprint(render_box(*input.field), p);
  // Outside the footprint every method draws the background: compared exactly.
  const int bg[3] = {to8(p.background.x), to8(p.background.y), to8(p.background.z)};
  double outside = 0;
  for (int y = 0; y < p.height; ++y)
    for (int x = 0; x < p.width; ++x)
      if (!rect.contains(x, y)) outside += squared_error(frame.pixel(x, y), bg);

  // Inside: `rays` pixels drawn with probability q mixing uniform and the frame's own edges
  // (where a method's error lies: slice and step artefacts, thin structure), systematically
  // along q's running sum in raster order, so they also spread over the footprint; each
  // pixel's squared error over q estimates the footprint's summed error without bias. Every
  // pixel where the footprint has fewer.
  struct Pick {
    ReferenceRenderer::Pixel at;
    double q;  // probability of a draw
  };
  std::vector<Pick> picks;
  const int w = rect.x1 - rect.x0;
  const double area = static_cast<double>(rect.area());
  if (rect.area() <= rays) {
    for (int y = rect.y0; y < rect.y1; ++y)
      for (int x = rect.x0; x < rect.x1; ++x) picks.push_back({{x, y}, 1.0 / area});
  } else if (rect.area() > 0) {
    auto luma = [&](int x, int y) {
      const std::uint8_t* c = frame.pixel(std::clamp(x, 0, p.width - 1), std::clamp(y, 0, p.height - 1));
      return 0.299 * c[0] + 0.587 * c[1] + 0.114 * c[2];
    };
    std::vector<double> edge(static_cast<std::size_t>(rect.area()));
    double edges = 0;
    for (int y = rect.y0; y < rect.y1; ++y)
      for (int x = rect.x0; x < rect.x1; ++x) {
        const double g = std::abs(luma(x + 1, y) - luma(x - 1, y)) + std::abs(luma(x, y + 1) - luma(x, y - 1));
        edge[static_cast<std::size_t>((y - rect.y0) * w + (x - rect.x0))] = g;
        edges += g;
      }
    constexpr double kUniform = 0.3;  // the share of q spread evenly: error where the frame is flat
    auto q_of = [&](std::size_t i) {
      return edges > 0 ? kUniform / area + (1 - kUniform) * edge[i] / edges : 1.0 / area;
    };
    std::mt19937_64 rng(seed);
    const double start = std::uniform_real_distribution<double>(0.0, 1.0)(rng) / rays;
    double run = 0;
    int k = 0;
    for (std::size_t i = 0; i < edge.size() && k < rays; ++i) {
      const double qi = q_of(i);
      run += qi;
      while (k < rays && start + static_cast<double>(k) / rays < run) {
        picks.push_back({{rect.x0 + static_cast<int>(i % static_cast<std::size_t>(w)),
                          rect.y0 + static_cast<int>(i / static_cast<std::size_t>(w))},
                         qi});
        ++k;
      }
    }
  }
  std::vector<ReferenceRenderer::Pixel> pixels;
  for (const Pick& pk : picks) pixels.push_back(pk.at);
  RenderParams q = p;
  q.slices = 0, q.step = 0;  // the reference's own sampling
  const auto r0 = std::chrono::steady_clock::now();
  const std::vector<glm::dvec3> ref = reference.render_pixels(input, q, pixels);
  const double rays_ms = ms_since(r0);
  // v = e / q: each an unbiased estimate of the footprint's summed squared error.
  double sum = 0, sum2 = 0;
  for (std::size_t i = 0; i < picks.size(); ++i) {
    const int r8[3] = {to8(ref[i].x), to8(ref[i].y), to8(ref[i].z)};
    const double e = squared_error(frame.pixel(pixels[i].x, pixels[i].y), r8);
    const double v = e / (picks[i].q * area);  // in units of the footprint's mean
    sum += v, sum2 += v * v;
  }
  Estimate out;
  out.rays = static_cast<int>(pixels.size());
  const double total = static_cast<double>(p.width) * p.height;
  const double n = static_cast<double>(pixels.size());
  const double mean = n > 0 ? sum / n : 0.0;
  // Every pixel checked: exact; else the mean's standard error.
  const bool exact = n >= area;
  const double var = n > 1 ? std::max(0.0, (sum2 - n * mean * mean) / (n - 1)) : 0.0;
  const double se = exact ? 0.0 : std::sqrt(var / std::max(n, 1.0));
  out.db = db_of((outside + area * mean) / total);
  out.db_low = db_of((outside + area * (mean + se)) / total);
  out.ms = ms_since(t0);
  out.rays_ms = rays_ms;
  return out;
}

int samples(int level) {
  return static_cast<int>(std::lround(8.0 * std::pow(2.0, level / 2.0)));
}

namespace {
bool slice_method(const methods::Method* m) {
  return m && (m->id == methods::Id::slices2d || m->id == methods::Id::slices3d ||
               m->id == methods::Id::shearwarp);
}
}  // namespace

Ladder ladder(const std::string& method, const Field& field) {
  const std::int64_t most = 2 * std::max({field.dims[0], field.dims[1], field.dims[2]});
  int top = 1;
  while (samples(top) <= most) ++top;
  return {top, slice_method(methods::find(method)) ? top + 2 : top};
}

void apply_level(const std::string& method, int level, const RenderInput& input,
                 RenderParams& p) {
  const methods::Method* m = methods::find(method);
  const Ladder l = ladder(method, *input.field);
  if (!m || level == l.top) return;
  if (level > l.top) {
    p.slice_factor = std::max(p.slice_factor, std::pow(2.0, level - l.top));
    return;
  }
  const Field& field = *input.field;
  // A rung classifies as slices2d's and raycast's default does, whatever the method's own: post
  // unless the scene is sharp (sample::sharp_scene). Shear-warp's pre-integration (its default,
  // for its full quality) needed twice post's planes on the embryo at 40 dB (bench_target: 91
  // planes, 199 ms, against 45 post, 68 ms).
  if (p.classification == Classification::method_default && p.mode == Mode::composite)
    p.classification =
        sample::sharp_scene(input, p) ? Classification::preintegrated : Classification::post;
  if (slice_method(m)) {
    p.slices = samples(level);
  } else if (m->id == methods::Id::raycast) {
    const Box b = render_box(field);
    const double extent =
        std::max({b.hi.x - b.lo.x, b.hi.y - b.lo.y, b.hi.z - b.lo.z}) / field.unit();
    p.step = extent / samples(level);
  }
}

Search::Start Search::start(const std::string& key) {
  const std::lock_guard lock(mutex_);
  const Class& c = classes_[key];
  const int level = std::max(c.level, c.failed + 1);
  return {level, c.met && level == c.met_level && (level == 0 || c.failed == level - 1)};
}

int Search::rays(const std::string& key, double render_ms, bool settled) {
  const std::lock_guard lock(mutex_);
  const Class& c = classes_[key];
  const int most = settled ? kSettledRays : kRays;
  if (c.ms_per_ray <= 0) return most;
  const double afford = kEstimateShare * render_ms / c.ms_per_ray;
  return static_cast<int>(std::clamp(afford, static_cast<double>(kMinRays), static_cast<double>(most)));
}

void Search::observe_rays(const std::string& key, int rays, double ms) {
  if (rays <= 0) return;
  const std::lock_guard lock(mutex_);
  Class& c = classes_[key];
  const double per = ms / rays;
  c.ms_per_ray = c.ms_per_ray > 0 ? 0.5 * (c.ms_per_ray + per) : per;
}

std::optional<int> Search::next(const std::string& key, int level, double db,
                                double target_db, const Ladder& ladder) {
  const std::lock_guard lock(mutex_);
  Class& c = classes_[key];
  c.met = db >= target_db;
  c.met_level = level;
  if (c.met) {
    if (++c.since_failed >= kForget) c.failed = -1;
    // One rung lower next time for every two rungs' worth of margin (at least one where it
    // met the target by a rung's worth), never down to a rung that failed lately.
    const double margin = db - target_db;
    const int drop = margin < kDbPerLevel ? 0 : std::max(1, static_cast<int>(margin / (2 * kDbPerLevel)));
    c.level = std::max({level - drop, c.failed + 1, 0});
    return std::nullopt;
  }
  c.since_failed = 0;
  c.failed = std::max(c.failed, level);
  if (level >= ladder.last) {
    c.level = ladder.last;
    return std::nullopt;  // not even the finest rung meets it
  }
  const int jump = std::max(1, static_cast<int>(std::ceil((target_db - db) / kDbPerLevel)));
  c.level = level < ladder.top ? std::min(level + jump, ladder.top) : level + 1;
  return c.level;
}

Drawn draw(const Methods& methods, const std::string& method, const ReferenceRenderer& reference,
           const RenderInput& input, const RenderParams& p, double target_db, Search& search) {
  Drawn d;
  const auto t0 = std::chrono::steady_clock::now();
  const bool as_asked = p.slices > 0 || p.step > 0;
  std::vector<std::string> order{method};
  if (const std::string f = methods::fallback_method(p); f != method) order.push_back(f);
  for (const std::string& m : order) {
    if (m == "reference") break;
    Renderer* r = nullptr;
    try {
      r = &methods.renderer(m);
    } catch (const UserError&) {
      continue;  // cannot run here: the next one draws it
    }
    const std::string key = methods.class_key(m);
    const Ladder rungs = ladder(m, *input.field);
    const Search::Start start = search.start(key);
    int level = as_asked ? rungs.top : std::min(start.level, rungs.last);
    d.method = m;
    for (bool settled = start.settled && !as_asked;; settled = false) {
      // A rung after a failed one starts only while the still may go on.
      std::atomic<bool> cut = d.attempts > 0 && p.cancelled && p.cancelled();
      RenderParams q = watched(p, cut);
      apply_level(m, level, input, q);
      if (!cut) d.result = r->render(input, q);
      d.stopped = cut;
      if (cut) return d;
      ++d.attempts;
      d.level = level;
      d.full_quality = as_asked || rungs.full_quality(level);
      d.estimate = estimate(reference, input, q, d.result.image,
                            search.rays(key, d.result.render_ms, settled));
      search.observe_rays(key, d.estimate.rays, d.estimate.rays_ms);
      d.total_ms = ms_since(t0);
      // Stopped while checked: the whole render is shown unchecked.
      d.checked = !cut;
      if (cut || as_asked) return d;
      // Judged by the lower bound, but never more than kGuardDb below the estimate: the edge
      // weights make the bound wide where a few pixels carry the error (the binary skeleton's
      // full quality, 53.3 dB, was judged below 50 and drawn by the reference at 37x the time).
      const double judged = std::max(d.estimate.db_low, d.estimate.db - Search::kGuardDb);
      const std::optional<int> next = search.next(key, level, judged, target_db, rungs);
      if (judged >= target_db) return d;
      if (!next) {
        // Out of rungs: a picture near the target is this method's best and is shown (its
        // estimate says how near); one far from it is wrong, and the next method draws it.
        if (judged >= target_db - kWrongDb) return d;
        break;
      }
      level = *next;
    }
  }
  // The reference is what the estimate measures against: exact by definition.
  std::atomic<bool> cut = p.cancelled && p.cancelled();
  RenderParams q = watched(p, cut);
  q.slices = 0, q.step = 0;
  if (!cut) d.result = methods.renderer("reference").render(input, q);
  ++d.attempts;
  d.stopped = cut;
  d.checked = true;
  d.estimate = Estimate{};
  d.method = "reference", d.level = 0, d.full_quality = true;
  d.total_ms = ms_since(t0);
  return d;
}

}  // namespace ivie::target
