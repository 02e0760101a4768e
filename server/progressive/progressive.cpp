#include "server/progressive/progressive.h"

#include <algorithm>

namespace ivie::progressive {

std::optional<std::shared_future<pool::Result>> Refinements::pending(const std::string& key) const {
  const std::lock_guard lock(mutex_);
  const auto it = pending_.find(key);
  if (it == pending_.end()) return std::nullopt;
  return it->second;
}

std::shared_future<pool::Result> Refinements::refine(
    const std::string& key, const std::function<std::shared_future<pool::Result>()>& start) {
  const std::lock_guard lock(mutex_);
  const auto it = pending_.find(key);
  if (it != pending_.end()) return it->second;
  // Started under the lock: done(key) from the render thread waits for the entry to exist.
  return pending_.emplace(key, start()).first->second;
}

void Refinements::done(const std::string& key) {
  const std::lock_guard lock(mutex_);
  pending_.erase(key);
}

std::size_t Refinements::in_flight() const {
  const std::lock_guard lock(mutex_);
  return pending_.size();
}

void Refinements::observe(const std::string& session, double ms) {
  const std::lock_guard lock(mutex_);
  const auto it = std::find_if(still_ms_.begin(), still_ms_.end(),
                               [&](const auto& e) { return e.first == session; });
  if (it != still_ms_.end()) still_ms_.erase(it);
  still_ms_.emplace_front(session, ms);
  if (still_ms_.size() > kRemembered) still_ms_.pop_back();
}

std::optional<double> Refinements::expected_ms(const std::string& session) const {
  const std::lock_guard lock(mutex_);
  for (const auto& [s, ms] : still_ms_)
    if (s == session) return ms;
  return std::nullopt;
}

}  // namespace ivie::progressive
