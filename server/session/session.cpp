// Sessions: ids, settings, versioned scenes, owners, idle expiry. Depends on: protocol,
// nlohmann-json, server/auth (constant-time compare, keyed hash).
#include "server/session/session.h"

#include <algorithm>
#include <cmath>
#include <random>

#include "renderer/core/errors.h"
#include "server/auth/auth.h"

namespace ivie::session {

Settings merge_settings(const Settings& base, const nlohmann::json& j) {
  if (!j.is_object()) throw field_error("session", "must be an object");
  Settings s = base;
  for (auto it = j.begin(); it != j.end(); ++it) {
    const std::string f = "session." + it.key();
    if (it.key() != "motion_budget_ms") throw field_error(f, "unknown key");
    if (!it->is_number()) throw field_error(f, "must be a number");
    const double v = it->get<double>();
    if (!std::isfinite(v) || v < 1 || v > 10000) throw field_error(f, "must be in [1, 10000]");
    s.motion_budget_ms = v;
  }
  return s;
}

nlohmann::json to_json(const Settings& s) { return {{"motion_budget_ms", s.motion_budget_ms}}; }

void keep_newer_sections(nlohmann::json& patch, std::map<std::string, std::uint64_t>& section_seq,
                         std::uint64_t seq) {
  for (auto it = patch.begin(); it != patch.end();) {
    std::uint64_t& last = section_seq[it.key()];
    if (last > seq) {
      it = patch.erase(it);
    } else {
      last = seq;
      ++it;
    }
  }
}

std::string random_id() {
  // One random_device per thread: it may be slow to open, and ids are made on request threads.
  thread_local std::random_device rd;
  static constexpr char kHex[] = "0123456789abcdef";
  std::string id;
  for (int word = 0; word < 4; ++word) {
    const std::uint32_t r = rd();
    for (int nib = 0; nib < 8; ++nib) id += kHex[(r >> (4 * nib)) & 0xF];
  }
  return id;
}

void check_id(const std::string& id) {
  const bool ok = id.size() == 32 && std::all_of(id.begin(), id.end(), [](char c) {
                    return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
                  });
  if (!ok) throw field_error("id", "a session id is 32 lower-case hex digits");
}

SessionTable::SessionTable(std::size_t max_sessions, std::chrono::milliseconds ttl)
    : max_(max_sessions), ttl_(ttl) {
  const std::string k = auth::random_hex(16);
  key_[0] = std::stoull(k.substr(0, 16), nullptr, 16);
  key_[1] = std::stoull(k.substr(16), nullptr, 16);
}

std::uint64_t SessionTable::slot(const std::string& id) const { return auth::keyed_hash(id, key_); }

namespace {
UserError no_session() {
  // The id is not repeated: it is its owner's capability, and messages may be logged.
  return UserError("not_found", "id", "id: no such session (ended, expired or not yours)");
}
}  // namespace

Snapshot SessionTable::create(protocol::Scene scene, Settings settings,
                              std::shared_ptr<const Volume> volume, std::string id,
                              std::string owner) {
  auto e = std::make_shared<Entry>();
  e->state = Snapshot{std::move(id), std::move(scene), 1, settings, std::move(volume),
                      std::move(owner), {}};
  e->last_used = Clock::now();
  const auto key = slot(e->state.id);
  const std::lock_guard lock(mutex_);
  if (sessions_.size() >= max_)
    throw UserError("too_many_sessions", "session",
                    "the server already has " + std::to_string(max_) +
                        " sessions (--max-sessions); retry later");
  if (sessions_.count(key))
    throw UserError("session_exists", "id", "id: a session " + e->state.id + " exists already");
  sessions_[key] = e;
  return e->state;
}

std::shared_ptr<SessionTable::Entry> SessionTable::find(const std::string& id, const Owner& who) {
  check_id(id);
  const auto key = slot(id);
  const std::lock_guard lock(mutex_);
  auto it = sessions_.find(key);
  if (it == sessions_.end() || !auth::same_secret(it->second->state.id, id) ||
      (who && !auth::same_secret(it->second->state.owner, *who)))
    throw no_session();
  it->second->last_used = Clock::now();
  return it->second;
}

Snapshot SessionTable::get(const std::string& id, const Owner& who) {
  auto e = find(id, who);
  const std::lock_guard lock(mutex_);
  return e->state;
}

std::uint64_t SessionTable::version(const std::string& id) const {
  const std::lock_guard lock(mutex_);
  const auto it = sessions_.find(slot(id));
  if (it == sessions_.end() || !auth::same_secret(it->second->state.id, id)) return 0;
  return it->second->state.version;
}

Snapshot SessionTable::update(const std::string& id, const std::function<void(Snapshot&)>& change,
                              const Owner& who) {
  auto e = find(id, who);
  const std::lock_guard serial(e->update_mutex);
  Snapshot next;
  {
    const std::lock_guard lock(mutex_);
    next = e->state;
  }
  change(next);
  const std::lock_guard lock(mutex_);
  next.version = e->state.version + 1;
  next.owner = e->state.owner;  // a change never hands the session to someone else
  e->state = next;
  e->last_used = Clock::now();
  return next;
}

void SessionTable::erase(const std::string& id, const Owner& who) {
  const auto e = find(id, who);
  const std::lock_guard lock(mutex_);
  const auto it = sessions_.find(slot(id));
  if (it == sessions_.end() || it->second != e) throw no_session();
  sessions_.erase(it);
}

std::vector<std::string> SessionTable::expire(Clock::time_point now) {
  std::vector<std::string> gone;
  const std::lock_guard lock(mutex_);
  for (auto it = sessions_.begin(); it != sessions_.end();) {
    if (now - it->second->last_used > ttl_) {
      gone.push_back(it->second->state.id);
      it = sessions_.erase(it);
    } else {
      ++it;
    }
  }
  return gone;
}

std::size_t SessionTable::size() const {
  const std::lock_guard lock(mutex_);
  return sessions_.size();
}

std::size_t SessionTable::bytes() const {
  const std::lock_guard lock(mutex_);
  std::size_t n = 0;
  for (const auto& [key, e] : sessions_)
    n += sizeof(Entry) + e->state.id.size() + e->state.owner.size() + protocol::to_json(e->state.scene).dump().size();
  return n;
}

}  // namespace ivie::session
