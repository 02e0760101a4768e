// Render threads and their fair, latest-wins scheduling. Depends on: server/frames.
#include "server/pool/pool.h"

#include <algorithm>
#include <cassert>

#include "renderer/core/errors.h"

namespace ivie::pool {

AutoChoice Workspace::resolve_auto(bool) {
  throw UserError("unsupported", "render.method",
                  "render.method: auto is not available on this render thread");
}

RenderPool::RenderPool(int threads, WorkspaceFactory factory) {
  assert(threads >= 1 && "pool::RenderPool(): needs at least one thread");
  std::vector<std::future<std::string>> ready;
  resident_.assign(static_cast<std::size_t>(threads), 0);
  thread_count_ = threads;  // before any thread reads it
  for (int i = 0; i < threads; ++i) {
    std::promise<std::string> p;
    ready.push_back(p.get_future());
    threads_.emplace_back(&RenderPool::run, this, static_cast<std::size_t>(i), factory,
                          std::move(p));
  }
  try {
    for (auto& r : ready) {
      const std::string d = r.get();
      if (device_.empty()) device_ = d;
    }
  } catch (...) {
    stop();  // the threads that did start must be joined before the error leaves
    throw;
  }
}

RenderPool::~RenderPool() { stop(); }

std::shared_future<Result> RenderPool::submit(const std::string& key, Work work, bool heavy) {
  const std::lock_guard lock(mutex_);
  if (stopping_) throw UserError("unavailable", "", "the server is shutting down");
  Lane& lane = lanes_[key];
  if (lane.pending) {
    lane.pending->work = std::move(work);
    lane.pending->heavy = heavy;
    ++stats_.superseded;
    wake_.notify_all();  // a light job in place of a heavy one may start now
    return lane.pending->future;
  }
  lane.pending = std::make_unique<Job>();
  lane.pending->work = std::move(work);
  lane.pending->heavy = heavy;
  lane.pending->future = lane.pending->promise.get_future().share();
  // A running key rejoins the ring when its job ends: one job of a key at a time.
  if (!lane.running) ring_.push_back(key);
  // Every waiting thread looks: the one woken by notify_one might only see heavy jobs it may
  // not start while this light one could run.
  wake_.notify_all();
  return lane.pending->future;
}

std::deque<std::string>::iterator RenderPool::next_job() {
  const bool heavy_allowed = thread_count_ <= 1 || heavy_running_ + 1 < thread_count_;
  return std::find_if(ring_.begin(), ring_.end(), [&](const std::string& key) {
    return heavy_allowed || !lanes_.at(key).pending->heavy;
  });
}

void RenderPool::run(std::size_t index, WorkspaceFactory factory, std::promise<std::string> ready) {
  std::unique_ptr<Workspace> ws;
  try {
    ws = factory();
    ready.set_value(ws->device());
  } catch (...) {
    ready.set_exception(std::current_exception());
    return;
  }
  std::unique_lock lock(mutex_);
  for (;;) {
    auto turn = ring_.end();
    wake_.wait(lock, [&] {
      turn = next_job();
      return stopping_ || turn != ring_.end();
    });
    if (turn == ring_.end()) return;  // stopping, and nothing left that was started before stop()
    const std::string key = *turn;
    ring_.erase(turn);
    Lane& lane = lanes_.at(key);
    std::unique_ptr<Job> job = std::move(lane.pending);
    assert(job && !lane.running && "pool::run(): a ring key without a pending job");
    lane.running = true;
    ++stats_.busy;
    heavy_running_ += job->heavy ? 1 : 0;
    lock.unlock();
    try {
      job->promise.set_value(job->work(*ws));
    } catch (...) {
      job->promise.set_exception(std::current_exception());
    }
    ws->trim();
    const std::size_t resident = ws->resident_bytes();
    lock.lock();
    resident_[index] = resident;
    --stats_.busy;
    if (job->heavy) {
      --heavy_running_;
      wake_.notify_all();  // a waiting heavy job may start now
    }
    ++stats_.done;
    Lane& after = lanes_.at(key);
    after.running = false;
    if (after.pending)
      ring_.push_back(key);  // its turn comes after every other waiting key's
    else
      lanes_.erase(key);
  }
}

void RenderPool::stop() {
  {
    const std::lock_guard lock(mutex_);
    if (stopping_ && threads_.empty()) return;
    stopping_ = true;
    // Waiting jobs never started: they fail now rather than delay the shutdown.
    for (const auto& key : ring_) {
      Lane& lane = lanes_.at(key);
      lane.pending->promise.set_exception(
          std::make_exception_ptr(UserError("unavailable", "", "the server is shutting down")));
      lane.pending.reset();
    }
    ring_.clear();
  }
  wake_.notify_all();
  for (auto& t : threads_) t.join();
  threads_.clear();
}

PoolStats RenderPool::stats() const {
  const std::lock_guard lock(mutex_);
  PoolStats s = stats_;
  s.queued = ring_.size();
  s.heavy = static_cast<std::size_t>(heavy_running_);
  for (const std::size_t b : resident_) s.resident_bytes += b;
  return s;
}

double RenderPool::share(const std::string& key) const {
  const std::lock_guard lock(mutex_);
  std::size_t active = 1;  // key's own job
  for (const auto& [k, lane] : lanes_)
    if (k != key && (lane.pending || lane.running)) ++active;
  return std::min(1.0, static_cast<double>(threads_.size()) / static_cast<double>(active));
}

}  // namespace ivie::pool
