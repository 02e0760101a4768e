// What the deployment tests share: free loopback ports for the processes they start, and a
// file's text. Depends on: POSIX sockets.
#pragma once
#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace ivie::test {

// Whether nothing listens on loopback `port` (a bind succeeds).
inline bool port_free(int port) {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  const bool ok = ::bind(s, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  ::close(s);
  return ok;
}

// A base port from `first` on (spread by the process id, so parallel tests rarely meet) with it
// and the next `count - 1` free; 0 when none is found.
inline int free_ports(int first, int count) {
  for (int base = first + (::getpid() % 200) * 40; base < 60000; base += 40) {
    bool ok = true;
    for (int p = base; p < base + count && ok; ++p) ok = port_free(p);
    if (ok) return base;
  }
  return 0;
}

// The whole text of file `p` (empty when it cannot be read).
inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream f(p);
  std::stringstream s;
  s << f.rdbuf();
  return s.str();
}

}  // namespace ivie::test
