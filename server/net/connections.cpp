// The connection registry, its accept() wrapper and the watchdog that enforces request
// deadlines. Depends on: POSIX sockets, dlsym.
#include "server/net/connections.h"

#include <arpa/inet.h>
#include <dlfcn.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <condition_variable>
#include <map>
#include <mutex>
#include <optional>
#include <string_view>
#include <thread>
#include <vector>

namespace ivie::net {

namespace {
using Clock = std::chrono::steady_clock;

struct Peer {
  std::string address;
  int port = 0;
  bool operator==(const Peer&) const = default;
};

std::optional<Peer> peer_of(int fd) {
  sockaddr_storage ss{};
  socklen_t len = sizeof ss;
  if (getpeername(fd, reinterpret_cast<sockaddr*>(&ss), &len) != 0) return std::nullopt;
  char host[INET6_ADDRSTRLEN] = "";
  int port = 0;
  if (ss.ss_family == AF_INET) {
    const auto* a = reinterpret_cast<const sockaddr_in*>(&ss);
    inet_ntop(AF_INET, &a->sin_addr, host, sizeof host);
    port = ntohs(a->sin_port);
  } else if (ss.ss_family == AF_INET6) {
    const auto* a = reinterpret_cast<const sockaddr_in6*>(&ss);
    inet_ntop(AF_INET6, &a->sin6_addr, host, sizeof host);
    port = ntohs(a->sin6_port);
  } else {
    return std::nullopt;
  }
  return Peer{host, port};
}

using Recv = ssize_t (*)(int, void*, std::size_t, int);
Recv real_recv() {
  static const Recv real = reinterpret_cast<Recv>(dlsym(RTLD_NEXT, "recv"));
  return real;
}

// Where a connection's byte stream is between requests. The library reads into a buffer of its
// own, made anew for each request, so whatever a read brings past the end of a request (the
// next pipelined one) is lost with it; recv() therefore gives it no byte past the end of the
// current request's head or body, and the next request stays in the socket for the next read.
struct Framing {
  bool passthrough = false;  // framing unknown (chunked, odd lengths, huge heads): not cut
  bool in_head = true;
  std::string head;  // the current request's head as delivered so far
  std::uint64_t body_left = 0;
  // Body bytes of an answered request that the library never read (a request refused before its
  // body, a 401 say): dropped before the next request's head, which they would otherwise start.
  std::uint64_t skip = 0;
};

// The most unread body dropped to keep a connection; beyond (an upload refused early) the
// connection is read as the library reads it, as before.
constexpr std::uint64_t kMaxSkip = std::uint64_t{1} << 20;

struct Connection {
  Peer peer;
  bool reading = true;  // between an answer (or the accept) and the next handler
  bool close_on_answer = false;
  Clock::time_point deadline;
  Framing framing;
};

// The offset just past the blank line that ends a request head in `text` (the library ends a
// head at the first line that is exactly CRLF), npos when it has not all arrived.
std::size_t head_end(std::string_view text) {
  const auto at = text.find("\n\r\n");
  return at == std::string_view::npos ? at : at + 3;
}

bool is_space_or_tab(char c) { return c == ' ' || c == '\t'; }

bool same_name(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) ==
                  std::tolower(static_cast<unsigned char>(y));
         });
}

// What a complete request head says about its framing, read as cpp-httplib 0.11.4 reads it: the
// request line (three words, a method it knows, HTTP/1.0 or 1.1), header lines ending in CRLF
// (others it skips), a body only for the methods it reads one for, Content-Length as a number.
struct Head {
  std::string error;    // what is malformed (the library would skip or mis-frame it); "" if fine
  bool framed = false;  // the body length is known: not chunked, one plain Content-Length
  std::uint64_t body = 0;
};

// The methods the library knows (any other is its 400).
constexpr std::array<std::string_view, 10> kMethods = {
    "GET", "HEAD", "POST", "PUT", "DELETE", "CONNECT", "OPTIONS", "TRACE", "PATCH", "PRI"};

