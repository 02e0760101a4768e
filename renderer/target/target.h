// The error target (CONTRACT "Accuracy target", render.target_db): a still is drawn with the
// least work whose PSNR against the reference meets the target, checked on every still by a
// cheap estimate, a few hundred reference rays at the frame's own pixels, which also catches a
// method that draws the wrong picture (it is then not shown: the next method draws it).
// Each method's work is a rung of one ladder, the samples along the view depth: slices for the
// slice methods, the step for the ray caster, the method's own full quality at the top.
// Depends on: renderer/core, renderer/volume, renderer/methods, renderer/reference.
#pragma once
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>
#include <optional>
#include <string>

#include "renderer/core/render.h"
#include "renderer/reference/reference.h"
#include "renderer/volume/volume.h"

namespace ivie::target {

constexpr double kDefaultDb = 40.0;  // render.target_db's default
// What an estimate answers for a frame that matched the reference at every pixel it checked.
constexpr double kExactDb = 99.0;
// A still judged this far below the target on its method's finest rung is a wrong picture (not
// shown: the next method draws it); nearer, it is the method's best and is shown. A lit
// two-channel still of the demo in slices2d stays below 40 dB on every rung (its shading's
// gradients are the textures', the reference's the trilinear field's), where the reference would
// take seconds at the browser's size.
constexpr double kWrongDb = 10.0;

// A frame's PSNR against the reference (8-bit RGB, peak 255) estimated from `rays` reference
// rays over the volume's footprint in the image, drawn more often where the frame has edges
// and weighted back (importance sampling); the pixels outside it are compared with the
// background exactly, with no ray.
struct Estimate {
  double db = kExactDb;      // the estimate (kExactDb where nothing differed)
  double db_low = kExactDb;  // one standard error below it: what a frame is judged by
  int rays = 0;              // reference rays cast
  double ms = 0;             // time the estimate took
  double rays_ms = 0;        // of which the reference rays (what more rays would cost)
};
// `frame` is `p`'s image (p.width x p.height); `p`'s step and slices are the candidate's and are
// replaced by the reference's own. `seed` picks the jitter (the same seed, the same pixels).
Estimate estimate(const ReferenceRenderer& reference, const RenderInput& input,
                  const RenderParams& p, const Image& frame, int rays = 256,
                  std::uint64_t seed = 1);

// The ladder of one method on one field, cheapest first: rungs 0..top-1 take samples(level) =
// round(8 * 2^(level / 2)) samples along the view depth, up to twice the field's largest
// dimension (more slices than layers interpolate between them: the 64-layer fluorescence stack
// at 40 dB needed 91 slices on slices2d); rung `top` is the method's own full quality (slices 0,
// its default step, its refinement rules); the slice methods have two more, their full quality
// with twice and four times the planes (RenderParams::slice_factor: thin filaments at 128² were
// 34 dB at shear-warp's full quality).
struct Ladder {
  int top = 0;   // the method's own full quality
  int last = 0;  // the finest rung
  bool full_quality(int level) const { return level == top; }
};
Ladder ladder(const std::string& method, const Field& field);
int samples(int level);
// Sets `p` for rung `level` of `method` (the slice count of slices2d, slices3d and shearwarp;
// raycast's step over the largest extent; the reference draws its own at every rung) and, where
// the scene leaves it to the method, the classification (post unless the scene is sharp; the
// method's own from `top` on).
void apply_level(const std::string& method, int level, const RenderInput& input, RenderParams& p);

// Where each class of stills starts on the ladder, learned from the stills drawn: the rung that
// met the target last; one rung lower next time while it met the target by more than a rung's
// worth of dB, but never down to a rung that failed within the last few stills. Thread-safe.
class Search {
 public:
  static constexpr int kFirstLevel = 4;  // 32 samples: what the embryo and spheres need at 40 dB
  static constexpr double kDbPerLevel = 3.0;  // the least a rung gains (first-order error)
  static constexpr int kForget = 8;           // stills after which a failed rung may be tried again
  static constexpr int kRays = 256;           // rays of an estimate while a class is searched
  static constexpr int kSettledRays = 96;     // and once it is settled
  static constexpr int kMinRays = 48;         // the fewest an estimate casts
  static constexpr double kGuardDb = 1.0;     // the most a still is judged below its estimate
  // An estimate costs at most about this fraction of the render it checks (from the class's
  // measured cost per ray), within kMinRays..kRays: a 64² still of the lit demo renders in
  // milliseconds where 256 of its shaded reference rays take tens.
  static constexpr double kEstimateShare = 0.25;

  struct Start {
    int level = kFirstLevel;
    // The class met the target on this rung last and the rung below failed lately: the still is
    // checked by at most kSettledRays rays. Every still is judged by the estimate's lower bound,
    // but at most kGuardDb below the estimate.
    bool settled = false;
  };
  // The rays to check a still of `key` that took `render_ms` with (`settled`: Start::settled).
  int rays(const std::string& key, double render_ms, bool settled);
  // An estimate of `key` cast `rays` reference rays in `ms` (the rays alone: Estimate::rays_ms).
  void observe_rays(const std::string& key, int rays, double ms);
  // Where a still of class `key` starts.
  Start start(const std::string& key);
  // A still of `key` drawn on `level` of `ladder` was judged at `db` against `target_db`: learns,
  // and answers the rung to draw it on again where it failed (up by the dB missing, but never past
  // the full quality before it was tried); nothing where it met the target (it is shown) or failed
  // on the last rung (the method cannot).
  std::optional<int> next(const std::string& key, int level, double db, double target_db,
                          const Ladder& ladder);

 private:
  struct Class {
    int level = kFirstLevel;
    int failed = -1;       // the highest rung that failed lately
    int since_failed = 0;  // stills that met the target since
    bool met = false;      // the last still met the target on `met_level`
    int met_level = -1;
    double ms_per_ray = 0;  // what the class's estimates took per ray (0: none yet)
  };
  std::mutex mutex_;
  std::map<std::string, Class> classes_;
};

// One still drawn to a target.
struct Drawn {
  RenderResult result;
  Estimate estimate;
  std::string method;  // the method that drew it (a later one where the first failed)
  int level = 0;
  bool full_quality = true;  // drawn at the method's own full quality (its ladder's top)
  int attempts = 0;          // renders drawn (the shown one included)
  double total_ms = 0;       // every attempt and estimate
  bool stopped = false;      // p.cancelled stopped its render: nothing to show
  bool checked = false;      // `estimate` was made (false: p.cancelled stopped it; shown unchecked)
};

// What draw() needs from its caller: the renderer of a method (throws UserError where it cannot
// run here), and the class key of a method's stills.
struct Methods {
  std::function<Renderer&(const std::string& method)> renderer;
  std::function<std::string(const std::string& method)> class_key;
};
// Draws a still of `method` (any but the reference) at `target_db`: up the ladder from where
// `search` starts the class until the estimate meets it; on the method's finest rung a picture
// within kWrongDb of it is shown, one further is not, and methods::fallback_method(p) then the
// reference draw it (the reference is the target's measure: exact). Explicit work (p.slices or
// p.step set) draws one rung as asked, estimated. Stops as soon as p.cancelled says so; a render it
// did not stop is whole and shown (unchecked when the estimate was stopped).
Drawn draw(const Methods& methods, const std::string& method, const ReferenceRenderer& reference,
           const RenderInput& input, const RenderParams& p, double target_db, Search& search);

}  // namespace ivie::target
