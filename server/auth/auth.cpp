// Tokens, cookies and secret comparison for the server's access control (docs/security.md).
// Depends on: renderer/core (errors), /dev/urandom.
#include "server/auth/auth.h"

#include <algorithm>
#include <cctype>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>

#include "renderer/core/errors.h"

namespace ivie::auth {

namespace {

void random_bytes(unsigned char* out, std::size_t n) {
  std::ifstream urandom("/dev/urandom", std::ios::binary);
  if (urandom.read(reinterpret_cast<char*>(out), static_cast<std::streamsize>(n))) return;
  thread_local std::random_device rd;
  for (std::size_t i = 0; i < n; i += 4) {
    const std::uint32_t r = rd();
    for (std::size_t k = 0; k < 4 && i + k < n; ++k)
      out[i + k] = static_cast<unsigned char>(r >> (8 * k));
  }
}

std::uint64_t rotl(std::uint64_t x, int b) { return (x << b) | (x >> (64 - b)); }

void sip_round(std::uint64_t& v0, std::uint64_t& v1, std::uint64_t& v2, std::uint64_t& v3) {
  v0 += v1;
  v1 = rotl(v1, 13);
  v1 ^= v0;
  v0 = rotl(v0, 32);
  v2 += v3;
  v3 = rotl(v3, 16);
  v3 ^= v2;
  v0 += v3;
  v3 = rotl(v3, 21);
  v3 ^= v0;
  v2 += v1;
  v1 = rotl(v1, 17);
  v1 ^= v2;
  v2 = rotl(v2, 32);
}

std::string trim(const std::string& s) {
  const auto b = s.find_first_not_of(" \t\r");
  if (b == std::string::npos) return "";
  return s.substr(b, s.find_last_not_of(" \t\r") - b + 1);
}

// A token is printable ASCII without spaces: it travels in a header, a cookie and a URL.
bool token_text(const std::string& t) {
  return !t.empty() && std::all_of(t.begin(), t.end(), [](char c) { return c > ' ' && c < 127; });
}

}  // namespace

const char* to_string(Role r) { return r == Role::editor ? "editor" : "viewer"; }

bool same_secret(std::string_view a, std::string_view b) {
  // Every byte of the longer string is looked at whatever the contents; only the lengths (not
  // secret: tokens have a known shape) change the time taken.
  unsigned diff = a.size() == b.size() ? 0u : 1u;
  const std::size_t n = std::max(a.size(), b.size());
  for (std::size_t i = 0; i < n; ++i) {
    const auto x = static_cast<unsigned char>(i < a.size() ? a[i] : 0);
    const auto y = static_cast<unsigned char>(i < b.size() ? b[i] : 0);
    diff |= static_cast<unsigned>(x ^ y);
  }
  return diff == 0;
}

std::string random_hex(std::size_t bytes) {
  std::vector<unsigned char> raw(bytes);
  random_bytes(raw.data(), raw.size());
  static constexpr char kHex[] = "0123456789abcdef";
  std::string s;
  s.reserve(2 * bytes);
  for (const unsigned char c : raw) {
    s += kHex[c >> 4];
    s += kHex[c & 0xF];
  }
  return s;
}

std::uint64_t keyed_hash(std::string_view data, const std::uint64_t key[2]) {
  std::uint64_t v0 = 0x736f6d6570736575ULL ^ key[0], v1 = 0x646f72616e646f6dULL ^ key[1];
  std::uint64_t v2 = 0x6c7967656e657261ULL ^ key[0], v3 = 0x7465646279746573ULL ^ key[1];
  const std::size_t n = data.size();
  const auto* p = reinterpret_cast<const unsigned char*>(data.data());
  const auto word = [&](std::size_t at, std::size_t len) {
    std::uint64_t m = 0;
    for (std::size_t k = 0; k < len; ++k) m |= std::uint64_t{p[at + k]} << (8 * k);
    return m;
  };
  std::size_t at = 0;
  for (; at + 8 <= n; at += 8) {
    const std::uint64_t m = word(at, 8);
    v3 ^= m;
    sip_round(v0, v1, v2, v3);
    sip_round(v0, v1, v2, v3);
    v0 ^= m;
  }
  const std::uint64_t last = word(at, n - at) | (std::uint64_t{n & 0xff} << 56);
  v3 ^= last;
  sip_round(v0, v1, v2, v3);
  sip_round(v0, v1, v2, v3);
  v0 ^= last;
  v2 ^= 0xff;
  for (int r = 0; r < 4; ++r) sip_round(v0, v1, v2, v3);
  return v0 ^ v1 ^ v2 ^ v3;
}

bool loopback(const std::string& host) {
  if (host == "localhost" || host == "::1" || host == "[::1]") return true;
  // 127.a.b.c with decimal parts.
  if (host.rfind("127.", 0) != 0) return false;
  int parts = 0;
  std::stringstream s(host);
  for (std::string part; std::getline(s, part, '.'); ++parts) {
    if (part.empty() || part.size() > 3 ||
        !std::all_of(part.begin(), part.end(), [](char c) { return c >= '0' && c <= '9'; }) ||
        std::stoi(part) > 255)
      return false;
  }
  return parts == 4;
}

std::optional<std::string_view> bearer_token(std::string_view header) {
  constexpr std::string_view kScheme = "bearer";
  if (header.size() <= kScheme.size() || header[kScheme.size()] != ' ') return std::nullopt;
  for (std::size_t i = 0; i < kScheme.size(); ++i)
    if (std::tolower(static_cast<unsigned char>(header[i])) != kScheme[i]) return std::nullopt;
  header.remove_prefix(kScheme.size());
  while (!header.empty() && header.front() == ' ') header.remove_prefix(1);
  if (header.empty()) return std::nullopt;
  return header;
}

std::string cookie_value(std::string_view header, std::string_view name) {
  std::size_t pos = 0;
  while (pos < header.size()) {
    std::size_t end = header.find(';', pos);
    if (end == std::string_view::npos) end = header.size();
    std::string_view pair = header.substr(pos, end - pos);
    while (!pair.empty() && pair.front() == ' ') pair.remove_prefix(1);
    const auto eq = pair.find('=');
    if (eq != std::string_view::npos && pair.substr(0, eq) == name)
      return std::string(pair.substr(eq + 1));
    pos = end + 1;
  }
  return "";
}

std::string set_cookie(std::string_view name, std::string_view value, std::chrono::seconds max_age,
                       bool secure) {
  std::string c = std::string(name) + "=" + std::string(value) +
                  "; Path=/; HttpOnly; SameSite=Strict; Max-Age=" +
                  std::to_string(value.empty() ? 0 : max_age.count());
  if (secure) c += "; Secure";
  return c;
}

std::vector<Credential> read_token_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw UserError("bad_file", "--token-file", "--token-file " + path + ": cannot read it");
  std::vector<Credential> out;
  int number = 0;
  for (std::string line; std::getline(in, line);) {
    ++number;
    line = trim(line);
    if (line.empty() || line.front() == '#') continue;
    Credential c;
    const auto space = line.find_first_of(" \t");
    if (space == std::string::npos) {
      c.token = line;
    } else {
      const std::string role = line.substr(0, space);
      if (role != "viewer" && role != "editor")
        throw UserError("invalid_field", "--token-file",
                        "--token-file " + path + ": line " + std::to_string(number) +
                            " is not \"TOKEN\", \"viewer TOKEN\" or \"editor TOKEN\"");
      c.role = role == "editor" ? Role::editor : Role::viewer;
      c.token = trim(line.substr(space));
    }
    // The message names the line, never its text: that would be the token.
    if (!token_text(c.token))
      throw UserError("invalid_field", "--token-file",
                      "--token-file " + path + ": line " + std::to_string(number) +
                          ": a token is printable ASCII without spaces");
    out.push_back(std::move(c));
  }
  return out;
}