Head parse_head(std::string_view head) {
  Head h;
  const auto line_end = head.find('\n');
  std::string_view line = head.substr(0, line_end + 1);
  if (line.size() < 2 || line.substr(line.size() - 2) != "\r\n" ||
      line.find('\0') != std::string_view::npos) {
    h.error = "the request line is not METHOD TARGET HTTP/1.1 followed by CRLF";
    return h;
  }
  line.remove_suffix(2);
  std::vector<std::string_view> words;  // split at spaces, as the library splits it
  for (std::size_t pos = 0; pos <= line.size();) {
    const std::size_t end = std::min(line.find(' ', pos), line.size());
    std::string_view w = line.substr(pos, end - pos);
    while (!w.empty() && is_space_or_tab(w.front())) w.remove_prefix(1);
    while (!w.empty() && is_space_or_tab(w.back())) w.remove_suffix(1);
    if (!w.empty()) words.push_back(w);
    pos = end + 1;
  }
  if (words.size() != 3 ||
      std::find(kMethods.begin(), kMethods.end(), words[0]) == kMethods.end()) {
    h.error = "the request line is not METHOD TARGET HTTP/1.1 (a method in capitals)";
    return h;
  }
  const std::string_view method = words[0];
  if (words[2] != "HTTP/1.1" && words[2] != "HTTP/1.0") {
    h.error = "the request line must end in HTTP/1.1 or HTTP/1.0";
    return h;
  }
  int lengths = 0;
  bool chunked = false;
  std::uint64_t length = 0;
  bool length_ok = true;
  for (std::size_t pos = line_end + 1; pos < head.size();) {
    const std::size_t end = std::min(head.find('\n', pos), head.size() - 1);
    std::string_view l = head.substr(pos, end + 1 - pos);
    pos = end + 1;
    if (l == "\r\n") break;
    if (l.size() < 2 || l.substr(l.size() - 2) != "\r\n") continue;  // skipped by the library
    l.remove_suffix(2);
    const auto colon = l.find(':');
    if (colon == std::string_view::npos) {
      // RFC 9112 section 5: a field line is name ":" value; the library would ignore it.
      h.error = "a header line has no colon (name: value)";
      return h;
    }
    const std::string_view name = l.substr(0, colon);
    std::string_view value = l.substr(colon + 1);
    while (!value.empty() && is_space_or_tab(value.front())) value.remove_prefix(1);
    while (!value.empty() && is_space_or_tab(value.back())) value.remove_suffix(1);
    if (same_name(name, "Transfer-Encoding")) chunked = true;
    if (same_name(name, "Content-Length")) {
      ++lengths;
      length_ok =
          !value.empty() && value.size() <= 18 &&
          std::all_of(value.begin(), value.end(), [](char c) { return c >= '0' && c <= '9'; });
      if (length_ok) length = std::stoull(std::string(value));
    }
  }
  const bool has_body = method == "POST" || method == "PUT" || method == "PATCH" ||
                        method == "PRI" || method == "DELETE";
  h.framed = !chunked && lengths <= 1 && length_ok;
  h.body = has_body && lengths == 1 ? length : 0;
  return h;
}

// What the start of a request head shows to be wrong before the rest has come: a request line
// that cannot become METHOD TARGET HTTP/1.x. A TLS handshake on the plain port (its first byte is
// 0x16) has no line end the library would wait for: it is answered at once, as nginx does.
std::string early_error(std::string_view seen) {
  const auto nl = seen.find('\n');
  if (nl != std::string_view::npos)  // the request line is whole: checked as a head without fields
    return parse_head(std::string(seen.substr(0, nl + 1)) + "\r\n").error;
  if (!seen.empty() && seen.front() == '\x16')
    return "a TLS handshake on a plain HTTP port (use http://, or TLS in a proxy in front)";
  std::string_view line = seen;
  while (!line.empty() && is_space_or_tab(line.front())) line.remove_prefix(1);
  const std::string_view word = line.substr(0, line.find(' '));
  const bool whole = word.size() < line.size();  // a space ends it
  const bool known = std::any_of(kMethods.begin(), kMethods.end(), [&](std::string_view m) {
    return whole ? m == word : m.substr(0, word.size()) == word;
  });
  if (!known || line.find('\0') != std::string_view::npos)
    return "the request line is not METHOD TARGET HTTP/1.1 (a method in capitals)";
  return "";
}

// A short JSON error answer and the end of the connection, written here because the library
// cannot be made to give it (the library's worker then closes the socket).
void answer_and_end(int fd, const char* status, const std::string& code, const std::string& message,
                    const std::string& field, const char* extra) {
  const std::string body = R"({"error":{"code":")" + code + R"(","message":")" + message +
                           R"(","field":")" + field + R"("}})";
  const std::string answer =
      std::string("HTTP/1.1 ") + status + "\r\nContent-Type: application/json\r\n" + extra +
      "Connection: close\r\nContent-Length: " + std::to_string(body.size()) + "\r\n\r\n" + body;
  (void)!send(fd, answer.data(), answer.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
  shutdown(fd, SHUT_RDWR);
}

