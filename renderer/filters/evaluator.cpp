// Chain evaluation: planning (voxel stages vs folded point operations), the per-stage LRU
// cache with in-flight de-duplication, slab evaluation and the folded PointMap.
// Depends on: renderer/filters (chain, ops), renderer/core (PointMap), renderer/volume.
#include "renderer/filters/evaluator.h"

#include <algorithm>
#include <cassert>
#include <chrono>
#include <cmath>
#include <cstring>
#include <list>
#include <mutex>
#include <unordered_map>

#include "renderer/core/clock.h"
#include "renderer/filters/ops.h"
#include "renderer/filters/parallel.h"
#include "renderer/filters/scratch.h"

namespace ivie::filters {

using I = std::int64_t;

namespace {

// Which enabled stages run on voxels (up to the last non-point stage) and which fold.
struct Plan {
  std::vector<std::size_t> voxel;
  std::vector<std::size_t> folded;
};

Plan make_plan(const Chain& chain) {
  std::size_t end = 0;  // one past the last enabled non-point stage
  for (std::size_t i = 0; i < chain.size(); ++i)
    if (chain[i].enabled && op_kind(chain[i].op) != OpKind::point) end = i + 1;
  Plan p;
  for (std::size_t i = 0; i < chain.size(); ++i)
    if (chain[i].enabled) (i < end ? p.voxel : p.folded).push_back(i);
  return p;
}

// Cache keys: the input's id, then each voxel stage's op and normalised parameters.
std::vector<std::string> stage_keys(const Chain& chain, const Plan& plan, const Field& input) {
  std::vector<std::string> keys;
  std::string key = "field:" + std::to_string(input.id);
  for (std::size_t i : plan.voxel) {
    key += "|" + chain[i].op + chain[i].params.dump();
    keys.push_back(key);
  }
  return keys;
}

template <class T>
void convert_region(const Field& f, const Region& r, float* dst) {
  const auto s = f.samples<T>();
  for (I z = r.lo[2]; z < r.hi[2]; ++z)
    for (I y = r.lo[1]; y < r.hi[1]; ++y) {
      const T* src = s.data() + (z * f.dims[1] + y) * f.dims[0] + r.lo[0];
      for (I x = 0; x < r.extent(0); ++x) *dst++ = static_cast<float>(src[x]);
    }
}

// Writes the samples of `r` as float32, dense over r.
void extract_into(const Field& f, const Region& r, float* dst) {
  switch (f.type) {
    case SampleType::uint8: convert_region<std::uint8_t>(f, r, dst); break;
    case SampleType::uint16: convert_region<std::uint16_t>(f, r, dst); break;
    case SampleType::float32: convert_region<float>(f, r, dst); break;
  }
}

std::vector<float> extract(const Field& f, const Region& r) {
  std::vector<float> out(static_cast<std::size_t>(r.count()));
  extract_into(f, r, out.data());
  return out;
}

std::shared_ptr<const Field> float_field(const Dims& dims, const Spacing& spacing, std::vector<float>&& data) {
  Field f = make_float_field(dims, spacing);
  std::memcpy(f.bytes.data(), data.data(), data.size() * sizeof(float));
  return share_float_field(std::move(f));
}

}  // namespace

std::shared_ptr<const Field> to_float(std::shared_ptr<const Field> field) {
  if (field->type == SampleType::float32) return field;
  Field f = make_float_field(field->dims, field->spacing);
  extract_into(*field, whole_region(field->dims), f.samples_mut<float>().data());
  return share_float_field(std::move(f));
}

std::shared_ptr<const Field> apply_stage(const Stage& stage, const Field& input, std::size_t index) {
  Operator op(stage, index, input.dims, input.spacing);
  std::vector<float> converted;
  std::span<const float> in;
  if (input.type == SampleType::float32) {
    in = input.samples<float>();
  } else {
    converted = extract(input, whole_region(input.dims));
    in = converted;
  }
  if (op.needs_whole_input()) op.prepare(in);
  Field out = make_float_field(input.dims, input.spacing);
  const Region all = whole_region(input.dims);
  op.apply({in.data(), all}, all, out.samples_mut<float>().data());
  return share_float_field(std::move(out));
}

std::shared_ptr<const Field> apply_chain(const Chain& chain, std::shared_ptr<const Field> input,
                                         std::vector<StageResult>* results) {
  std::shared_ptr<const Field> current = to_float(std::move(input));
  for (std::size_t i = 0; i < chain.size(); ++i) {
    if (!chain[i].enabled) continue;
    const auto t0 = std::chrono::steady_clock::now();
    current = apply_stage(chain[i], *current, i);
    if (!results) continue;
    const auto s = current->samples<float>();
    double sum = 0;
    for (float v : s) sum += v;
    results->push_back(StageResult{i, chain[i].op, ms_since(t0), current->range[0], current->range[1],
                                   s.empty() ? 0.0 : sum / static_cast<double>(s.size())});
  }
  return current;
}

std::shared_ptr<const Field> gradient_magnitude(const Field& field) {
  Stage s;
  s.op = "gradient_magnitude";
  return apply_stage(s, field);
}

PointMap fold_point_ops(const std::vector<const Stage*>& ops, const Field& field) {
  PointMap pm;
  if (ops.empty()) return pm;
  pm.lo = field.range[0];
  pm.hi = field.range[1];
  const int n = kPointMapSamples;
  std::vector<float> values(n);
  for (int i = 0; i < n; ++i) values[static_cast<std::size_t>(i)] = static_cast<float>(pm.lo + (pm.hi - pm.lo) * i / (n - 1));
  // Statistics-driven ops (gamma, equalize) see each table sample weighted by how many voxels
  // round to it, so the table matches the same op run on the voxels.
  std::vector<double> weights;
  const bool stats = std::any_of(ops.begin(), ops.end(), [](const Stage* s) { return needs_input_statistics(s->op); });
  if (stats && pm.hi > pm.lo) {
    weights.assign(n, 0.0);
    const std::vector<float> all = extract(field, whole_region(field.dims));
    const double scale = (n - 1) / (pm.hi - pm.lo);
    for (float v : all) weights[static_cast<std::size_t>(std::lround((v - pm.lo) * scale))] += 1;
  }
  for (const Stage* s : ops) apply_point_op(*s, values, weights);
  pm.table.assign(values.begin(), values.end());
  return pm;
}

struct ChainEvaluator::Impl {
  struct Entry {
    std::shared_ptr<const Field> field;
    std::size_t bytes = 0;
    std::list<std::string>::iterator pos;
  };
  std::size_t budget;
  mutable std::mutex mutex;
  std::list<std::string> lru;  // most recently used first
  std::unordered_map<std::string, Entry> cache;
  std::unordered_map<std::string, std::shared_future<std::shared_ptr<const Field>>> inflight;
  CacheStats counters;