Gate::Gate(std::vector<Credential> credentials, std::chrono::seconds cookie_ttl,
           std::size_t max_cookies)
    : credentials_(std::move(credentials)), ttl_(cookie_ttl), max_cookies_(max_cookies) {
  int viewers = 0, editors = 0;
  for (const auto& c : credentials_) {
    const int n = c.role == Role::editor ? ++editors : ++viewers;
    identities_.push_back({std::string(to_string(c.role)) + "#" + std::to_string(n), c.role});
  }
  unsigned char raw[16];
  random_bytes(raw, sizeof raw);
  std::memcpy(key_, raw, sizeof key_);
}

std::optional<Identity> Gate::check_token(std::string_view token) const {
  // Every configured token is compared (no early exit): the time says nothing about which one,
  // if any, matched.
  std::optional<Identity> found;
  for (std::size_t i = 0; i < credentials_.size(); ++i)
    if (same_secret(credentials_[i].token, token) && !found) found = identities_[i];
  return found;
}

std::string Gate::issue_cookie(const Identity& who) {
  std::string value = random_hex(16);
  const std::lock_guard lock(mutex_);
  const auto now = Clock::now();
  for (auto it = cookies_.begin(); it != cookies_.end();)
    it = it->second.expires <= now ? cookies_.erase(it) : std::next(it);
  while (cookies_.size() >= max_cookies_ && !cookies_.empty()) {
    auto oldest = std::min_element(cookies_.begin(), cookies_.end(), [](auto& a, auto& b) {
      return a.second.expires < b.second.expires;
    });
    cookies_.erase(oldest);
  }
  cookies_[keyed_hash(value, key_)] = {value, who, now + ttl_};
  return value;
}

std::optional<Identity> Gate::check_cookie(std::string_view value) {
  const std::lock_guard lock(mutex_);
  const auto it = cookies_.find(keyed_hash(value, key_));
  if (it == cookies_.end() || !same_secret(it->second.value, value)) return std::nullopt;
  if (it->second.expires <= Clock::now()) {
    cookies_.erase(it);
    return std::nullopt;
  }
  return it->second.who;
}

void Gate::revoke_cookie(std::string_view value) {
  const std::lock_guard lock(mutex_);
  const auto it = cookies_.find(keyed_hash(value, key_));
  if (it != cookies_.end() && same_secret(it->second.value, value)) cookies_.erase(it);
}

std::size_t Gate::cookies() const {
  const std::lock_guard lock(mutex_);
  return cookies_.size();
}

}  // namespace ivie::auth
