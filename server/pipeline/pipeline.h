// A frame from a session's state: plan the quality (full for still frames, the cost model's
// choice for motion frames), evaluate the chain, render on the calling render thread's
// workspace, scale up, encode, cache and count. Depends on: server/{session,pool,frames,
// adaptive,metrics}, protocol, renderer/{imageio,reference,filters,autoselect,sample}.
#pragma once
#include <chrono>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "protocol/scene.h"
#include "renderer/autoselect/autoselect.h"
#include "renderer/filters/boundary.h"
#include "renderer/filters/evaluator.h"
#include "renderer/sample/sample.h"
#include "renderer/target/target.h"
#include "server/adaptive/adaptive.h"
#include "server/frames/frames.h"
#include "server/metrics/metrics.h"
#include "server/pool/pool.h"
#include "server/session/session.h"

namespace ivie::pipeline {

// What a frame request asks beyond the session's scene.
struct FrameOptions {
  bool motion = false;
  protocol::ImageSpec image;  // the scene's image spec with the query's overrides applied
  // True once nobody waits for the frame (its client left): the render stops early.
  std::function<bool()> abandoned;
  // The render stops after this long (then UserError "frame_timeout"); 0: no limit.
  std::chrono::milliseconds max_render{0};
  // Motion frames: the fraction of the session's motion budget the frame may take, below 1
  // while other sessions wait for the render threads (RenderPool::share): an overloaded server
  // lowers motion quality rather than each session's frame rate.
  double budget_share = 1.0;
  // False (query upscale=0): a motion frame is sent at its render size, X-Ivie-Scale of the
  // requested one, for the client to scale up: its encode then costs the render size's (at
  // 1280x800 the full size's JPEG encode took half a 16 ms budget).
  bool upscale = true;
  // The most samples a frame may take (frame_samples; the server's --max-frame-samples): a
  // request for more is refused before it takes a render thread. 0: no limit.
  double max_samples = 0;
};

// The chain's result for one channel: the field to render and its folded point map.
struct Filtered {
  std::shared_ptr<const Field> field;
  PointMap point_map;
  std::shared_ptr<const Field> gradient;  // for Mode::boundary
  double ms = 0;                          // time the evaluation took in this call (0 when cached)
  // Per chain stage (by its index in the chain): the time computing it took when it was
  // computed, even if this call found it cached; nothing for disabled stages.
  std::vector<std::optional<double>> stage_ms;
  // Slice-based (motion frames only): `field` holds only the voxel slices the frame draws.
  bool partial = false;
};
// Evaluates chains on a volume's channel (thread-safe; the filters module caches results).
struct ChainRunner {
  // The whole output.
  std::function<Filtered(const Volume& volume, int channel, const filters::Chain& chain,
                         bool need_gradient)>
      full;
  // For a motion frame of `slices` slices along `axis`: the output on only that many layers
  // (fewer where the stages' halos would make them cost more than half the whole output) while
  // the whole output is computed in the background; the field has that many layers along `axis`
  // and the volume's box. Nothing when the whole output is ready or cheap (no stage looks at
  // neighbours) or too few layers would pay. Empty: motion frames always use `full`.
  std::function<std::optional<Filtered>(const Volume& volume, int channel,
                                        const filters::Chain& chain, int axis, int slices)>
      partial;
  // Bytes the runner holds (cached chain outputs, gradients, motion slices). Empty: 0.
  std::function<std::size_t()> bytes;
  // Drops what it keeps for the sessions' next frames beyond its cache (finished background
  // outputs, gradients, motion slices): no session is open. Empty: nothing to drop.
  std::function<void()> release;
};

// The filters module's evaluator as a ChainRunner; gradients for boundary mode are kept for the
// last few chain outputs so a boundary view does not recompute them every frame.
ChainRunner evaluator_runner(std::shared_ptr<filters::ChainEvaluator> evaluator);

// The voxel slice of each of `slices` slices spread evenly over `n` voxels (first and last
// included): round(k (n-1) / (slices-1)).
std::vector<std::int64_t> slice_indices(std::int64_t n, int slices);

// The field a scene renders: its channel of the volume, checked (UserError "volume.channel").
const Field& scene_channel(const session::Snapshot& s);
// What of a scene depends on its volume, checked where the scene is set (create, PATCH, a
// stateless render) rather than failing every frame later: the channels exist and every chain
// stage's parameters fit the volume (a physical sigma of too many voxels). UserError otherwise.
void check_scene(const session::Snapshot& s);

// About how many samples a frame of the scene takes: its pixels times the samples along a ray
// (render.slices; else the box's diagonal in unit distances over render.step, or once a unit:
// about a slice per voxel layer).
double frame_samples(const session::Snapshot& s, const FrameOptions& o);
// A still over this many samples may take seconds (a 4096² frame of a 256³ volume: 7e9).
inline constexpr double kHeavySamples = 1 << 30;
// Whether a frame is a heavy job for the render pool (pool::RenderPool::submit): a still over
// kHeavySamples, or any frame of the CPU reference. Motion frames are sized to their budget.
bool heavy_frame(const session::Snapshot& s, const FrameOptions& o);
// UserError "too_costly" when frame_samples passes o.max_samples, naming render.slices or
// render.step where the scene sets them, else image.width.
void check_cost(const session::Snapshot& s, const FrameOptions& o);

// The region of a pyramid level a still needs (server/store's acquire_region for the scene's
// volume and time point); UserError when it cannot be had (over the memory budget).
using RegionSource =
    std::function<std::shared_ptr<const Volume>(const session::Snapshot&, const LevelRegion&)>;

class FrameService {
 public:
  // `auto_calibrated`: whether render.method "auto" has its calibrated choice now (the workspaces'
  // resolve_auto() says the same); a frame of "auto" is cached under that state, so that frames
  // drawn provisionally are not served once the calibration is known. None: never.
  // `regions`: where a still of a pyramid held at a coarse level gets the finer region its view
  // needs (still_region); none: every frame draws the resident level.
  FrameService(ChainRunner chain, std::size_t cache_bytes, prometheus::Registry& metrics,
               std::function<bool()> auto_calibrated = {}, RegionSource regions = {});

