// Point-based chain evaluation with one memo buffer per neighbourhood stage, filled brick by
// brick on demand (std::call_once per brick, so concurrent callers never compute one twice).
// Depends on: renderer/filters (evaluator, ops, parallel).
#include "renderer/filters/point_evaluator.h"

#include <algorithm>
#include <cassert>

#include "renderer/filters/parallel.h"

namespace ivie::filters {

using I = std::int64_t;

PointEvaluator::PointEvaluator(ChainEvaluator& evaluator, const Chain& chain, std::shared_ptr<const Field> input,
                               int brick)
    : evaluator_(evaluator), chain_(chain), input_(std::move(input)), dims_(input_->dims), brick_(brick) {
  assert(brick > 0 && "filters::PointEvaluator::PointEvaluator(): brick must be positive");
  const auto stages = voxel_stages(chain_);
  std::vector<Operator> ops;
  std::size_t prefix = 0;
  for (std::size_t k = 0; k < stages.size(); ++k) {
    ops.emplace_back(chain_[stages[k]], stages[k], dims_, input_->spacing);
    if (ops.back().needs_whole_input() || ops.back().op() == "diffusion") prefix = k + 1;
  }
  base_ = to_float(evaluator_.evaluate_voxel_stages(chain_, input_, prefix));
  for (std::size_t a = 0; a < 3; ++a) bricks_[a] = (dims_[a] + brick_ - 1) / brick_;
  const auto voxels = static_cast<std::size_t>(dims_[0] * dims_[1] * dims_[2]);
  const auto nbricks = static_cast<std::size_t>(bricks_[0] * bricks_[1] * bricks_[2]);
  for (std::size_t k = prefix; k < ops.size(); ++k) memos_.push_back(std::make_unique<Memo>(ops[k], voxels, nbricks));
}

void PointEvaluator::compute_brick(std::size_t stage, I b) {
  Memo& m = *memos_[stage];
  const I bx = b % bricks_[0], by = (b / bricks_[0]) % bricks_[1], bz = b / (bricks_[0] * bricks_[1]);
  Region out;
  out.lo = {bx * brick_, by * brick_, bz * brick_};
  for (std::size_t a = 0; a < 3; ++a) out.hi[a] = std::min(out.lo[a] + brick_, dims_[a]);
  const Region in = grow(out, m.op.halo(), dims_);
  // The previous stage's buffer (or the base field) covers the whole volume once `in` is filled.
  const float* src = base_->samples<float>().data();
  if (stage > 0) {
    ensure(stage - 1, in);
    src = memos_[stage - 1]->values.data();
  }
  std::vector<float> dst(static_cast<std::size_t>(out.count()));
  {
    const SerialScope serial;  // bricks are small; the caller's own threads give the parallelism
    m.op.apply({src, whole_region(dims_)}, out, dst.data());
  }
  const float* d = dst.data();
  for (I z = out.lo[2]; z < out.hi[2]; ++z)
    for (I y = out.lo[1]; y < out.hi[1]; ++y, d += out.extent(0))
      std::copy(d, d + out.extent(0), m.values.begin() + (z * dims_[1] + y) * dims_[0] + out.lo[0]);
  m.computed += out.count();
}

void PointEvaluator::ensure(std::size_t stage, const Region& region) {
  Memo& m = *memos_[stage];
  for (I bz = region.lo[2] / brick_; bz <= (region.hi[2] - 1) / brick_; ++bz)
    for (I by = region.lo[1] / brick_; by <= (region.hi[1] - 1) / brick_; ++by)
      for (I bx = region.lo[0] / brick_; bx <= (region.hi[0] - 1) / brick_; ++bx) {
        const I b = (bz * bricks_[1] + by) * bricks_[0] + bx;
        std::call_once(m.done[static_cast<std::size_t>(b)], [&] { compute_brick(stage, b); });
      }
}

float PointEvaluator::value(I i, I j, I k) {
  assert(i >= 0 && j >= 0 && k >= 0 && i < dims_[0] && j < dims_[1] && k < dims_[2] &&
         "filters::PointEvaluator::value(): voxel outside the volume");
  const auto idx = static_cast<std::size_t>((k * dims_[1] + j) * dims_[0] + i);
  if (memos_.empty()) return base_->samples<float>()[idx];
  ensure(memos_.size() - 1, Region{{i, j, k}, {i + 1, j + 1, k + 1}});
  return memos_.back()->values[idx];
}

const PointMap& PointEvaluator::point_map() {
  std::call_once(point_map_done_, [&] {
    if (!folded_stages(chain_).empty()) point_map_ = evaluator_.evaluate(chain_, input_).point_map;
  });
  return point_map_;
}

std::vector<I> PointEvaluator::voxels_computed() const {
  std::vector<I> out;
  for (const auto& m : memos_) out.push_back(m->computed.load());
  return out;
}

}  // namespace ivie::filters