  explicit Impl(std::size_t b) : budget(b) {}

  std::shared_ptr<const Field> lookup_locked(const std::string& key) {
    auto it = cache.find(key);
    if (it == cache.end()) return nullptr;
    lru.splice(lru.begin(), lru, it->second.pos);
    ++counters.hits;
    return it->second.field;
  }

  void insert_locked(const std::string& key, std::shared_ptr<const Field> f) {
    const std::size_t bytes = f->bytes.size();
    if (bytes > budget || cache.count(key)) return;
    lru.push_front(key);
    cache[key] = Entry{std::move(f), bytes, lru.begin()};
    counters.bytes += bytes;
    while (counters.bytes > budget) {
      auto victim = cache.find(lru.back());
      counters.bytes -= victim->second.bytes;
      cache.erase(victim);
      lru.pop_back();
      ++counters.evictions;
    }
  }

  // The cached result under `key`, or the one being computed by another caller, or compute().
  template <class F>
  std::shared_ptr<const Field> get_or_compute(const std::string& key, F compute, bool& cached) {
    std::unique_lock lock(mutex);
    cached = true;
    if (auto f = lookup_locked(key)) return f;
    if (auto it = inflight.find(key); it != inflight.end()) {
      auto fut = it->second;
      lock.unlock();
      return fut.get();
    }
    cached = false;
    std::promise<std::shared_ptr<const Field>> promise;
    inflight.emplace(key, promise.get_future().share());
    lock.unlock();
    std::shared_ptr<const Field> result;
    try {
      result = compute();
    } catch (...) {
      lock.lock();
      inflight.erase(key);
      lock.unlock();
      promise.set_exception(std::current_exception());
      throw;
    }
    lock.lock();
    ++counters.computations;
    insert_locked(key, result);
    inflight.erase(key);
    lock.unlock();
    promise.set_value(result);
    return result;
  }