  // The cache key (and so the ETag) of the frame these would render now.
  std::string key(const session::Snapshot& s, const FrameOptions& o) const;
  // The frame for `key` if it is cached.
  pool::FramePtr cached(const std::string& key);
  // Renders the frame (or takes it from the cache) on the calling render thread.
  pool::FramePtr render(pool::Workspace& ws, const session::Snapshot& s, const FrameOptions& o);
  // The chain's output of entry `channel` of the scene's `channels` (without `channels`: 0, the
  // volume.channel with the transfer chain), for histograms; UserError "channel" when out of range.
  Filtered filtered(const session::Snapshot& s, int channel = 0) const;
  // The chain outputs of the channels the frame mixes (protocol::shown_channels), in order; the
  // first carries boundary mode's gradient.
  std::vector<Filtered> shown(const session::Snapshot& s) const;
  // Counts of the chain output's values in `bins` bins over mapped_range(f, map): the field's
  // samples through the folded point stages `map`, as the renderers classify them; cached per
  // (field, bins, map).
  std::vector<std::uint64_t> histogram(const Field& f, int bins, const PointMap& map = {});
  // The boundary histograms (one per pre-smoothing sigma; `sigmas` empty: options.presmooth
  // alone) of the chain's output, cached per (field, options, sigmas).
  nlohmann::json boundary_histogram(const Field& f, const filters::BoundaryOptions& options,
                                    const std::vector<double>& sigmas);

  // The slice view (CONTRACT "GET .../slice"): plane `index` along `axis` (0..2) of the shown
  // channels' chain outputs, classified by their colour maps and mixed (renderer/orthoview), encoded
  // as `format`; width/height 0 take the plane's aspect ratio. UserError "bad_query" naming
  // "index" outside the volume. In slice.cpp.
  struct Slice {
    std::vector<std::uint8_t> bytes;
    std::string content_type;
    int width = 0, height = 0;
  };
  Slice slice(const session::Snapshot& s, int axis, std::int64_t index, int width, int height,
              protocol::ImageFormat format) const;

  const frames::FrameCache& cache() const { return cache_; }
  // Bytes the chain runner holds (0 when it cannot say).
  std::size_t chain_bytes() const { return chain_.bytes ? chain_.bytes() : 0; }
  // Lets the chain runner drop what it keeps for the next frames (ChainRunner::release).
  void release_chain_state() const {
    if (chain_.release) chain_.release();
  }

 private:
  struct Plan {
    RenderParams params;
    adaptive::Quality quality;
    std::string key, model_key;
    int axis = 2;  // the axis the view looks down most (slices2d's stack)
    int full = 0;  // the renderer's full slice count along it
  };
  // For a still of a pyramid held at a coarse level (Volume::levels), the finer level's region
  // its view needs: the coarsest level whose voxels are no wider than its pixels, over what the
  // view sees of the (clipped) box with the halo of interpolation, gradients and the chains'
  // neighbourhoods, at most as many voxels as the resident level (renderer/volume's
  // region_for_view). Nothing for motion frames (they draw what is resident), volume parts, a
  // respaced volume, or chains with a stage that needs its whole input (gamma, equalize, bleach
  // correction), which a region would change.
  std::optional<LevelRegion> still_region(const session::Snapshot& s, const FrameOptions& o) const;
  // What the frame's key says of its samples: the field's id, or the region of it drawn.
  std::string field_tag(const session::Snapshot& s, const FrameOptions& o) const;
  // The frame's plan for `method` (the scene's, or what "auto" resolved to); `auto_calibrated`:
  // how "auto" resolved.
  Plan plan(const session::Snapshot& s, const FrameOptions& o, const std::string& method,
            bool auto_calibrated = false) const;

  // The last few answers of a histogram kind, newest first (a request thread asking again for
  // an unchanged field gets the answer without recomputing it).
  template <class T>
  struct Recent {
    std::mutex mutex;
    std::deque<std::pair<std::string, std::shared_ptr<const T>>> items;
    std::shared_ptr<const T> get(const std::string& key, const std::function<T()>& make);
  };

  ChainRunner chain_;
  std::function<bool()> auto_calibrated_;
  frames::FrameCache cache_;
  Recent<std::vector<std::uint64_t>> histograms_;
  Recent<nlohmann::json> boundary_;
  adaptive::CostModels models_;
  RegionSource regions_;
  autoselect::SceneChooser still_chooser_;  // "auto"'s stills: the fastest method per scene class
  target::Search search_;  // where each class of stills starts on the error target's ladder
  prometheus::Registry& metrics_;
};

// Bilinear resampling to w x h (pixel centres aligned): motion frames rendered smaller.
Image resize_bilinear(const Image& src, int w, int h);

// Counts of the field's samples in `bins` equal bins over [lo, hi] (values outside are clamped
// into the end bins).
std::vector<std::uint64_t> histogram(const Field& f, int bins, double lo, double hi,
                                     const PointMap& map = {});
// The range a histogram of the field's values through `map` spans: sample::mapped_range (the
// table's range; the field's own when `map` is the identity), by the name the server calls it.
using sample::mapped_range;

}  // namespace ivie::pipeline
