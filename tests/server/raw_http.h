// A raw loopback HTTP client for what a client library will not send (invalid bytes in a path,
// HTTP/0.9, broken chunking, pipelining, trickling): send bytes, read what comes back within a
// deadline, split it into answers. Depends on: POSIX sockets only.
#pragma once
#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <chrono>
#include <cstdlib>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace ivie::test {

using Millis = std::chrono::milliseconds;

// A socket closed on destruction; move-only.
class Socket {
 public:
  Socket() = default;
  explicit Socket(int fd) : fd_(fd) {}
  Socket(Socket&& o) noexcept : fd_(o.fd_) { o.fd_ = -1; }
  Socket& operator=(Socket&& o) noexcept {
    std::swap(fd_, o.fd_);
    return *this;
  }
  Socket(const Socket&) = delete;
  Socket& operator=(const Socket&) = delete;
  ~Socket() {
    if (fd_ >= 0) ::close(fd_);
  }
  int fd() const { return fd_; }
  bool valid() const { return fd_ >= 0; }

 private:
  int fd_ = -1;
};

// A non-blocking socket connecting to 127.0.0.1:port (the connect may still be in progress).
inline Socket start_connect(int port) {
  Socket s(::socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK, 0));
  if (!s.valid()) return s;
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(s.fd(), reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0 &&
      errno != EINPROGRESS)
    return Socket();
  return s;
}

// Waits until `s` can be written (connected) or `deadline` passes.
inline bool wait_writable(const Socket& s, std::chrono::steady_clock::time_point deadline) {
  while (true) {
    const auto left =
        std::chrono::duration_cast<Millis>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return false;
    pollfd p{s.fd(), POLLOUT, 0};
    const int n = ::poll(&p, 1, static_cast<int>(left.count()));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) return false;
    int err = 0;
    socklen_t len = sizeof err;
    ::getsockopt(s.fd(), SOL_SOCKET, SO_ERROR, &err, &len);
    return err == 0 && (p.revents & POLLOUT);
  }
}

// Sends all of `bytes` before `deadline`; false when the peer closed or time ran out.
inline bool send_all(const Socket& s, std::string_view bytes,
                     std::chrono::steady_clock::time_point deadline) {
  while (!bytes.empty()) {
    const ssize_t n = ::send(s.fd(), bytes.data(), bytes.size(), MSG_NOSIGNAL);
    if (n > 0) {
      bytes.remove_prefix(static_cast<std::size_t>(n));
    } else if (n < 0 && (errno == EAGAIN || errno == EINTR)) {
      if (!wait_writable(s, deadline)) return false;
    } else {
      return false;
    }
  }
  return true;
}

// Reads until the peer closes, `deadline` passes, or `enough` says the bytes so far suffice.
template <class Enough>
std::string read_until(const Socket& s, std::chrono::steady_clock::time_point deadline,
                       Enough enough) {
  std::string out;
  char buf[65536];
  while (!enough(out)) {
    const auto left =
        std::chrono::duration_cast<Millis>(deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) break;
    pollfd p{s.fd(), POLLIN, 0};
    const int n = ::poll(&p, 1, static_cast<int>(left.count()));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    const ssize_t got = ::recv(s.fd(), buf, sizeof buf, 0);
    if (got > 0) {
      out.append(buf, static_cast<std::size_t>(got));
    } else if (got < 0 && (errno == EAGAIN || errno == EINTR)) {
      continue;
    } else {
      break;  // closed or reset: what came is all there is
    }
  }
  return out;
}

// Connects and sends `bytes` by `deadline`; an invalid socket when it could not connect. A server
// that closes while we still send (a refused huge header) is fine: its answer is read all the
// same.
inline Socket connect_and_send(int port, std::string_view bytes,
                               std::chrono::steady_clock::time_point deadline) {
  Socket s = start_connect(port);
  if (!s.valid() || !wait_writable(s, deadline)) return {};
  send_all(s, bytes, deadline);
  return s;
}

// Connects, sends `bytes` and returns everything read until the server closes the connection
// or `timeout` (from the start) passes.
inline std::string exchange(int port, std::string_view bytes, Millis timeout = Millis(5000)) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  const Socket s = connect_and_send(port, bytes, deadline);
  if (!s.valid()) return {};
  return read_until(s, deadline, [](const std::string&) { return false; });
}

// One HTTP answer; header names lower-case.
struct Answer {
  int status = 0;
  std::map<std::string, std::string> headers;
  std::string body;
  std::string header(const std::string& lower_name) const {
    const auto it = headers.find(lower_name);
    return it == headers.end() ? "" : it->second;
  }
};

