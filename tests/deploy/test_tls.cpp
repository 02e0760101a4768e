// TLS termination in front of ivie-server (docs/security.md "TLS"): nginx with
// deploy/nginx/ivie.conf and ivie-tls.conf on loopback, a self-signed certificate made now with
// openssl, a real ivie-server with a token and --behind-tls; curl --cacert checks the
// certificate, HSTS, the Secure cookie of the token link and the API through it.
// Skips where nginx, openssl or curl is missing.
// Depends on: deploy/nginx/{ivie,ivie-tls}.conf, nginx, openssl, curl, ivie-server.
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <thread>

#include "loopback.h"

namespace fs = std::filesystem;

namespace {

bool have(const char* tool) {
  return std::system(("command -v " + std::string(tool) + " >/dev/null 2>&1").c_str()) == 0;
}

// Runs a shell command; its standard output (standard error goes to `err`).
std::string run(const std::string& cmd, int* code = nullptr, const fs::path& err = "/dev/null") {
  std::string out;
  FILE* p = ::popen((cmd + " 2>" + err.string()).c_str(), "r");
  if (!p) return out;
  char buf[4096];
  for (std::size_t n; (n = std::fread(buf, 1, sizeof buf, p)) > 0;) out.append(buf, n);
  const int status = ::pclose(p);
  if (code) *code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return out;
}

// The `location` blocks of an nginx file, in order, as text.
std::vector<std::string> locations(const std::string& conf) {
  std::vector<std::string> out;
  const std::regex re(R"(\n  location [^\n]*\{[\s\S]*?\n  \})");
  for (auto it = std::sregex_iterator(conf.begin(), conf.end(), re); it != std::sregex_iterator();
       ++it) {
    std::string block = it->str();
    // The TLS file adds HSTS to the one location with its own add_header (which would drop the
    // server's): that line aside, the routes are the same.
    block = std::regex_replace(
        block, std::regex(R"(\n    add_header Strict-Transport-Security[^\n]*)"), "");
    out.push_back(block);
  }
  return out;
}

}  // namespace

TEST(TlsConfig, HasTheSameRoutesAsThePlainOne) {
  const std::string plain = ivie::test::slurp(fs::path(IVIE_SOURCE_ROOT) / "deploy/nginx/ivie.conf");
  const std::string tls = ivie::test::slurp(fs::path(IVIE_SOURCE_ROOT) / "deploy/nginx/ivie-tls.conf");
  const auto a = locations(plain), b = locations(tls);
  EXPECT_GE(a.size(), 5u);
  EXPECT_EQ(a, b);
  EXPECT_NE(tls.find("Strict-Transport-Security"), std::string::npos);
  EXPECT_NE(tls.find("X-Forwarded-Proto https"), std::string::npos);
}

