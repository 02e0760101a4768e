// Adaptive quality for motion frames: a cost model per (method, volume), time = a + b*slices*MP
// fitted to measured frames with exponential forgetting, and the choice of slice count and
// render scale that meets a frame-time budget. Depends on: nothing.
#pragma once
#include <map>
#include <mutex>
#include <optional>
#include <string>

namespace ivie::adaptive {

// Least squares of t against x = slices * megapixels, each older frame weighted by `forget`
// less than the next: it follows a changing machine load within ~1/(1-forget) frames.
class CostModel {
 public:
  explicit CostModel(double forget = 0.85) : forget_(forget) {}
  void observe(double slices, double megapixels, double ms);
  // Predicted ms, or nothing before the first observation.
  std::optional<double> predict(double slices, double megapixels) const;
  // The fitted overhead a (ms) and cost b (ms per slice per megapixel).
  std::optional<std::pair<double, double>> coefficients() const;
  double frames() const { return n_; }

 private:
  double forget_;
  double n_ = 0, sx_ = 0, sxx_ = 0, st_ = 0, sxt_ = 0;
};

struct Quality {
  int slices = 0;     // explicit slice count for the renderer
  double scale = 1;   // render resolution / requested resolution
};

// The best quality whose predicted render time fits `render_budget_ms`: as many slices as fit at
// full resolution; when fewer than `min_slices` fit, a lower resolution (scaled back up later).
// Before any measurement: a quarter of the full slices at full resolution.
Quality choose(const CostModel& model, double render_budget_ms, int full_slices, int width, int height);

// The models of every (method, volume) seen, and an encode cost per megapixel per format.
class CostModels {
 public:
  // Records a rendered frame.
  void observe_render(const std::string& key, double slices, double megapixels, double ms);
  // Records an encode.
  void observe_encode(const std::string& format, double megapixels, double ms);
  // The quality for a motion frame of `budget_ms` in total (render + encode), with a margin
  // for HTTP and jitter.
  Quality choose(const std::string& key, const std::string& format, double budget_ms, int full_slices,
                 int width, int height) const;

 private:
  mutable std::mutex mutex_;
  std::map<std::string, CostModel> render_;
  std::map<std::string, double> encode_ms_per_mp_;  // EWMA
};

}  // namespace ivie::adaptive