// The answers in `raw`, in order (Content-Length and chunked bodies; otherwise to the end).
// Stops at the first thing that is not an HTTP/1.x answer.
inline std::vector<Answer> parse_answers(std::string_view raw) {
  std::vector<Answer> out;
  while (raw.rfind("HTTP/1.", 0) == 0) {
    const auto head_end = raw.find("\r\n\r\n");
    if (head_end == std::string_view::npos) break;
    const std::string_view head = raw.substr(0, head_end);
    raw.remove_prefix(head_end + 4);
    Answer a;
    const auto sp = head.find(' ');
    if (sp == std::string_view::npos) break;
    a.status = std::atoi(std::string(head.substr(sp + 1, 3)).c_str());
    std::size_t pos = head.find("\r\n");
    while (pos != std::string_view::npos && pos < head.size()) {
      const std::size_t start = pos + 2;
      const std::size_t end = std::min(head.find("\r\n", start), head.size());
      const std::string_view line = head.substr(start, end - start);
      const auto colon = line.find(':');
      if (colon != std::string_view::npos) {
        std::string name(line.substr(0, colon));
        std::transform(name.begin(), name.end(), name.begin(),
                       [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
        std::string_view value = line.substr(colon + 1);
        while (!value.empty() && value.front() == ' ') value.remove_prefix(1);
        a.headers[name] = std::string(value);
      }
      pos = end == head.size() ? std::string_view::npos : end;
    }
    if (a.header("transfer-encoding") == "chunked") {
      while (true) {
        const auto eol = raw.find("\r\n");
        if (eol == std::string_view::npos) return out;
        const std::size_t n = std::strtoul(std::string(raw.substr(0, eol)).c_str(), nullptr, 16);
        raw.remove_prefix(eol + 2);
        if (n == 0) {
          const auto trailer_end = raw.find("\r\n");
          raw.remove_prefix(trailer_end == std::string_view::npos ? raw.size() : trailer_end + 2);
          break;
        }
        a.body.append(raw.substr(0, n));
        raw.remove_prefix(std::min(raw.size(), n + 2));
      }
    } else if (a.headers.count("content-length")) {
      const std::size_t n = std::strtoul(a.header("content-length").c_str(), nullptr, 10);
      a.body = std::string(raw.substr(0, n));
      raw.remove_prefix(std::min(raw.size(), n));
    } else if (a.status != 204 && a.status != 304) {
      a.body = std::string(raw);
      raw = {};
    }
    out.push_back(std::move(a));
  }
  return out;
}

// Sends `bytes` as exchange() does and reads until the server closes the connection or `timeout`
// passes. `ms_after_first`: from the arrival of the whole first answer (by its Content-Length) to
// the end of the read, so that how long the server kept the connection is measured apart from how
// long the first answer took (a sanitizer build is slow at the second, not at the first).
struct TimedExchange {
  std::string raw;
  double ms_after_first = -1;  // -1: no whole first answer came
};
inline TimedExchange exchange_timed(int port, std::string_view bytes,
                                    Millis timeout = Millis(5000)) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  const Socket s = connect_and_send(port, bytes, deadline);
  if (!s.valid()) return {};
  const auto first_whole = [](const std::string& raw) {
    const auto head_end = raw.find("\r\n\r\n");
    if (head_end == std::string::npos) return false;
    const auto a = parse_answers(raw);
    if (a.empty() || !a[0].headers.count("content-length")) return false;
    return raw.size() >= head_end + 4 + std::strtoul(a[0].header("content-length").c_str(),
                                                     nullptr, 10);
  };
  TimedExchange out;
  out.raw = read_until(s, deadline, first_whole);
  if (!first_whole(out.raw)) return out;
  const auto t = std::chrono::steady_clock::now();
  out.raw += read_until(s, deadline, [](const std::string&) { return false; });
  out.ms_after_first =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t).count();
  return out;
}

// A request: `Host`, `Connection: close` and, with a body or for POST/PATCH, `Content-Length`
// and a JSON `Content-Type`; `extra` header lines are added as given.
inline std::string http_request(const std::string& method, const std::string& target,
                                const std::string& body = "",
                                const std::vector<std::string>& extra = {}) {
  std::string r = method + " " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n";
  for (const auto& h : extra) r += h + "\r\n";
  if (!body.empty() || method == "POST" || method == "PATCH")
    r +=
        "Content-Type: application/json\r\nContent-Length: " + std::to_string(body.size()) + "\r\n";
  return r + "\r\n" + body;
}

// `s` with bytes outside printable ASCII as \xNN, cut to `max` characters: for reports.
inline std::string printable(std::string_view s, std::size_t max = 160) {
  static const char* hex = "0123456789abcdef";
  std::string out;
  for (const char ch : s) {
    const auto c = static_cast<unsigned char>(ch);
    if (c >= 0x20 && c < 0x7F && c != '\\') {
      out += ch;
    } else if (c == '\r') {
      out += "\\r";
    } else if (c == '\n') {
      out += "\\n";
    } else {
      out += "\\x";
      out += hex[c >> 4];
      out += hex[c & 15];
    }
    if (out.size() >= max) return out + "...(" + std::to_string(s.size()) + " bytes)";
  }
  return out;
}

}  // namespace ivie::test