class Tls : public ::testing::Test {
 protected:
  void SetUp() override {
    for (const char* tool : {"nginx", "openssl", "curl"})
      if (!have(tool)) GTEST_SKIP() << tool << " is not installed (deploy/install-deps.sh)";
    dir_ = fs::temp_directory_path() / ("ivie_tls_test_" + std::to_string(::getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_ / "tmp");
    port_ = ivie::test::free_ports(30000, 3);  // plain nginx, the server, TLS nginx
    ASSERT_GT(port_, 0);
    // A self-signed certificate for localhost, made now (never committed, valid one day).
    int code = 0;
    run("openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=localhost"
        " -addext subjectAltName=DNS:localhost,IP:127.0.0.1 -keyout " +
            (dir_ / "key.pem").string() + " -out " + (dir_ / "cert.pem").string(),
        &code, dir_ / "openssl.err");
    ASSERT_EQ(code, 0) << ivie::test::slurp(dir_ / "openssl.err");

    // The server: a token, behind TLS, loopback only.
    server_ = ::fork();
    ASSERT_GE(server_, 0);
    if (server_ == 0) {
      std::freopen((dir_ / "server.log").c_str(), "w", stderr);
      std::freopen((dir_ / "server.out").c_str(), "w", stdout);
      const std::string port = std::to_string(port_ + 1);
      ::execl(IVIE_SERVER_EXE, IVIE_SERVER_EXE, "--host", "127.0.0.1", "--port", port.c_str(),
              "--token", kToken, "--behind-tls", static_cast<char*>(nullptr));
      std::_Exit(127);
    }
    // nginx: ivie.conf on port_ (plain), ivie-tls.conf on port_ + 2, the certificate above.
    const std::string root = IVIE_SOURCE_ROOT;
    std::string plain = ivie::test::slurp(root + "/deploy/nginx/ivie.conf");
    plain = std::regex_replace(plain, std::regex(R"(listen 8080;)"),
                               "listen 127.0.0.1:" + std::to_string(port_) + ";");
    std::string tls = ivie::test::slurp(root + "/deploy/nginx/ivie-tls.conf");
    tls = std::regex_replace(tls, std::regex(R"(listen 8443 ssl;)"),
                             "listen 127.0.0.1:" + std::to_string(port_ + 2) + " ssl;");
    tls = std::regex_replace(tls, std::regex(R"(/etc/nginx/ivie/tls/)"), dir_.string() + "/");
    tls = std::regex_replace(tls, std::regex(R"(/var/log/nginx/)"), dir_.string() + "/");
    std::ofstream(dir_ / "ivie.conf") << plain;
    std::ofstream(dir_ / "ivie-tls.conf") << tls;
    const std::string upstream = "  server 127.0.0.1:" + std::to_string(port_ + 1) + ";\n";
    const std::string d = dir_.string();
    std::ofstream(dir_ / "nginx.conf")
        << "worker_processes 1;\npid " << d << "/nginx.pid;\nerror_log " << d
        << "/nginx-error.log warn;\nevents { worker_connections 256; }\nhttp {\n  access_log " << d
        << "/nginx-access.log;\n  client_body_temp_path " << d << "/tmp/body;\n  proxy_temp_path "
        << d << "/tmp/proxy;\n  fastcgi_temp_path " << d << "/tmp/fastcgi;\n  uwsgi_temp_path " << d
        << "/tmp/uwsgi;\n  scgi_temp_path " << d << "/tmp/scgi;\n"
        << "  upstream ivie_affine {\n  hash $ivie_route_key consistent;\n"
        << upstream << "  }\n  upstream ivie_any {\n  least_conn;\n"
        << upstream << "  }\n  include " << d << "/ivie.conf;\n  include " << d
        << "/ivie-tls.conf;\n}\n";
    run("nginx -p " + d + " -c " + d + "/nginx.conf -e " + d + "/nginx-error.log", &code,
        dir_ / "nginx.err");
    ASSERT_EQ(code, 0) << ivie::test::slurp(dir_ / "nginx.err") << ivie::test::slurp(dir_ / "nginx-error.log");
    nginx_up_ = true;
    // Ready when the server answers /healthz through the TLS listener.
    for (int i = 0; i < 240; ++i) {
      if (curl("-o /dev/null -w '%{http_code}' " + url("/healthz")) == "200") return;
      std::this_thread::sleep_for(std::chrono::milliseconds(250));
    }
    FAIL() << "not ready through TLS: " << ivie::test::slurp(dir_ / "server.log")
           << ivie::test::slurp(dir_ / "nginx-error.log");
  }
  void TearDown() override {
    if (nginx_up_ && fs::exists(dir_ / "nginx.pid")) {
      const int pid = std::stoi(ivie::test::slurp(dir_ / "nginx.pid"));
      ::kill(pid, SIGTERM);
      for (int i = 0; i < 40 && ::kill(pid, 0) == 0; ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    if (server_ > 0) {
      ::kill(server_, SIGTERM);
      int status = 0;
      ::waitpid(server_, &status, 0);
    }
    if (!dir_.empty()) fs::remove_all(dir_);
  }

  std::string url(const std::string& path) const {
    return "'https://localhost:" + std::to_string(port_ + 2) + path + "'";
  }
  // curl with the test's certificate as the only trusted one; its output.
  std::string curl(const std::string& args, int* code = nullptr) const {
    return run("curl -sS --max-time 30 --cacert " + (dir_ / "cert.pem").string() +
                   " --resolve localhost:" + std::to_string(port_ + 2) + ":127.0.0.1 " + args,
               code, dir_ / "curl.err");
  }

  static constexpr const char* kToken = "tls-test-token-0123456789abcdef";
  fs::path dir_;
  int port_ = 0;
  pid_t server_ = -1;
  bool nginx_up_ = false;
};

TEST_F(Tls, TheCertificateIsCheckedAndHstsIsSent) {
  int code = 0;
  const std::string head = curl("-D - -o /dev/null " + url("/healthz"), &code);
  ASSERT_EQ(code, 0) << ivie::test::slurp(dir_ / "curl.err");
  EXPECT_NE(head.find("HTTP/1.1 200"), std::string::npos) << head;
  EXPECT_NE(head.find("Strict-Transport-Security: max-age=31536000; includeSubDomains"),
            std::string::npos)
      << head;
  // Without the certificate as a trusted one, curl refuses the connection (exit 60).
  run("curl -sS --max-time 30 --resolve localhost:" + std::to_string(port_ + 2) +
          ":127.0.0.1 -o /dev/null " + url("/healthz"),
      &code);
  EXPECT_EQ(code, 60);
}

TEST_F(Tls, TheTokenLinkGivesASecureCookieAndTheApiWorksWithIt) {
  // A stranger: 401 JSON, with HSTS on the error too.
  const std::string denied = curl("-D - " + url("/api/v1/volumes"));
  EXPECT_NE(denied.find("HTTP/1.1 401"), std::string::npos) << denied;
  EXPECT_NE(denied.find("Strict-Transport-Security"), std::string::npos) << denied;
  EXPECT_NE(denied.find("\"field\":\"Authorization\""), std::string::npos) << denied;
  const std::string link = curl("-D - -o /dev/null " + url(std::string("/?token=") + kToken));
  EXPECT_NE(link.find("HTTP/1.1 303"), std::string::npos) << link;
  std::smatch m;
  ASSERT_TRUE(
      std::regex_search(link, m, std::regex(R"(Set-Cookie: ivie_auth=([0-9a-f]{32});([^\r\n]*))")))
      << link;
  EXPECT_NE(m[2].str().find("Secure"), std::string::npos) << m[2];
  EXPECT_NE(m[2].str().find("HttpOnly"), std::string::npos) << m[2];
  const std::string volumes =
      curl("-o /dev/null -w '%{http_code}' -H 'Cookie: ivie_auth=" + m[1].str() + "' " +
           url("/api/v1/volumes"));
  EXPECT_EQ(volumes, "200");
  EXPECT_EQ(curl("-o /dev/null -w '%{http_code}' -H 'Authorization: Bearer " + std::string(kToken) +
                 "' " + url("/api/v1/volumes")),
            "200");
  // The same link over the plain listener: no cookie (it would be Secure and never come back).
  const std::string plain =
      run("curl -sS -D - -o /dev/null 'http://127.0.0.1:" + std::to_string(port_) +
          "/?token=" + kToken + "'");
  EXPECT_NE(plain.find("HTTP/1.1 403"), std::string::npos) << plain;
  EXPECT_EQ(plain.find("Set-Cookie"), std::string::npos) << plain;
  // The token is in neither the server's log nor the TLS listener's access log (its format
  // leaves the query out), which did log the link's request.
  EXPECT_EQ(ivie::test::slurp(dir_ / "server.log").find(kToken), std::string::npos);
  const std::string access = ivie::test::slurp(dir_ / "ivie-tls-access.log");
  EXPECT_NE(access.find("\"GET / HTTP/1.1\" 303"), std::string::npos) << access;
  EXPECT_EQ(access.find(kToken), std::string::npos) << access;
}
