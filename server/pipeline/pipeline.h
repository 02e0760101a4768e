// A frame from a session's state: plan the quality (full for still frames, the cost model's
// choice for motion frames), evaluate the chain, render on the calling render thread's
// workspace, scale up, encode, cache and count. Depends on: server/{session,pool,frames,
// adaptive,metrics}, protocol, renderer/{imageio,reference,filters}.
#pragma once
#include <functional>
#include <memory>
#include <string>

#include "protocol/scene.h"
#include "renderer/filters/evaluator.h"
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
};

// The chain's result for one channel: the field to render and its folded point map.
struct Filtered {
  std::shared_ptr<const Field> field;
  PointMap point_map;
  std::shared_ptr<const Field> gradient;  // for Mode::boundary
  double ms = 0;                          // time the evaluation took (0 when cached)
};
// Evaluates a chain on a volume's channel (thread-safe; the filters module caches results).
using ChainRunner = std::function<Filtered(const Volume& volume, int channel, const filters::Chain& chain,
                                           bool need_gradient)>;

// The filters module's evaluator as a ChainRunner; gradients for boundary mode are kept for the
// last few chain outputs so a boundary view does not recompute them every frame.
ChainRunner evaluator_runner(std::shared_ptr<filters::ChainEvaluator> evaluator);

// The field a scene renders: its channel of the volume, checked (UserError "volume.channel").
const Field& scene_channel(const session::Snapshot& s);

class FrameService {
 public:
  FrameService(ChainRunner chain, std::size_t cache_bytes, prometheus::Registry& metrics);

  // The cache key (and so the ETag) of the frame these would render now.
  std::string key(const session::Snapshot& s, const FrameOptions& o) const;
  // The frame for `key` if it is cached.
  pool::FramePtr cached(const std::string& key);
  // Renders the frame (or takes it from the cache) on the calling render thread.
  pool::FramePtr render(pool::Workspace& ws, const session::Snapshot& s, const FrameOptions& o);
  // The chain's output for the session's scene (for histograms).
  Filtered filtered(const session::Snapshot& s) const;

  const frames::FrameCache& cache() const { return cache_; }

 private:
  struct Plan {
    RenderParams params;
    adaptive::Quality quality;
    std::string key, model_key;
  };
  Plan plan(const session::Snapshot& s, const FrameOptions& o) const;

  ChainRunner chain_;
  frames::FrameCache cache_;
  adaptive::CostModels models_;
  prometheus::Registry& metrics_;
};

// Bilinear resampling to w x h (pixel centres aligned): motion frames rendered smaller.
Image resize_bilinear(const Image& src, int w, int h);

// Counts of the field's samples in `bins` equal bins over [lo, hi] (values outside are clamped
// into the end bins).
std::vector<std::uint64_t> histogram(const Field& f, int bins, double lo, double hi);

}  // namespace ivie::pipeline
