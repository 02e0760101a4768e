// Progressive stills: a still that will take longer than about a frame is answered at once by a
// fast frame of the same view while the refined still renders in the background; a request for
// that still joins its render instead of starting another. This module keeps the refined stills
// in flight and how long each session's stills took. Depends on: server/pool.
#pragma once
#include <cstddef>
#include <deque>
#include <functional>
#include <future>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <utility>

#include "server/pool/pool.h"

namespace ivie::progressive {

class Refinements {
 public:
  // Sessions whose last still time is kept (the oldest is forgotten first).
  static constexpr std::size_t kRemembered = 256;

  // The refined still of frame `key` while it renders.
  std::optional<std::shared_future<pool::Result>> pending(const std::string& key) const;
  // Starts the refined still of `key` with `start` unless one renders already; either way its
  // future. The render calls done(key) once its frame is cached.
  std::shared_future<pool::Result> refine(
      const std::string& key, const std::function<std::shared_future<pool::Result>()>& start);
  // The refined still of `key` has finished (cached or failed): a later request renders anew or
  // finds it in the frame cache.
  void done(const std::string& key);
  std::size_t in_flight() const;

  // A still of `session` took `ms` (render, chain and encode).
  void observe(const std::string& session, double ms);
  // How long the session's last still took; nothing before its first.
  std::optional<double> expected_ms(const std::string& session) const;

 private:
  mutable std::mutex mutex_;
  std::map<std::string, std::shared_future<pool::Result>> pending_;
  std::deque<std::pair<std::string, double>> still_ms_;  // newest first
};

}  // namespace ivie::progressive
