// Point-based integration (the paper's Figure 2a): the chain's output at single voxels on
// demand, each neighbourhood stage memoised in a buffer (brick by brick) so no voxel of any
// stage is computed twice. For the reference renderer. Depends on: renderer/filters
// (evaluator, ops), renderer/volume.
#pragma once
#include <atomic>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

#include "renderer/filters/evaluator.h"
#include "renderer/filters/ops.h"

namespace ivie::filters {

class PointEvaluator {
 public:
  // Stages up to the last one that needs its whole input (gamma or equalize before a
  // neighbourhood stage, bleach_correction) or is a diffusion (its reach grows with its
  // iterations) are computed volume-based by `evaluator` (and cached there); every later voxel
  // stage is memoised here in bricks of `brick`^3 voxels. `evaluator` must outlive this.
  PointEvaluator(ChainEvaluator& evaluator, const Chain& chain, std::shared_ptr<const Field> input, int brick = 8);
  PointEvaluator(const PointEvaluator&) = delete;
  PointEvaluator& operator=(const PointEvaluator&) = delete;

  // The chain's voxel-stage output at voxel (i, j, k), before the point map. Thread-safe.
  float value(std::int64_t i, std::int64_t j, std::int64_t k);
  // The trailing point operations as a PointMap; when there are any, its table spans the
  // whole output's range, which this computes once volume-based (cached by the evaluator).
  const PointMap& point_map();
  // Per memoised stage (in chain order): how many voxels it has computed so far.
  std::vector<std::int64_t> voxels_computed() const;
  const Dims& dims() const { return dims_; }

 private:
  struct Memo {
    Operator op;
    std::vector<float> values;  // the stage's output over the whole volume, valid per brick
    std::unique_ptr<std::once_flag[]> done;
    std::atomic<std::int64_t> computed{0};
    Memo(Operator o, std::size_t voxels, std::size_t bricks)
        : op(std::move(o)), values(voxels), done(new std::once_flag[bricks]) {}
  };
  void ensure(std::size_t stage, const Region& region);
  void compute_brick(std::size_t stage, std::int64_t b);

  ChainEvaluator& evaluator_;
  Chain chain_;
  std::shared_ptr<const Field> input_;
  std::shared_ptr<const Field> base_;  // float32 output of the volume-based prefix
  Dims dims_;
  std::int64_t brick_;
  Index3 bricks_{0, 0, 0};
  std::vector<std::unique_ptr<Memo>> memos_;
  std::once_flag point_map_done_;
  PointMap point_map_;
};

}  // namespace ivie::filters