class Registry {
 public:
  static Registry& get() {
    static Registry* r = new Registry;  // never destroyed: the wrapper may run during exit
    return *r;
  }

  void configure(const Limits& l) {
    const std::lock_guard lock(mutex_);
    limits_ = l;
    if (!watchdog_.joinable()) watchdog_ = std::thread([this] { watch(); });
  }

  void accepted(int fd) {
    const auto peer = peer_of(fd);
    std::unique_lock lock(mutex_);
    if (!limits_ || !peer) return;
    by_fd_.erase(fd);  // a closed connection's number, reused
    forget_closed();
    std::size_t same = 0;
    for (const auto& [f, c] : by_fd_) same += c.peer.address == peer->address;
    if ((limits_->per_address && same >= limits_->per_address) ||
        (limits_->total && by_fd_.size() >= limits_->total)) {
      ++stats_.refused;
      // Read while holding the lock: refused for the total unless the address is over its cap.
      const bool over_total = !(limits_->per_address && same >= limits_->per_address);
      lock.unlock();
      refuse(fd, over_total);
      return;
    }
    by_fd_[fd] = Connection{*peer, true, false, deadline_from(Clock::now()), {}};
  }

  void set_reading(const Peer& p, bool reading) {
    const std::lock_guard lock(mutex_);
    for (auto& [fd, c] : by_fd_) {
      if (!(c.peer == p)) continue;
      c.reading = reading;
      c.deadline = deadline_from(Clock::now());
      // Answered with its body (or some of it) unread: the library reads the next request now.
      if (Framing& f = c.framing; reading && !f.passthrough && !f.in_head) {
        f.skip = f.body_left;
        f.passthrough = f.body_left > kMaxSkip;
        f.in_head = true;
        f.body_left = 0;
      }
      // The answer is out: the library's next read sees the end and closes the connection.
      if (reading && c.close_on_answer) shutdown(fd, SHUT_RDWR);
    }
  }

  // The descriptor of the connection from `p`, -1 when none is registered.
  int fd_of(const Peer& p) {
    const std::lock_guard lock(mutex_);
    for (const auto& [fd, c] : by_fd_)
      if (c.peer == p) return fd;
    return -1;
  }

  bool connected(const Peer& p) {
    const int fd = fd_of(p);
    if (fd < 0) return true;  // not watched (no limits configured): assume so
    pollfd q{fd, POLLRDHUP, 0};
    return poll(&q, 1, 0) == 0 || !(q.revents & (POLLRDHUP | POLLHUP | POLLERR | POLLNVAL));
  }

  void close_after(const Peer& p, std::size_t max_bytes) {
    const int fd = fd_of(p);
    if (fd < 0) return;
    // What the client is still sending is read and dropped first (until it pauses for 100 ms or
    // max_bytes have come): closing a socket with unread input sends a reset, which can destroy
    // the answer before the client reads it.
    char scratch[16384];
    for (std::size_t n = 0; n < max_bytes;) {
      pollfd q{fd, POLLIN, 0};
      if (poll(&q, 1, 100) <= 0) break;
      const ssize_t got = real_recv()(fd, scratch, sizeof scratch, MSG_DONTWAIT);
      if (got <= 0) break;
      n += static_cast<std::size_t>(got);
    }
    // Not shut now: the library writes an answer only to a socket that still reads.
    const std::lock_guard lock(mutex_);
    if (auto it = by_fd_.find(fd); it != by_fd_.end() && it->second.peer == p)
      it->second.close_on_answer = true;
  }