  // Index (into plan.voxel) one past the deepest stage whole result in the cache, and that result.
  std::size_t deepest_cached(const std::vector<std::string>& keys, std::shared_ptr<const Field>& field) {
    const std::lock_guard lock(mutex);
    for (std::size_t k = keys.size(); k > 0; --k)
      if (auto f = lookup_locked(keys[k - 1])) {
        field = f;
        return k;
      }
    return 0;
  }

  // Runs voxel stages [0, end) of the plan volume-based; appends their timings.
  std::shared_ptr<const Field> run_volume(const Chain& chain, const Plan& plan, const std::vector<std::string>& keys,
                                          std::shared_ptr<const Field> input, std::size_t end,
                                          std::vector<StageTiming>& timings) {
    std::shared_ptr<const Field> current = input;
    const std::size_t start = deepest_cached(std::vector<std::string>(keys.begin(), keys.begin() + static_cast<long>(end)), current);
    for (std::size_t k = 0; k < end; ++k) {
      const std::size_t i = plan.voxel[k];
      StageTiming t{i, chain[i].op, 0, true, false};
      if (k >= start) {
        const auto t0 = std::chrono::steady_clock::now();
        bool cached = false;
        const Field& in = *current;
        current = get_or_compute(keys[k], [&] { return apply_stage(chain[i], in, i); }, cached);
        t.cached = cached;
        t.ms = cached ? 0 : ms_since(t0);
      }
      timings.push_back(t);
    }
    return current;
  }

  ChainOutput evaluate(const Chain& chain, std::shared_ptr<const Field> input) {
    assert(input && "filters::ChainEvaluator::evaluate(): no input field");
    const Plan plan = make_plan(chain);
    const auto keys = stage_keys(chain, plan, *input);
    ChainOutput out;
    out.field = run_volume(chain, plan, keys, input, plan.voxel.size(), out.timings);
    out.point_map = fold(chain, plan, *out.field, out.timings);
    return out;
  }

  static PointMap fold(const Chain& chain, const Plan& plan, const Field& field, std::vector<StageTiming>& timings) {
    std::vector<const Stage*> ops;
    for (std::size_t i : plan.folded) {
      ops.push_back(&chain[i]);
      timings.push_back(StageTiming{i, chain[i].op, 0, false, true});
    }
    return fold_point_ops(ops, field);
  }

