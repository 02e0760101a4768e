// Sessions: one user's scene (with a version bumped on every change), its server-side settings
// and the volume it holds; 128-bit random ids, an idle timeout and a limit on their number.
// Depends on: protocol (scene), renderer/volume, nlohmann-json.
#pragma once
#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "protocol/scene.h"
#include "renderer/volume/volume.h"

namespace ivie::session {

// Per-session settings kept by the server, not by the scene: the "session" key of a POST/PATCH.
struct Settings {
  double motion_budget_ms = 33;  // frame-time budget of motion=1 frames
  bool operator==(const Settings&) const = default;
};

// Applies a "session" object to `base`; errors name the field ("session.motion_budget_ms").
Settings merge_settings(const Settings& base, const nlohmann::json& j);
nlohmann::json to_json(const Settings& s);

// A session's state at one moment: what a frame renders and what GET returns.
struct Snapshot {
  std::string id;
  protocol::Scene scene;
  std::uint64_t version = 1;
  Settings settings;
  std::shared_ptr<const Volume> volume;
  // The identity (server/auth's Identity::name) that created it: only it may use the session.
  std::string owner;
  // Per top-level scene section, the X-Ivie-Seq of the numbered patch that last set it.
  std::map<std::string, std::uint64_t> section_seq;
};

// Numbered patches (X-Ivie-Seq, docs/api.md) that may arrive out of order: removes from `patch`
// each top-level section a patch numbered after `seq` has already set, and records `seq` as the
// setter of the sections that stay.
void keep_newer_sections(nlohmann::json& patch, std::map<std::string, std::uint64_t>& section_seq,
                         std::uint64_t seq);

// A fresh 128-bit id from std::random_device, as 32 lower-case hex digits.
std::string random_id();
// Throws UserError (field "id") unless `id` has the shape random_id() makes.
void check_id(const std::string& id);

class SessionTable {
 public:
  using Clock = std::chrono::steady_clock;
  SessionTable(std::size_t max_sessions, std::chrono::milliseconds ttl);

  // Who asks: a session's owner, or nullopt for the server itself (no check).
  using Owner = std::optional<std::string>;

  // Adds a session (version 1) owned by `owner`. Throws UserError "too_many_sessions" at the
  // limit. `id` (default: a random one) must not be in use: UserError "session_exists" otherwise.
  Snapshot create(protocol::Scene scene, Settings settings, std::shared_ptr<const Volume> volume,
                  std::string id = random_id(), std::string owner = "");
  // The session's current state; counts as activity. Throws UserError "not_found" (field "id")
  // when there is no such session or `who` is not its owner (the same answer: an id is no use
  // without its owner's credential). Ids and owners are compared in constant time.
  Snapshot get(const std::string& id, const Owner& who = std::nullopt);
  // The version of the session's scene, 0 once it is gone; not activity, no owner check (the
  // server's own question: whether a frame it renders is still of the current scene).
  std::uint64_t version(const std::string& id) const;
  // Runs `change` on a copy of the state and commits it with version + 1. Changes of one session
  // are serialised; `change` may be slow (a volume load) without blocking other sessions or
  // readers. If it throws, nothing is applied. "not_found" as get().
  Snapshot update(const std::string& id, const std::function<void(Snapshot&)>& change,
                  const Owner& who = std::nullopt);
  // Ends a session. Throws UserError "not_found" as get().
  void erase(const std::string& id, const Owner& who = std::nullopt);
  // Ends the sessions idle for longer than the TTL; returns their ids.
  std::vector<std::string> expire(Clock::time_point now = Clock::now());
  std::size_t size() const;
  // Bytes the sessions' own state takes (scenes and bookkeeping; not the shared volumes).
  std::size_t bytes() const;
  std::size_t max_sessions() const { return max_; }
  std::chrono::milliseconds ttl() const { return ttl_; }

 private:
  struct Entry {
    std::mutex update_mutex;  // held through a whole update(): one change at a time
    Snapshot state;           // guarded by the table's mutex_
    Clock::time_point last_used;
  };
  // The entry of `id` owned by `who` (or any owner when nullopt); "not_found" otherwise.
  std::shared_ptr<Entry> find(const std::string& id, const Owner& who);
  std::uint64_t slot(const std::string& id) const;

  std::size_t max_;
  std::chrono::milliseconds ttl_;
  mutable std::mutex mutex_;
  // By a keyed hash of the id (server/auth): the map's comparisons see only hashes that an
  // attacker cannot predict, and the id itself is compared in constant time.
  std::map<std::uint64_t, std::shared_ptr<Entry>> sessions_;
  std::uint64_t key_[2] = {0, 0};
};

}  // namespace ivie::session