  // The library's recv() on a watched connection: at most to the end of the current request's
  // head or body (see Framing). A head is checked before the library sees any of it (once it is
  // all there, or at once when its start cannot begin a request line): one the library would
  // mis-read (a header line without a colon, which it skips; a TLS handshake, on which it waits
  // for a line end) is answered 400 here and the connection ends.
  ssize_t receive(int fd, void* buf, std::size_t n, int flags) {
    Framing f;
    Peer peer;
    {
      const std::lock_guard lock(mutex_);
      const auto it = by_fd_.find(fd);
      if (it == by_fd_.end() || it->second.framing.passthrough)
        return real_recv()(fd, buf, n, flags);
      f = it->second.framing;
      peer = it->second.peer;
    }
    std::size_t give = n;
    std::optional<Head> complete;  // the head, when this read ends it
    if (!f.in_head) {
      // (Were this number now another socket, a closed connection's left over until the
      // watchdog's next round, a shorter read is all it would get.)
      give = static_cast<std::size_t>(std::min<std::uint64_t>(n, f.body_left));
    } else {
      // The registered connection, not another socket (say this process's own client) that
      // has since been given its closed descriptor's number.
      if (const auto now = peer_of(fd); !now || !(*now == peer))
        return real_recv()(fd, buf, n, flags);
      if (f.skip > 0 && !drop_unread_body(fd, f, flags)) return 0;
      // What has arrived of the head (the library reads 4 KiB at a time; a head the size of the
      // peek buffer is past the library's own limits and is left unchecked).
      thread_local std::array<char, 65536> peek;
      const ssize_t got = real_recv()(fd, peek.data(), peek.size(), flags | MSG_PEEK);
      if (got <= 0) return real_recv()(fd, buf, n, flags);
      const std::string_view seen(peek.data(), static_cast<std::size_t>(got));
      const std::string text = f.head + std::string(seen);
      const std::size_t end = head_end(text);
      if (end == std::string::npos) {
        if (const std::string why = f.head.empty() ? early_error(seen) : ""; !why.empty()) {
          refuse_malformed(fd, seen.size(), why);
          return 0;
        }
        give = std::min(n, seen.size());
      } else {
        const Head h = parse_head(text.substr(0, end));
        if (!h.error.empty() && f.head.empty()) {
          refuse_malformed(fd, end, h.error);
          return 0;  // the library sees the end of the connection and closes it
        }
        give = std::min(n, end - f.head.size());
        if (f.head.size() + give == end) complete = h;
      }
    }
    const ssize_t got = real_recv()(fd, buf, give, flags);
    if (got <= 0) return got;
    const auto k = static_cast<std::size_t>(got);
    if (!f.in_head) {
      f.body_left -= k;
      f.in_head = f.body_left == 0;
    } else if (complete && k == give) {
      f.head.clear();
      f.passthrough = !complete->framed;
      f.body_left = complete->body;
      f.in_head = f.body_left == 0;
    } else {
      f.head.append(static_cast<const char*>(buf), k);
      f.passthrough = f.head.size() > (256u << 10);  // far past what a client sends
    }
    const std::lock_guard lock(mutex_);
    if (const auto it = by_fd_.find(fd); it != by_fd_.end()) it->second.framing = std::move(f);
    return got;
  }

  Stats stats() {
    const std::lock_guard lock(mutex_);
    Stats s = stats_;
    s.open = by_fd_.size();
    return s;
  }

 private:
  Clock::time_point deadline_from(Clock::time_point now) const {
    return limits_ && limits_->request_time.count() > 0 ? now + limits_->request_time
                                                        : Clock::time_point::max();
  }

  // A short JSON 503, then the end of the connection (the library's worker then closes it).
  static void refuse(int fd, bool total) {
    answer_and_end(fd, "503 Service Unavailable", "too_many_connections",
                   std::string(total ? "the server has too many open connections"
                                     : "too many open connections from this address") +
                       "; retry later",
                   "connection", "Retry-After: 1\r\n");
  }

  // Reads and drops `f.skip` bytes (the library asked for a read: some have come), then waits
  // for the next request as long as the library would have (its keep-alive and read timeouts,
  // 5 s). False when the connection ends first; the library then sees its end.
  bool drop_unread_body(int fd, Framing& f, int flags) {
    char scratch[16384];
    while (f.skip > 0) {
      const ssize_t got = real_recv()(
          fd, scratch, static_cast<std::size_t>(std::min<std::uint64_t>(f.skip, sizeof scratch)),
          flags);
      if (got <= 0) return false;
      f.skip -= static_cast<std::uint64_t>(got);
    }
    {
      const std::lock_guard lock(mutex_);
      if (const auto it = by_fd_.find(fd); it != by_fd_.end()) it->second.framing.skip = 0;
    }
    pollfd q{fd, POLLIN, 0};
    return poll(&q, 1, 5000) > 0;
  }