  SliceOutput evaluate_slices(const Chain& chain, std::shared_ptr<const Field> input, int axis, I lo, I hi) {
    assert(input && axis >= 0 && axis < 3 && 0 <= lo && lo < hi && hi <= input->dims[static_cast<std::size_t>(axis)] &&
           "filters::ChainEvaluator::evaluate_slices(): bad slice range");
    const Plan plan = make_plan(chain);
    const auto keys = stage_keys(chain, plan, *input);
    const Dims dims = input->dims;
    SliceOutput out;
    out.axis = axis;
    out.lo = lo;
    out.hi = hi;
    // Stages up to the last one that needs its whole input run volume-based, and so does
    // everything up to the deepest stage already cached.
    std::shared_ptr<const Field> probe;
    std::size_t start = deepest_cached(keys, probe);
    std::vector<Operator> ops;
    for (std::size_t k = 0; k < plan.voxel.size(); ++k) {
      ops.emplace_back(chain[plan.voxel[k]], plan.voxel[k], dims, input->spacing);
      if (ops.back().needs_whole_input()) start = std::max(start, k + 1);
    }
    std::shared_ptr<const Field> base = run_volume(chain, plan, keys, input, start, out.timings);
    const auto ax = static_cast<std::size_t>(axis);
    Region target = whole_region(dims);
    target.lo[ax] = lo;
    target.hi[ax] = hi;
    // Each remaining stage's output region, from the last backwards: its successor's input.
    std::vector<Region> regions(plan.voxel.size() + 1, target);
    for (std::size_t k = plan.voxel.size(); k > start; --k) regions[k - 1] = grow(regions[k], ops[k - 1].halo(), dims);
    std::vector<float> block = extract(*base, regions[start]);
    for (std::size_t k = start; k < plan.voxel.size(); ++k) {
      const auto t0 = std::chrono::steady_clock::now();
      std::vector<float> next(static_cast<std::size_t>(regions[k + 1].count()));
      ops[k].apply({block.data(), regions[k]}, regions[k + 1], next.data());
      block = std::move(next);
      out.timings.push_back(StageTiming{plan.voxel[k], chain[plan.voxel[k]].op, ms_since(t0), false, false});
      const std::lock_guard lock(mutex);
      ++counters.slab_computations;
    }
    Dims slab_dims = dims;
    slab_dims[ax] = hi - lo;
    out.slab = float_field(slab_dims, input->spacing, std::move(block));
    const bool whole_known = start == plan.voxel.size();
    const bool needs_stats = std::any_of(plan.folded.begin(), plan.folded.end(),
                                         [&](std::size_t i) { return needs_input_statistics(chain[i].op); });
    out.point_map_exact = whole_known || !needs_stats;
    out.point_map = fold(chain, plan, whole_known ? *base : *out.slab, out.timings);
    return out;
  }
};

ChainEvaluator::ChainEvaluator(std::size_t cache_budget_bytes) : impl_(std::make_shared<Impl>(cache_budget_bytes)) {}
ChainEvaluator::~ChainEvaluator() = default;

ChainOutput ChainEvaluator::evaluate(const Chain& chain, std::shared_ptr<const Field> input) {
  return impl_->evaluate(chain, std::move(input));
}

std::shared_ptr<const Field> ChainEvaluator::evaluate_voxel_stages(const Chain& chain, std::shared_ptr<const Field> input,
                                                                   std::size_t count) {
  const Plan plan = make_plan(chain);
  assert(count <= plan.voxel.size() && "filters::ChainEvaluator::evaluate_voxel_stages(): too many stages");
  std::vector<StageTiming> timings;
  const auto keys = stage_keys(chain, plan, *input);
  return impl_->run_volume(chain, plan, keys, std::move(input), count, timings);
}

std::vector<std::size_t> voxel_stages(const Chain& chain) { return make_plan(chain).voxel; }
std::vector<std::size_t> folded_stages(const Chain& chain) { return make_plan(chain).folded; }

SliceOutput ChainEvaluator::evaluate_slices(const Chain& chain, std::shared_ptr<const Field> input, int axis,
                                            std::int64_t lo, std::int64_t hi) {
  return impl_->evaluate_slices(chain, std::move(input), axis, lo, hi);
}

std::shared_future<ChainOutput> ChainEvaluator::evaluate_async(const Chain& chain, std::shared_ptr<const Field> input) {
  // The task holds the cache state itself, so it may outlive this evaluator.
  std::shared_ptr<Impl> impl = impl_;
  return std::async(std::launch::async, [impl, chain, input] { return impl->evaluate(chain, input); }).share();
}

CacheStats ChainEvaluator::stats() const {
  const std::lock_guard lock(impl_->mutex);
  CacheStats s = impl_->counters;
  s.entries = impl_->cache.size();
  s.budget_bytes = impl_->budget;
  return s;
}

void ChainEvaluator::clear() {
  const std::lock_guard lock(impl_->mutex);
  impl_->cache.clear();
  impl_->lru.clear();
  impl_->counters.bytes = 0;
}

}  // namespace ivie::filters
