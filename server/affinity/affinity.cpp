// Session ids that carry their owner and the balancer's routing key. Depends on: renderer/core.
#include "server/affinity/affinity.h"

#include <unistd.h>

#include <algorithm>
#include <random>

#include "renderer/core/errors.h"

namespace ivie::affinity {

namespace {
bool lower_hex(const std::string& s, std::size_t n) {
  return s.size() == n && std::all_of(s.begin(), s.end(), [](char c) {
           return (c >= '0' && c <= '9') || (c >= 'a' && c <= 'f');
         });
}

std::string random_hex(std::size_t n) {
  thread_local std::random_device rd;  // may be slow to open: one per thread
  static constexpr char kHex[] = "0123456789abcdef";
  std::string out;
  while (out.size() < n) {
    const std::uint32_t r = rd();
    for (int nib = 0; nib < 8 && out.size() < n; ++nib) out += kHex[(r >> (4 * nib)) & 0xF];
  }
  return out;
}
}  // namespace

std::string random_tag() { return random_hex(8); }

std::string default_instance_id() {
  char host[256] = {};
  if (gethostname(host, sizeof host - 1) != 0 || host[0] == '\0') host[0] = '?';
  return std::string(host) + "-" + std::to_string(getpid());
}

std::string new_session_id(const std::string& tag, const std::string& key) {
  if (key.empty()) return tag + random_hex(24);
  if (!lower_hex(key, 24))
    throw UserError("invalid_field", kKeyHeader,
                    std::string(kKeyHeader) + ": must be 24 lower-case hex digits");
  return tag + key;
}

bool made_elsewhere(const std::string& id, const std::string& tag) {
  return lower_hex(id, 32) && id.compare(0, 8, tag) != 0;
}

}  // namespace ivie::affinity
