// The chain's integration into rendering (the paper's Figure 2): volume-based evaluation with a
// per-stage LRU cache, slice-based evaluation of a range of slices, background completion.
// Trailing point operations are folded into a PointMap. Depends on: renderer/filters (chain,
// ops), renderer/core (PointMap), renderer/volume (Field).
#pragma once
#include <cstddef>
#include <cstdint>
#include <future>
#include <memory>
#include <string>
#include <vector>

#include "renderer/core/render.h"
#include "renderer/filters/chain.h"
#include "renderer/volume/volume.h"

namespace ivie::filters {

// Number of samples of a folded PointMap's table (over the field's range).
constexpr int kPointMapSamples = 4096;

struct StageTiming {
  std::size_t index = 0;  // the stage's place in the chain
  std::string op;
  double ms = 0;        // time spent computing it in this call (0 when cached or folded)
  bool cached = false;  // its whole-volume result came from the cache
  bool folded = false;  // a trailing point operation, folded into the PointMap
};

struct ChainOutput {
  // The output of the last stage evaluated on voxels: float32, or the input itself (any type)
  // when every enabled stage is a trailing point operation.
  std::shared_ptr<const Field> field;
  // The trailing point operations, to apply after interpolation (identity when none).
  PointMap point_map;
  std::vector<StageTiming> timings;
};

// The output of a range of slices [lo, hi) along `axis` of the chain's voxel stages.
struct SliceOutput {
  std::shared_ptr<const Field> slab;  // dims = the volume's, except extent hi - lo along `axis`
  int axis = 2;
  std::int64_t lo = 0, hi = 0;
  // Built from the whole output's statistics when they are known (cached), else from the
  // slab's: then `point_map_exact` is false (only matters for a trailing gamma or equalize).
  PointMap point_map;
  bool point_map_exact = true;
  std::vector<StageTiming> timings;
};

struct CacheStats {
  std::size_t entries = 0;
  std::size_t bytes = 0;
  std::size_t budget_bytes = 0;
  std::uint64_t hits = 0;          // stage results found in the cache
  std::uint64_t computations = 0;  // whole-volume stage results computed
  std::uint64_t slab_computations = 0;  // stage results computed on a slab (slice-based)
  std::uint64_t evictions = 0;
};

// Evaluates chains on fields. Thread-safe: one per server, shared by all sessions; two callers
// asking for the same stage result at once compute it once.
class ChainEvaluator {
 public:
  explicit ChainEvaluator(std::size_t cache_budget_bytes);
  ~ChainEvaluator();
  ChainEvaluator(const ChainEvaluator&) = delete;
  ChainEvaluator& operator=(const ChainEvaluator&) = delete;

  // Volume-based: every voxel stage's whole-volume result, cached under (input, stage prefix).
  // Throws UserError naming "transfer.chain[i].field" for a parameter this volume cannot take.
  ChainOutput evaluate(const Chain& chain, std::shared_ptr<const Field> input);
  // Slice-based: only slices [lo, hi) along `axis` of the chain's output, each local stage
  // computed on the slab plus the halo it needs. Stages that need their whole input (gamma or
  // equalize before a neighbourhood stage, bleach_correction) and everything before them are
  // computed volume-based (cached); so is any stage whose whole result is already cached.
  SliceOutput evaluate_slices(const Chain& chain, std::shared_ptr<const Field> input, int axis, std::int64_t lo,
                              std::int64_t hi);
  // The whole-volume result of the first `count` voxel stages (see voxel_stages()), cached.
  std::shared_ptr<const Field> evaluate_voxel_stages(const Chain& chain, std::shared_ptr<const Field> input,
                                                     std::size_t count);
  // Background completion: evaluate() on a worker thread (results land in the cache).
  std::shared_future<ChainOutput> evaluate_async(const Chain& chain, std::shared_ptr<const Field> input);

  CacheStats stats() const;
  void clear();

  struct Impl;

 private:
  std::shared_ptr<Impl> impl_;
};

// Indices of the enabled stages evaluated on voxels: all up to the last enabled stage that is not
// a point operation. The enabled stages after it are the trailing point operations, folded.
std::vector<std::size_t> voxel_stages(const Chain& chain);
std::vector<std::size_t> folded_stages(const Chain& chain);

// The float32 copy of a field (shared as is when it already is float32).
std::shared_ptr<const Field> to_float(std::shared_ptr<const Field> field);
// One stage on a whole field, no cache: the building block of ivie-filter and the tests.
std::shared_ptr<const Field> apply_stage(const Stage& stage, const Field& input, std::size_t index = 0);
// One stage's record in apply_chain(): time and the statistics of its output.
struct StageResult {
  std::size_t index = 0;
  std::string op;
  double ms = 0;
  double min = 0, max = 0, mean = 0;
};
// Every enabled stage on voxels in chain order, trailing point operations included (nothing
// folded, nothing cached): the exact float32 output ivie-filter writes. `results` (optional)
// gets one record per enabled stage.
std::shared_ptr<const Field> apply_chain(const Chain& chain, std::shared_ptr<const Field> input,
                                         std::vector<StageResult>* results = nullptr);
// |grad g| by central differences in physical units, replicate borders (float32): what the
// renderers' boundary mode needs.
std::shared_ptr<const Field> gradient_magnitude(const Field& field);
// The PointMap of point operations `ops` applied to `field`'s values (table over its range).
PointMap fold_point_ops(const std::vector<const Stage*>& ops, const Field& field);

}  // namespace ivie::filters
