// The scale-out claims of docs/deploy.md, on loopback: deploy/cluster.sh starts nginx and three
// real ivie-servers; sessions stick to one server (X-Ivie-Server), a killed server costs only
// its own sessions (a prompt JSON session_lost, never a hang) and ivie-load makes a lost session
// again from the scene it holds; hostile clients (bytes that are not UTF-8, pipelining, a huge
// header, trickling and cut-off requests) get an answer or are cut off, and nothing falls over.
// Skips where nginx is not installed.
// Depends on: deploy/cluster.sh, deploy/nginx/ivie.conf, nginx, ivie-server, ivie-load,
// cpp-httplib.
#include <gtest/gtest.h>
#include <httplib.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "loopback.h"

using nlohmann::json;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

bool alive(int pid) { return ::kill(pid, 0) == 0; }

class Cluster : public ::testing::Test {
 protected:
  void SetUp() override {
    if (std::system("command -v nginx >/dev/null 2>&1") != 0)
      GTEST_SKIP() << "nginx is not installed (deploy/install-deps.sh installs it)";
    dir_ = fs::temp_directory_path() / ("ivie_cluster_test_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
    port_ = ivie::test::free_ports(20000, 4);  // nginx, then the servers
    ASSERT_GT(port_, 0);
    const int code = script("up 3 " + std::to_string(port_), dir_ / "up.out");
    ASSERT_EQ(code, 0) << ivie::test::slurp(dir_ / "up.out") << ivie::test::slurp(dir_ / "up.err");
    std::istringstream lines(ivie::test::slurp(dir_ / "up.out"));
    for (std::string line; std::getline(lines, line);) {
      const json j = json::parse(line);
      if (j["role"] == "server") servers_[j["id"].get<std::string>()] = j;
      if (j["role"] == "nginx") nginx_ = j;
    }
    ASSERT_EQ(servers_.size(), 3u);
    ASSERT_EQ(nginx_["port"], port_);
    up_ = true;
  }
  void TearDown() override {
    if (up_) {
      EXPECT_EQ(script("down", dir_ / "down.out"), 0);
      for (const auto& [id, s] : servers_) EXPECT_FALSE(alive(s["pid"])) << id;
    }
    if (!dir_.empty()) fs::remove_all(dir_);
  }

  // Runs deploy/cluster.sh with `args`, its state in the test's folder, this build's binaries.
  int script(const std::string& args, const fs::path& out) const {
    const std::string cmd = "IVIE_BUILD=" + std::string(IVIE_BUILD_DIR) +
                            " IVIE_CLUSTER_DIR=" + (dir_ / "state").string() + " " +
                            IVIE_SOURCE_ROOT + "/deploy/cluster.sh " + args + " >" + out.string() +
                            " 2>" + fs::path(out).replace_extension(".err").string();
    const int status = std::system(cmd.c_str());
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }

  httplib::Client client() const {
    httplib::Client c("127.0.0.1", port_);
    c.set_connection_timeout(5, 0);
    c.set_read_timeout(60, 0);  // a generous bound: a hang fails the test instead of blocking it
    return c;
  }

  // A new session through nginx; returns {id, server that made it}.
  std::pair<std::string, std::string> create(httplib::Client& c) const {
    // One channel with a colour map (a multi-channel default needs a multi-channel method).
    const json scene = {{"volume", {{"path", "demo"}}},
                        {"transfer", {{"colormap", {{300, 0, 0, 0, 0}, {4000, 1, 1, 1, 0.5}}}}},
                        {"image", {{"width", 64}, {"height", 64}}}};
    auto r = c.Post("/api/v1/sessions", scene.dump(), "application/json");
    if (!r || r->status != 201) {
      ADD_FAILURE() << "create: " << (r ? r->body : httplib::to_string(r.error()));
      return {};
    }
    return {json::parse(r->body)["id"], r->get_header_value("X-Ivie-Server")};
  }

  fs::path dir_;
  int port_ = 0;
  bool up_ = false;
  std::map<std::string, json> servers_;
  json nginx_;
};

TEST_F(Cluster, AffinityLossAndRecovery) {
  httplib::Client c = client();
  // Through nginx: the web client and /healthz.
  auto health = c.Get("/healthz");
  ASSERT_TRUE(health && health->status == 200);
  EXPECT_TRUE(servers_.count(health->get_header_value("X-Ivie-Server")));
  auto index = c.Get("/");
  ASSERT_TRUE(index && index->status == 200);

  // Affinity: every request of a session is answered by the server that made it. 12 random keys
  // over 3 servers: all on one server has probability 3^-11.
  std::vector<std::pair<std::string, std::string>> sessions;
  for (int i = 0; i < 12; ++i) sessions.push_back(create(c));
  std::set<std::string> used;
  for (const auto& [id, server] : sessions) {
    ASSERT_TRUE(servers_.count(server)) << server;
    used.insert(server);
    const std::string path = "/api/v1/sessions/" + id;
    auto g = c.Get(path);
    auto p = c.Patch(path, R"({"camera":{"azimuth_deg":40}})", "application/json");
    auto f = c.Get(path + "/frame");
    ASSERT_TRUE(g && p && f);
    EXPECT_EQ(g->status, 200);
    EXPECT_EQ(p->status, 200);
    EXPECT_EQ(f->status, 200) << f->body;
    for (const auto* r : {&g, &p, &f}) EXPECT_EQ((*r)->get_header_value("X-Ivie-Server"), server);
  }
  EXPECT_GT(used.size(), 1u);

  // Kill the server of the first session outright (SIGKILL: no goodbye).
  const std::string victim = sessions[0].second;
  const int victim_pid = servers_[victim]["pid"];
  ASSERT_EQ(::kill(victim_pid, SIGKILL), 0);
  for (int i = 0; i < 100 && alive(victim_pid); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  for (const auto& [id, server] : sessions) {
    const auto t0 = Clock::now();
    auto f = c.Get("/api/v1/sessions/" + id + "/frame");
    const double s = std::chrono::duration<double>(Clock::now() - t0).count();
    ASSERT_TRUE(f) << httplib::to_string(f.error());
    if (server == victim) {
      // Its sessions: a clear JSON error, promptly. 10 s: nginx's connect to a dead loopback
      // port is refused at once; the bound only has to tell "answered" from "hung".
      EXPECT_TRUE(f->status == 502 || f->status == 503) << f->status << " " << f->body;
      const json j = json::parse(f->body, nullptr, false);
      ASSERT_TRUE(j.is_object()) << f->body;
      EXPECT_EQ(j["error"]["code"], "session_lost") << f->body;
      EXPECT_LT(s, 10.0);
    } else {
      // The others: untouched, still on their server.
      EXPECT_EQ(f->status, 200) << f->body;
      EXPECT_EQ(f->get_header_value("X-Ivie-Server"), server);
    }
  }
  // New sessions land on the living servers and keep their affinity.
  std::vector<std::string> fresh;
  for (int i = 0; i < 4; ++i) {
    const auto [id, server] = create(c);
    fresh.push_back(id);
    EXPECT_NE(server, victim);
    auto f = c.Get("/api/v1/sessions/" + id + "/frame");
    ASSERT_TRUE(f);
    EXPECT_EQ(f->status, 200) << f->body;
    EXPECT_EQ(f->get_header_value("X-Ivie-Server"), server);
  }

  // Only ivie-load's sessions from here on (the survivors' counts below are its own).
  for (const auto& [id, server] : sessions) {
    if (server != victim) {
      EXPECT_EQ(c.Delete("/api/v1/sessions/" + id)->status, 204);
    }
  }
  for (const auto& id : fresh) EXPECT_EQ(c.Delete("/api/v1/sessions/" + id)->status, 204);

  // ivie-load through nginx; once it runs, the living server holding most of its sessions dies. Its
  // users get session_lost and make their sessions again from the scenes they hold.
  const fs::path report = dir_ / "load.json";
  std::thread load([&] {
    const std::string cmd = std::string(IVIE_LOAD_EXE) +
                            " --url http://127.0.0.1:" + std::to_string(port_) +
                            " --sessions 6 --duration 6 --size 64x64 --motion-rate 10 --json " +
                            report.string() + " >" + (dir_ / "load.out").string() + " 2>&1";
    EXPECT_EQ(std::system(cmd.c_str()), 0) << ivie::test::slurp(dir_ / "load.out");
  });
  // Wait (30 s at most) until its 6 sessions exist, then 1.5 s more: the warm-up frames are
  // drawn and the measured window has begun; only then kill the server holding the most.
  std::string second;
  int most = -1;
  for (int tries = 0; tries < 120; ++tries) {
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
    int total = 0;
    for (const auto& [id, s] : servers_) {
      if (id == victim) continue;
      httplib::Client direct("127.0.0.1", s["port"].get<int>());
      auto h = direct.Get("/healthz");
      ASSERT_TRUE(h && h->status == 200);
      total += json::parse(h->body)["sessions"].get<int>();
    }
    if (total >= 6) break;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  for (const auto& [id, s] : servers_) {
    if (id == victim) continue;
    httplib::Client direct("127.0.0.1", s["port"].get<int>());
    auto h = direct.Get("/healthz");
    ASSERT_TRUE(h && h->status == 200);
    const int n = json::parse(h->body)["sessions"];
    if (n > most) {
      most = n;
      second = id;
    }
  }
  ASSERT_GT(most, 0);
  ASSERT_EQ(::kill(servers_[second]["pid"].get<int>(), SIGKILL), 0);
  load.join();
  const json j = json::parse(ivie::test::slurp(report));
  int moved = 0;
  for (const json& s : j["sessions"]) {
    const auto& seen = s["servers"];
    const bool hit = std::find(seen.begin(), seen.end(), second) != seen.end();
    if (!hit) {
      EXPECT_EQ(s["recreated"], 0) << s.dump();
      continue;
    }
    ++moved;
    EXPECT_GE(s["recreated"].get<int>(), 1) << s.dump();
    EXPECT_EQ(seen.size(), 2u) << s.dump();  // the dead server's, then the survivor's
    EXPECT_GT(s["errors_by_status"].value("502", 0) + s["errors_by_status"].value("503", 0), 0);
  }
  EXPECT_EQ(moved, most) << j.dump(2);
}

// One raw exchange through a socket: sends `bytes` (in pieces `gap` apart when given), then reads
// until the peer closes or `wait` passes. Returns what came back.
std::string raw_exchange(int port, const std::vector<std::string>& pieces,
                         std::chrono::milliseconds gap, std::chrono::seconds wait) {
  const int s = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(s, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(s);
    return "(no connection)";
  }
  for (const std::string& piece : pieces) {
    if (::send(s, piece.data(), piece.size(), MSG_NOSIGNAL) < 0) break;
    std::this_thread::sleep_for(gap);
  }
  timeval tv{static_cast<time_t>(wait.count()), 0};
  ::setsockopt(s, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  std::string got;
  char buf[4096];
  for (ssize_t n; (n = ::recv(s, buf, sizeof buf, 0)) > 0;)
    got.append(buf, static_cast<std::size_t>(n));
  ::close(s);
  return got;
}

std::size_t count_of(const std::string& text, const std::string& what) {
  std::size_t n = 0;
  for (auto at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

// Issue 9's hostile clients against the deployment docs/deploy.md recommends (nginx in front):
// a URL with bytes that are not UTF-8, pipelined requests (which nginx serves one by one, the
// server's own limit), a header too large, a client that trickles its request, and a request cut
// off half way. Each gets an answer or is cut off, /healthz keeps answering promptly meanwhile,
// and every server is still running at the end.
TEST_F(Cluster, HostileClientsThroughNginx) {
  const auto ms = std::chrono::milliseconds(0);
  // Not UTF-8 in the path and the query: a 4xx (from nginx or, as JSON, from the server).
  const std::string bad =
      raw_exchange(port_,
                   {"GET /api/v1/sessions/\xff\xfe%FF?x=%C3%28 HTTP/1.1\r\nHost: a\r\n"
                    "Connection: close\r\n\r\n"},
                   ms, std::chrono::seconds(10));
  EXPECT_TRUE(bad.rfind("HTTP/1.1 4", 0) == 0) << bad.substr(0, 200);
  // Three pipelined requests in one write: three answers, in order.
  const std::string one = "GET /healthz HTTP/1.1\r\nHost: a\r\n\r\n";
  const std::string piped = raw_exchange(
      port_, {one + one + "GET /healthz HTTP/1.1\r\nHost: a\r\nConnection: close\r\n\r\n"}, ms,
      std::chrono::seconds(10));
  EXPECT_EQ(count_of(piped, "HTTP/1.1 200"), 3u) << piped.substr(0, 400);
  // A 64 KiB header line: refused by nginx (400 or 431), never passed on.
  const std::string huge =
      raw_exchange(port_,
                   {"GET /healthz HTTP/1.1\r\nHost: a\r\nX-Big: " + std::string(65536, 'a') +
                    "\r\nConnection: close\r\n\r\n"},
                   ms, std::chrono::seconds(10));
  EXPECT_TRUE(huge.rfind("HTTP/1.1 4", 0) == 0) << huge.substr(0, 200);
  // A request cut off half way (the client goes): nothing to answer, nothing breaks.
  raw_exchange(port_,
               {"POST /api/v1/sessions HTTP/1.1\r\nHost: a\r\nContent-Length: 500\r\n\r\n{\"vol"},
               ms, std::chrono::seconds(1));
  // Eight clients trickling a request a byte every 200 ms (40 bytes: 8 s) while /healthz is asked
  // through nginx. 4 s per answer: ninety times the slowest seen (0.044 s), and a probe held
  // behind the tricklers would wait for the rest of their 8 s.
  std::vector<std::thread> slow;
  for (int i = 0; i < 8; ++i)
    slow.emplace_back([&] {
      std::vector<std::string> bytes;
      for (char ch : std::string("GET /healthz HTTP/1.1\r\nHost: a\r\nConnection: close\r\n\r\n"))
        bytes.emplace_back(1, ch);
      raw_exchange(port_, {bytes.begin(), bytes.begin() + 40}, std::chrono::milliseconds(200),
                   std::chrono::seconds(1));
    });
  httplib::Client c = client();
  for (int i = 0; i < 5; ++i) {
    const auto t0 = Clock::now();
    auto h = c.Get("/healthz");
    ASSERT_TRUE(h) << httplib::to_string(h.error());
    EXPECT_EQ(h->status, 200);
    EXPECT_LT(std::chrono::duration<double>(Clock::now() - t0).count(), 4.0);
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
  }
  for (std::thread& t : slow) t.join();
  for (const auto& [id, server] : servers_) {
    EXPECT_TRUE(alive(server["pid"])) << id;
    httplib::Client direct("127.0.0.1", server["port"].get<int>());
    auto h = direct.Get("/healthz");
    ASSERT_TRUE(h) << id;
    EXPECT_EQ(h->status, 200) << id;
  }
}

}  // namespace
