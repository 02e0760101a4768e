// Who may use the server (docs/security.md): viewer and editor tokens, the browser's session
// cookies that stand for them, constant-time comparison and keyed hashing of secrets.
// Depends on: the C++ standard library only (/dev/urandom or std::random_device).
#pragma once
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace ivie::auth {

// What a credential may do: a viewer renders and explores; an editor also uploads volumes.
enum class Role { viewer, editor };
// "viewer" or "editor".
const char* to_string(Role r);

// A token the server accepts, with its role.
struct Credential {
  std::string token;
  Role role = Role::viewer;
};

// Who a request comes from: `name` ("viewer#1", "editor#1", "open") is what sessions record and
// the log shows; it says which configured token was used, never the token itself.
struct Identity {
  std::string name;
  Role role = Role::viewer;
};

// Equal strings, in time that depends only on their lengths (never on where they differ).
bool same_secret(std::string_view a, std::string_view b);
// `bytes` random bytes from /dev/urandom (std::random_device where it cannot be read) as
// 2·bytes lower-case hex digits.
std::string random_hex(std::size_t bytes);
// A fresh 128-bit token: 32 lower-case hex digits.
inline std::string random_token() { return random_hex(16); }
// SipHash-2-4 of `data` under a 128-bit key: map keys for secrets, so that a look-up's string
// comparisons see only hashes an attacker cannot predict (they leak nothing about the secret).
std::uint64_t keyed_hash(std::string_view data, const std::uint64_t key[2]);
// True for an address that only this machine can reach: 127.0.0.0/8, ::1, "localhost".
bool loopback(const std::string& host);
// The token of an Authorization header "Bearer TOKEN": the scheme in any case, one or more
// spaces before the token (RFC 7235 section 2.1); nothing for another scheme or no token.
std::optional<std::string_view> bearer_token(std::string_view header);
// The value of cookie `name` in a Cookie header ("a=1; ivie_auth=..."), or "".
std::string cookie_value(std::string_view header, std::string_view name);
// The Set-Cookie value for a session cookie: HttpOnly, SameSite=Strict, Path=/, Max-Age; with
// `secure` (--behind-tls) also Secure. An empty `value` clears the cookie (Max-Age=0).
std::string set_cookie(std::string_view name, std::string_view value, std::chrono::seconds max_age,
                       bool secure);
// The credentials in a token file: one per line, "TOKEN" or "viewer TOKEN" (a viewer) or
// "editor TOKEN"; blank lines and lines starting with '#' are skipped. UserError naming
// --token-file when it cannot be read or a line is not one of these.
std::vector<Credential> read_token_file(const std::string& path);

// The name of the browser's session cookie.
inline constexpr const char* kCookie = "ivie_auth";

// The tokens a server accepts and the cookies it has handed out for them. Thread-safe.
class Gate {
 public:
  // `credentials` empty: an open server (everyone is the editor "open"). Cookies last
  // `cookie_ttl`; at most `max_cookies` are held (the oldest goes first).
  Gate(std::vector<Credential> credentials, std::chrono::seconds cookie_ttl,
       std::size_t max_cookies = 10000);

  // True when no credential is needed.
  bool open() const { return credentials_.empty(); }
  // The identity of `token`, compared with every configured token in constant time.
  std::optional<Identity> check_token(std::string_view token) const;
  // A new random cookie value standing for `who` until the cookie TTL has passed.
  std::string issue_cookie(const Identity& who);
  // The identity a cookie value stands for, if it is known and not expired.
  std::optional<Identity> check_cookie(std::string_view value);
  // Forgets a cookie (a log-out); unknown values are ignored.
  void revoke_cookie(std::string_view value);
  std::chrono::seconds cookie_ttl() const { return ttl_; }
  // Cookies held now (expired ones included until they are next looked at or evicted).
  std::size_t cookies() const;

 private:
  using Clock = std::chrono::steady_clock;
  struct Cookie {
    std::string value;  // compared in constant time after the hashed look-up
    Identity who;
    Clock::time_point expires;
  };
  std::vector<Credential> credentials_;
  std::vector<Identity> identities_;  // identities_[i] belongs to credentials_[i]
  std::chrono::seconds ttl_;
  std::size_t max_cookies_;
  std::uint64_t key_[2];
  mutable std::mutex mutex_;
  std::map<std::uint64_t, Cookie> cookies_;  // by keyed_hash(value)
};

}  // namespace ivie::auth
