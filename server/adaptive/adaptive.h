// Adaptive quality for motion frames: a cost model per (method, volume) of the whole frame
// (draw + readback + upscale + encode), fitted to measured frames, and the choice of slice count
// and render scale that meets a frame-time budget. Depends on: nothing.
#pragma once
#include <cstddef>
#include <deque>
#include <map>
#include <mutex>
#include <optional>
#include <string>

namespace ivie::adaptive {

// Least squares of t against x = slices * megapixels over the last `window` frames. A window,
// not exponential forgetting: with forgetting, one slow frame (a texture upload) far from a
// cluster of identical frames fixes the slope for ever, because both the variance and the
// covariance decay at the same rate. A single frame far above the prediction (a spike) is left
// out; two in a row are a new load and are kept.
class CostModel {
 public:
  explicit CostModel(std::size_t window = 8) : window_(window) {}
  void observe(double slices, double megapixels, double ms);
  // Predicted ms, or nothing before the first observation.
  std::optional<double> predict(double slices, double megapixels) const;
  // The fitted overhead a (ms) and cost b (ms per slice per megapixel).
  std::optional<std::pair<double, double>> coefficients() const;
  std::size_t frames() const { return points_.size(); }

 private:
  std::size_t window_;
  std::deque<std::pair<double, double>> points_;  // (x, ms), newest last
  bool last_was_spike_ = false;
};

struct Quality {
  int slices = 0;    // explicit slice count for the renderer
  double scale = 1;  // render resolution / requested resolution
};

// Resolution steps of about 1/sqrt(2) in each direction: each halves the pixel count.
inline constexpr double kScales[] = {1.0, 0.707, 0.5, 0.354, 0.25, 0.177};

// The predicted time of a whole frame of `slices` at render scale `scale`.
struct FrameCost {
  CostModel draw;              // draw time against slices * render megapixels
  double readback_per_mp = 0;  // per render megapixel
  double encode_ms = 0;        // encode of the requested size
  double upscale_ms = 0;       // bilinear scale-up to the requested size (scale < 1 only)
  double megapixels = 0;       // requested size
  // False: the frame is sent at its render size (FrameOptions::upscale), so it is encoded at that
  // size and never scaled up.
  bool upscaled = true;
  // The whole frame's predicted ms (0 for the draw before its first observation).
  double predict(int slices, double scale) const;
};

// The best quality that fits `budget_ms`: the highest resolution at which at least
// min_slices(full) slices fit, with the most slices that fit there (up to `full_slices`): fewer
// slices first, a lower resolution only when even min_slices miss the budget. The smallest scale
// with min_slices when nothing fits. Before any measurement: a quarter of the slices at full
// resolution.
Quality choose(const FrameCost& cost, double budget_ms, int full_slices);

// The smallest slice count a motion frame uses before it lowers the resolution further.
int min_slices(int full_slices);

// The models of every (method, volume) seen, the per-megapixel costs of readback (per model),
// encode (per format) and upscale, and the full slice count the renderer reported per view axis.
class CostModels {
 public:
  // A frame's measured times; `render_mp` is the render size, `out_mp` the size encoded.
  struct Measured {
    int slices = 0;
    double render_mp = 0, out_mp = 0;
    double draw_ms = 0, readback_ms = 0, upscale_ms = 0, encode_ms = 0;
  };
  void observe(const std::string& key, const std::string& format, const Measured& m);
  // Records what the renderer drew for slices = 0 (its full quality) along `axis`.
  void observe_full(const std::string& key, int axis, int slices);
  // The full slice count reported for (key, axis), else `estimate`.
  int full_slices(const std::string& key, int axis, int estimate) const;
  // The quality for a motion frame of `budget_ms` in total, with 10% kept for HTTP and jitter;
  // `upscaled`: FrameCost's.
  Quality choose(const std::string& key, const std::string& format, double budget_ms,
                 int full_slices, int width, int height, bool upscaled = true) const;

 private:
  mutable std::mutex mutex_;
  std::map<std::string, CostModel> draw_;
  std::map<std::string, double> per_mp_;  // EWMA: "readback|key", "encode|format", "upscale"
  std::map<std::string, int> full_;
};

}  // namespace ivie::adaptive
