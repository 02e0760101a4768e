// Session affinity across several servers behind a balancer (docs/deploy.md): a session id is
// this process's 8-hex-digit tag followed by a 24-hex-digit routing key, the key the balancer
// hashes (it may choose it and pass it as X-Ivie-Session-Key on the create), so the create lands
// where the session's later requests go; a server asked for a session another process made
// knows its owner is gone and says session_lost. Depends on: renderer/core (errors).
#pragma once
#include <string>

namespace ivie::affinity {

// The header a balancer (or a client) sets on POST /api/v1/sessions to choose the routing key.
inline constexpr const char* kKeyHeader = "X-Ivie-Session-Key";
// The header on every answer naming the server instance that gave it.
inline constexpr const char* kServerHeader = "X-Ivie-Server";

// A fresh random tag: 8 lower-case hex digits, one per server process.
std::string random_tag();
// The default instance id: "<hostname>-<pid>" (stable for the process, distinct on one host).
std::string default_instance_id();
// The id of a new session of the process tagged `tag`: the tag, then `key` (24 lower-case hex
// digits, the X-Ivie-Session-Key header's value) or, when `key` is empty, a random key.
// A malformed key is a UserError naming the header.
std::string new_session_id(const std::string& tag, const std::string& key);
// True when `id` is a well-formed session id made by a process other than the one tagged `tag`:
// an unknown session of that shape was lost with its owner, not ended.
bool made_elsewhere(const std::string& id, const std::string& tag);

}  // namespace ivie::affinity
