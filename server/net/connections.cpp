// The connection registry, its accept() wrapper and the watchdog that enforces request
// deadlines. Depends on: POSIX sockets, dlsym.
#include "server/net/connections.h"

#include <arpa/inet.h>
#include <dlfcn.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <condition_variable>
#include <map>
#include <mutex>
#include <optional>
#include <thread>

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

struct Connection {
  Peer peer;
  bool reading = true;  // between an answer (or the accept) and the next handler
  bool close_on_answer = false;
  Clock::time_point deadline;
};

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
    by_fd_[fd] = Connection{*peer, true, false, deadline_from(Clock::now())};
  }

  void set_reading(const Peer& p, bool reading) {
    const std::lock_guard lock(mutex_);
    for (auto& [fd, c] : by_fd_) {
      if (!(c.peer == p)) continue;
      c.reading = reading;
      c.deadline = deadline_from(Clock::now());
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
      const ssize_t got = recv(fd, scratch, sizeof scratch, MSG_DONTWAIT);
      if (got <= 0) break;
      n += static_cast<std::size_t>(got);
    }
    // Not shut now: the library writes an answer only to a socket that still reads.
    const std::lock_guard lock(mutex_);
    if (auto it = by_fd_.find(fd); it != by_fd_.end() && it->second.peer == p)
      it->second.close_on_answer = true;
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
    const std::string body = std::string(R"({"error":{"code":"too_many_connections","message":")") +
                             (total ? "the server has too many open connections"
                                    : "too many open connections from this address") +
                             R"(; retry later","field":"connection"}})";
    const std::string answer =
        "HTTP/1.1 503 Service Unavailable\r\nContent-Type: application/json"
        "\r\nRetry-After: 1\r\nConnection: close\r\nContent-Length: " +
        std::to_string(body.size()) + "\r\n\r\n" + body;
    (void)!send(fd, answer.data(), answer.size(), MSG_NOSIGNAL | MSG_DONTWAIT);
    shutdown(fd, SHUT_RDWR);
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
void answered(const std::string& address, int port) {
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

// The process's accept(): the C library's, then the registry sees the new socket. (The HTTP
// library calls accept() through the dynamic linker, which finds this definition first.)
extern "C" int accept(int fd, sockaddr* address, socklen_t* length) {
  using Accept = int (*)(int, sockaddr*, socklen_t*);
  static const Accept real = reinterpret_cast<Accept>(dlsym(RTLD_NEXT, "accept"));
  const int c = real(fd, address, length);
  if (c >= 0) ivie::net::Registry::get().accepted(c);
  return c;
}
