// Every connection the HTTP server accepts, for the limits Debian's cpp-httplib 0.11.4 cannot
// apply itself: connections per client address, a total time to send a request (a client that
// trickles a byte at a time is cut off however slowly it sends), and whether a client is still
// there (a frame for a client that left is not finished). The library accepts on its listener
// thread and hands the socket to a worker we cannot see, so an accept() wrapper in this module
// registers each socket; sockets are identified by the client's address and port, which
// handlers see. Depends on: POSIX sockets, dlsym.
#pragma once
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <string>

namespace ivie::net {

struct Limits {
  std::size_t per_address = 256;  // open connections from one client address (0: no limit)
  std::size_t total = 768;        // open connections in all (the library's select() needs < 1024)
  // From accepting a connection (or answering its previous request) until its next request
  // reaches a handler: headers and body must arrive within this (0: no limit).
  std::chrono::milliseconds request_time{30000};
};

// Starts watching accepted connections with these limits (process-wide; a later call replaces
// the limits). Until it is called, accept() is only passed through.
void configure(const Limits& limits);
// The request from (address, port) has reached its handler: its read deadline stops.
void handling(const std::string& address, int port);
// Its answer has been written: the deadline for the next request starts. `close`: the answer
// says "Connection: close" though the request did not ask for it, which the library does not act
// on: the connection ends now (what the client has sent since is read and dropped first).
void answered(const std::string& address, int port, bool close = false);
// False once the client at (address, port) has closed its side or the connection is gone.
bool connected(const std::string& address, int port);
// Ends the connection after the answer being written: the rest of the request is read and
// dropped (up to `max_bytes`, while it keeps coming), the library then closes the connection.
void close_after(const std::string& address, int port, std::size_t max_bytes);

struct Stats {
  std::size_t open = 0;         // connections open now
  std::uint64_t refused = 0;    // refused at accept (per-address or total limit)
  std::uint64_t timed_out = 0;  // cut off by the request deadline
  std::uint64_t malformed = 0;  // request heads answered 400 here (the library would mis-read)
};
Stats stats();

// Sets the accept queue of the socket listening on `port` to `backlog` (the library listens with
// a fixed backlog of 5: a burst of connects is reset). False when no such socket is found.
bool raise_backlog(int port, int backlog);

}  // namespace ivie::net