  // A head the library would mis-read: read (with what else has arrived, so that closing does
  // not reset the connection before the client reads the answer), answered 400, ended.
  void refuse_malformed(int fd, std::size_t head_bytes, const std::string& why) {
    {
      const std::lock_guard lock(mutex_);
      ++stats_.malformed;
      if (const auto it = by_fd_.find(fd); it != by_fd_.end())
        it->second.framing.passthrough = true;
    }
    char scratch[16384];
    for (std::size_t n = 0; n < std::max<std::size_t>(head_bytes, 1u << 20);) {
      const ssize_t got = real_recv()(fd, scratch, sizeof scratch, MSG_DONTWAIT);
      if (got <= 0) break;
      n += static_cast<std::size_t>(got);
    }
    answer_and_end(fd, "400 Bad Request", "bad_request", "malformed HTTP request: " + why,
                   "request", "");
  }

  // Drops the connections the library has closed since. A number may have been closed (and
  // reused by another file): only the same peer on a socket is the same connection.
  void forget_closed() {
    std::erase_if(by_fd_, [](const auto& e) {
      const auto peer = peer_of(e.first);
      return !peer || !(*peer == e.second.peer);
    });
  }

  // Every quarter second: forget closed connections, cut off those past their deadline.
  void watch() {
    for (;;) {
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
      const auto now = Clock::now();
      const std::lock_guard lock(mutex_);
      forget_closed();
      for (auto it = by_fd_.begin(); it != by_fd_.end(); ++it) {
        if (it->second.reading && now > it->second.deadline) {
          shutdown(it->first, SHUT_RDWR);  // the worker's read fails and it closes the socket
          ++stats_.timed_out;
          it->second.deadline = Clock::time_point::max();
        }
      }
    }
  }

  std::mutex mutex_;
  std::optional<Limits> limits_;
  std::map<int, Connection> by_fd_;
  Stats stats_;
  std::thread watchdog_;
};
}  // namespace

void configure(const Limits& limits) { Registry::get().configure(limits); }
void handling(const std::string& address, int port) {
  Registry::get().set_reading({address, port}, false);
}
void answered(const std::string& address, int port, bool close) {
  // Drained while still marked as handling (no deadline), then shut as the answer is out.
  if (close) Registry::get().close_after({address, port}, kMaxSkip);
  Registry::get().set_reading({address, port}, true);
}
bool connected(const std::string& address, int port) {
  return Registry::get().connected({address, port});
}
void close_after(const std::string& address, int port, std::size_t max_bytes) {
  Registry::get().close_after({address, port}, max_bytes);
}
Stats stats() { return Registry::get().stats(); }

bool raise_backlog(int port, int backlog) {
  // The library keeps its socket to itself: find it among this process's descriptors.
  for (int fd = 0; fd < 1024; ++fd) {
    int listening = 0;
    socklen_t len = sizeof listening;
    if (getsockopt(fd, SOL_SOCKET, SO_ACCEPTCONN, &listening, &len) != 0 || !listening) continue;
    sockaddr_storage ss{};
    socklen_t slen = sizeof ss;
    if (getsockname(fd, reinterpret_cast<sockaddr*>(&ss), &slen) != 0) continue;
    const int p =
        ss.ss_family == AF_INET    ? ntohs(reinterpret_cast<const sockaddr_in*>(&ss)->sin_port)
        : ss.ss_family == AF_INET6 ? ntohs(reinterpret_cast<const sockaddr_in6*>(&ss)->sin6_port)
                                   : -1;
    if (p == port) return listen(fd, backlog) == 0;  // Linux: listen() again sets the backlog
  }
  return false;
}

}  // namespace ivie::net

// The process's accept() and recv(): the C library's, with the registry watching (accept) and
// framing (recv) the server's connections; other sockets are passed through. (The HTTP library
// calls both through the dynamic linker, which finds these definitions first.)
extern "C" ssize_t recv(int fd, void* buf, size_t n, int flags) {
  if (n == 0 || (flags & MSG_PEEK)) return ivie::net::real_recv()(fd, buf, n, flags);
  return ivie::net::Registry::get().receive(fd, buf, n, flags);
}

extern "C" int accept(int fd, sockaddr* address, socklen_t* length) {
  using Accept = int (*)(int, sockaddr*, socklen_t*);
  static const Accept real = reinterpret_cast<Accept>(dlsym(RTLD_NEXT, "accept"));
  const int c = real(fd, address, length);
  if (c >= 0) ivie::net::Registry::get().accepted(c);
  return c;
}
