// Who may use the server (issue 14, docs/security.md) over real HTTP: a token generated and
// required off loopback, the /?token= cookie exchange, 401/403 JSON, roles (who may upload and
// delete uploads), sessions owned by their credential, per-token upload quotas, Secure cookies
// behind TLS, CORS credentials, and the real ivie-server printing its link while its log never
// holds the token. Depends on: server/http, the built ivie-server, cpp-httplib, GoogleTest.
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>

#include "harness.h"
#include "server/session/session.h"

using namespace ivie;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

const json kSmall = {{"image", {{"width", 64}, {"height", 64}}}};

// The error of a JSON error answer with `status` (checked to be one).
json error_of(const httplib::Result& r, int status) {
  EXPECT_TRUE(r) << "no answer";
  if (!r) return json::object();
  EXPECT_EQ(r->status, status) << r->body;
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/json");
  const json j = json::parse(r->body, nullptr, false);
  EXPECT_TRUE(j.contains("error")) << r->body;
  return j.value("error", json::object());
}

struct Access : ::testing::Test {
  test::FakeStats stats;
  fs::path root = fs::temp_directory_path() / ("ivie-access-test-" + session::random_id());
  void SetUp() override {
    fs::create_directories(root);
    std::ofstream(root / "a.vol") << "FAKE 8 8 8";
  }
  void TearDown() override { fs::remove_all(root); }
  http::Options options() {
    http::Options o;
    o.data_root = root;
    o.token = "viewer-token";
    o.upload_token = "editor-token";
    return o;
  }
};

// The value of cookie ivie_auth set by an answer ("" when none).
std::string set_cookie_value(const httplib::Result& r) {
  const std::string c = r->get_header_value("Set-Cookie");
  const auto eq = c.find('='), semi = c.find(';');
  return c.rfind("ivie_auth=", 0) == 0 ? c.substr(eq + 1, semi - eq - 1) : "";
}

}  // namespace

TEST_F(Access, OffLoopbackATokenIsMadeAndRequired) {
  http::Options o;
  o.host = "0.0.0.0";
  o.port = 0;
  o.log_requests = false;
  http::App app(o, test::fake_services(stats));
  const int port = app.bind();
  std::thread serve([&] { app.serve(); });
  while (!app.serving()) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  const std::string token = app.generated_token();
  EXPECT_TRUE(std::regex_match(token, std::regex("[0-9a-f]{32}"))) << token;
  const std::string url = app.access_url(port);
  EXPECT_TRUE(std::regex_match(
      url, std::regex("http://[^/:]+:" + std::to_string(port) + "/\\?token=" + token)))
      << url;
  httplib::Client c("127.0.0.1", port);
  EXPECT_EQ(error_of(c.Get("/api/v1/volumes"), 401)["field"], "Authorization");
  EXPECT_EQ(c.Get("/healthz")->status, 200);  // probes stay open
  c.set_bearer_token_auth(token.c_str());
  EXPECT_EQ(c.Get("/api/v1/volumes")->status, 200);
  app.stop();
  serve.join();

  // --no-auth: open, as asked; combined with a token it is a flag error.
  o.no_auth = true;
  EXPECT_TRUE(http::App(o, test::fake_services(stats)).generated_token().empty());
  o.token = "t";
  try {
    http::App bad(o, test::fake_services(stats));
    ADD_FAILURE() << "--no-auth with --token accepted";
  } catch (const UserError& e) {
    EXPECT_EQ(e.field(), "--no-auth");
  }
  // Loopback without a token stays open.
  http::Options local;
  local.host = "127.0.0.1";
  EXPECT_TRUE(http::App(local, test::fake_services(stats)).generated_token().empty());
}

TEST_F(Access, ATokenLinkBecomesAnHttpOnlyStrictCookie) {
  test::Running s(options(), test::fake_services(stats));
  auto c = s.client();
  auto r = c.Get("/?token=viewer-token");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 303);
  EXPECT_EQ(r->get_header_value("Location"), "/");  // the token leaves the address bar
  EXPECT_EQ(r->get_header_value("Referrer-Policy"), "no-referrer");
  const std::string set = r->get_header_value("Set-Cookie");
  EXPECT_NE(set.find("HttpOnly"), std::string::npos) << set;
  EXPECT_NE(set.find("SameSite=Strict"), std::string::npos) << set;
  EXPECT_EQ(set.find("Secure"), std::string::npos) << set;
  EXPECT_EQ(set.find("viewer-token"), std::string::npos) << set;  // a random value, not the token
  const std::string cookie = set_cookie_value(r);
  ASSERT_EQ(cookie.size(), 32u) << set;

  // Every API call and frame works with the cookie.
  httplib::Headers h = {{"Cookie", "other=1; ivie_auth=" + cookie}};
  EXPECT_EQ(c.Get("/api/v1/volumes", h)->status, 200);
  auto made = c.Post("/api/v1/sessions", h, kSmall.dump(), "application/json");
  ASSERT_EQ(made->status, 201) << made->body;
  const std::string id = json::parse(made->body)["id"];
  auto frame = c.Get(("/api/v1/sessions/" + id + "/frame").c_str(), h);
  EXPECT_EQ(frame->status, 200);
  EXPECT_EQ(frame->get_header_value("ETag").find(cookie), std::string::npos);

  // An unknown or expired cookie: 401 naming the cookie, which is cleared.
  auto stale = c.Get("/api/v1/volumes", {{"Cookie", "ivie_auth=" + std::string(32, '0')}});
  EXPECT_EQ(error_of(stale, 401)["field"], "Cookie");
  EXPECT_NE(stale->get_header_value("Set-Cookie").find("Max-Age=0"), std::string::npos);

  // A wrong token: 401 JSON for a script, the client's token page for a browser.
  EXPECT_EQ(error_of(c.Get("/?token=nope"), 401)["field"], "token");
  auto browser = c.Get("/?token=nope", {{"Accept", "text/html,*/*"}});
  EXPECT_EQ(browser->status, 303);
  EXPECT_EQ(browser->get_header_value("Location"), "/#token-rejected");
  EXPECT_FALSE(browser->has_header("Set-Cookie"));
  // The token in an API URL does not count (it would end up in logs and histories).
  EXPECT_EQ(error_of(c.Get("/api/v1/volumes?token=viewer-token"), 401)["field"], "Authorization");
}

TEST_F(Access, MissingOrWrongCredentialsAre401Json) {
  test::Running s(options(), test::fake_services(stats));
  auto anon = s.client();
  const json e = error_of(anon.Get("/api/v1/volumes"), 401);
  EXPECT_EQ(e["code"], "unauthorized");
  EXPECT_EQ(e["field"], "Authorization");
  EXPECT_NE(e["message"].get<std::string>().find("?token="), std::string::npos);
  for (const char* bad :
       {"Bearer wrong", "Bearer viewer-toke", "Basic dmlld2VyLXRva2Vu", "viewer-token"}) {
    const json w = error_of(anon.Get("/api/v1/volumes", {{"Authorization", bad}}), 401);
    EXPECT_EQ(w["field"], "Authorization") << bad;
    EXPECT_EQ(w["message"].get<std::string>().find("token\""), std::string::npos);
  }
  EXPECT_EQ(s.client("viewer-token").Get("/api/v1/volumes")->status, 200);
  EXPECT_EQ(s.client("editor-token").Get("/api/v1/volumes")->status, 200);
}

// A refused request's body is not read: the connection must end with the answer, or the body's
// bytes would be read as the next request (a browser's next call on it was a 400).
TEST_F(Access, ARefusedBodyDoesNotSpoilTheNextRequestOnItsConnection) {
  test::Running s(options(), test::fake_services(stats));
  auto c = s.client();
  c.set_keep_alive(true);
  auto refused = c.Post("/api/v1/sessions", kSmall.dump(), "application/json");
  EXPECT_EQ(error_of(refused, 401)["field"], "Authorization");
  EXPECT_EQ(refused->get_header_value("Connection"), "close");
  auto next = c.Get("/api/v1/volumes", {{"Authorization", "Bearer viewer-token"}});
  ASSERT_TRUE(next);
  EXPECT_EQ(next->status, 200) << next->body;
}

TEST_F(Access, AViewerCannotUploadAnEditorCan) {
  test::Running s(options(), test::fake_services(stats));
  auto viewer = s.client("viewer-token");
  const json e = error_of(
      viewer.Post("/api/v1/volumes?name=v.vol", "FAKE 4 4 4\n", "application/octet-stream"), 403);
  EXPECT_EQ(e["code"], "forbidden");
  EXPECT_EQ(e["field"], "Authorization");
  EXPECT_FALSE(fs::exists(root / "uploads" / "v.vol"));
  auto editor = s.client("editor-token");
  auto ok = editor.Post("/api/v1/volumes?name=e.vol", "FAKE 4 4 4\n", "application/octet-stream");
  ASSERT_TRUE(ok);
  EXPECT_EQ(ok->status, 201) << ok->body;
  // What was uploaded is there for viewers to explore.
  EXPECT_NE(viewer.Get("/api/v1/volumes")->body.find("uploads/e.vol"), std::string::npos);
}

TEST_F(Access, UploadsHaveAQuotaPerToken) {
  auto o = options();
  o.token_file = root / "tokens";
  std::ofstream(o.token_file) << "editor second-editor\n";
  o.upload_quota = 1000;
  o.upload_quota_per_token = 30;
  test::Running s(o, test::fake_services(stats));
  auto first = s.client("editor-token");
  const std::string vol = "FAKE 4 4 4\n" + std::string(9, ' ');  // 20 bytes
  EXPECT_EQ(first.Post("/api/v1/volumes?name=a.vol", vol, "application/octet-stream")->status, 201);
  const json e =
      error_of(first.Post("/api/v1/volumes?name=b.vol", vol, "application/octet-stream"), 413);
  EXPECT_EQ(e["field"], "file");
  EXPECT_NE(e["message"].get<std::string>().find("per token"), std::string::npos) << e;
  // Another editor token has its own share of the folder.
  EXPECT_EQ(s.client("second-editor")
                .Post("/api/v1/volumes?name=b.vol", vol, "application/octet-stream")
                ->status,
            201);
}

TEST_F(Access, AViewerCannotDeleteAnUploadAnEditorCan) {
  auto o = options();
  o.upload_quota_per_token = 20;  // one file of 11 bytes, not two
  test::Running s(o, test::fake_services(stats));
  auto viewer = s.client("viewer-token");
  auto editor = s.client("editor-token");
  const std::string vol = "FAKE 4 4 4\n";
  ASSERT_EQ(editor.Post("/api/v1/volumes?name=e.vol", vol, "application/octet-stream")->status,
            201);
  EXPECT_EQ(error_of(editor.Post("/api/v1/volumes?name=f.vol", vol, "application/octet-stream"),
                     413)["field"],
            "file");
  // A viewer explores it, and may not delete it.
  const json scene = {{"volume", {{"path", "uploads/e.vol"}}},
                      {"image", {{"width", 32}, {"height", 32}}}};
  auto made = viewer.Post("/api/v1/sessions", scene.dump(), "application/json");
  ASSERT_EQ(made->status, 201) << made->body;
  const std::string session =
      "/api/v1/sessions/" + json::parse(made->body)["id"].get<std::string>();
  const json e = error_of(viewer.Delete("/api/v1/volumes/uploads/e.vol"), 403);
  EXPECT_EQ(e["code"], "forbidden");
  EXPECT_EQ(e["field"], "Authorization");
  EXPECT_TRUE(fs::exists(root / "uploads" / "e.vol"));
  // Also for a name that would be refused anyway: the role is checked first.
  EXPECT_EQ(error_of(viewer.Delete("/api/v1/volumes/uploads/..%2Fa.vol"), 403)["field"],
            "Authorization");
  EXPECT_TRUE(fs::exists(root / "a.vol"));

  auto gone = editor.Delete("/api/v1/volumes/uploads/e.vol");
  ASSERT_TRUE(gone);
  EXPECT_EQ(gone->status, 204) << gone->body;
  EXPECT_TRUE(gone->body.empty());
  EXPECT_FALSE(fs::exists(root / "uploads" / "e.vol"));
  EXPECT_EQ(viewer.Get("/api/v1/volumes")->body.find("uploads/e.vol"), std::string::npos);
  // The session that shows it keeps its copy until it ends; a new one finds no such volume.
  EXPECT_EQ(viewer.Get((session + "/frame").c_str())->status, 200);
  EXPECT_EQ(viewer.Patch(session.c_str(), R"({"camera":{"zoom":2}})", "application/json")->status,
            200);
  EXPECT_EQ(
      error_of(viewer.Post("/api/v1/sessions", scene.dump(), "application/json"), 404)["field"],
      "volume.path");
  EXPECT_EQ(viewer.Delete(session.c_str())->status, 204);
  // The editor's quota share is free again; a name re-used is the new file, not the old copy.
  ASSERT_EQ(
      editor.Post("/api/v1/volumes?name=e.vol", "FAKE 2 2 2\n", "application/octet-stream")->status,
      201);
  const json again =
      json::parse(editor.Post("/api/v1/sessions", scene.dump(), "application/json")->body);
  ASSERT_TRUE(again.contains("id")) << again;
  // Its histogram counts the new file's 2x2x2 voxels, not the 4x4x4 of the copy forgotten.
  const json h = json::parse(
      editor.Get(("/api/v1/sessions/" + again["id"].get<std::string>() + "/histogram").c_str())
          ->body);
  ASSERT_TRUE(h.contains("counts")) << h;
  double voxels = 0;
  for (const auto& n : h["counts"]) voxels += n.get<double>();
  EXPECT_EQ(voxels, 8.0) << h;
  EXPECT_EQ(error_of(editor.Delete("/api/v1/volumes/uploads/none.vol"), 404)["field"], "name");
}

TEST_F(Access, AnOpenServerLetsAnyoneDeleteUploadsAsItLetsThemUpload) {
  http::Options o;
  o.data_root = root;
  test::Running s(o, test::fake_services(stats));
  auto c = s.client();
  ASSERT_EQ(
      c.Post("/api/v1/volumes?name=o.vol", "FAKE 4 4 4\n", "application/octet-stream")->status,
      201);
  EXPECT_EQ(c.Delete("/api/v1/volumes/uploads/o.vol")->status, 204);
  EXPECT_FALSE(fs::exists(root / "uploads" / "o.vol"));
}

TEST_F(Access, ASessionIsUsableOnlyWithTheCredentialThatMadeIt) {
  test::Running s(options(), test::fake_services(stats));
  auto owner = s.client("viewer-token");
  auto other = s.client("editor-token");
  auto made = owner.Post("/api/v1/sessions", kSmall.dump(), "application/json");
  ASSERT_EQ(made->status, 201);
  const std::string id = json::parse(made->body)["id"];
  const std::string path = "/api/v1/sessions/" + id;
  // Another valid credential: 404, as for an id that does not exist, and the message does not
  // repeat the id.
  for (const auto& r : {other.Get(path.c_str()), other.Get((path + "/frame").c_str()),
                        other.Patch(path.c_str(), R"({"camera":{"zoom":2}})", "application/json"),
                        other.Get((path + "/histogram").c_str()), other.Delete(path.c_str())}) {
    const json e = error_of(r, 404);
    EXPECT_EQ(e["field"], "id");
    EXPECT_EQ(e["message"].get<std::string>().find(id), std::string::npos);
  }
  // A cookie for the other token is the other token.
  auto exchange = owner.Get("/?token=editor-token");
  const httplib::Headers h = {{"Cookie", "ivie_auth=" + set_cookie_value(exchange)}};
  httplib::Client plain("127.0.0.1", s.port());
  EXPECT_EQ(error_of(plain.Get(path.c_str(), h), 404)["field"], "id");
  // The owner still has it, unchanged.
  auto mine = owner.Get(path.c_str());
  ASSERT_EQ(mine->status, 200);
  EXPECT_EQ(mine->get_header_value("X-Ivie-Scene-Version"), "1");
  EXPECT_EQ(owner.Delete(path.c_str())->status, 204);
}

TEST_F(Access, BehindTlsTheCookieIsSecure) {
  auto o = options();
  o.behind_tls = true;
  test::Running s(o, test::fake_services(stats));
  auto c = s.client();
  auto r = c.Get("/?token=viewer-token", {{"X-Forwarded-Proto", "https"}});
  ASSERT_EQ(r->status, 303);
  EXPECT_NE(r->get_header_value("Set-Cookie").find("; Secure"), std::string::npos);
  // Over plain http the Secure cookie would never come back: refused, and no cookie is sent.
  auto plain = c.Get("/?token=viewer-token", {{"X-Forwarded-Proto", "http"}});
  EXPECT_EQ(error_of(plain, 403)["field"], "X-Forwarded-Proto");
  EXPECT_FALSE(plain->has_header("Set-Cookie"));
}

TEST_F(Access, CorsCredentialsOnlyForAnExactOrigin) {
  {
    test::Running s(options(), test::fake_services(stats));
    auto r = s.client().Get("/healthz");
    EXPECT_FALSE(r->has_header("Access-Control-Allow-Origin"));
    EXPECT_FALSE(r->has_header("Access-Control-Allow-Credentials"));
  }
  {
    auto o = options();
    o.cors_origin = "https://viewer.example";
    test::Running s(o, test::fake_services(stats));
    auto r = s.client().Get("/healthz");
    EXPECT_EQ(r->get_header_value("Access-Control-Allow-Origin"), "https://viewer.example");
    EXPECT_EQ(r->get_header_value("Access-Control-Allow-Credentials"), "true");
  }
  auto o = options();
  o.cors_origin = "*";
  test::Running s(o, test::fake_services(stats));
  auto r = s.client().Get("/healthz");
  EXPECT_EQ(r->get_header_value("Access-Control-Allow-Origin"), "*");
  EXPECT_FALSE(r->has_header("Access-Control-Allow-Credentials"));
}

TEST_F(Access, MetricsNeverHoldACredential) {
  test::Running s(options(), test::fake_services(stats));
  auto c = s.client("viewer-token");
  c.Get("/api/v1/volumes");
  s.client("wrong").Get("/api/v1/volumes");
  const std::string cookie = set_cookie_value(c.Get("/?token=viewer-token"));
  const std::string m = s.client().Get("/metrics")->body;
  EXPECT_NE(m.find("ivie_auth_refused_total"), std::string::npos);
  for (const std::string& secret : {std::string("viewer-token"), std::string("wrong"), cookie})
    EXPECT_EQ(m.find(secret), std::string::npos) << secret;
}

#ifdef IVIE_SERVER_EXE
// The real program: off loopback it prints one line with the link on standard output, the link
// opens the client (cookie), and the request log on standard error never holds the token.
TEST(AccessProgram, PrintsItsLinkAndNeverLogsTheToken) {
  const fs::path dir = fs::temp_directory_path() / ("ivie-access-exe-" + session::random_id());
  fs::create_directories(dir);
  const fs::path out = dir / "stdout", err = dir / "stderr";
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    std::freopen(out.c_str(), "w", stdout);
    std::freopen(err.c_str(), "w", stderr);
    ::execl(IVIE_SERVER_EXE, IVIE_SERVER_EXE, "--host", "0.0.0.0", "--port", "0",
            "--render-threads", "1", static_cast<char*>(nullptr));
    std::_Exit(127);
  }
  auto slurp = [](const fs::path& p) {
    std::ifstream f(p);
    std::stringstream s;
    s << f.rdbuf();
    return s.str();
  };
  std::smatch m;
  std::string printed;
  const std::regex line(R"(ivie-server: open (http://[^ :/]+:(\d+)/\?token=([0-9a-f]{32}))\n)");
  for (int i = 0; i < 600 && !std::regex_search(printed, m, line); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    printed = slurp(out);
  }
  ASSERT_TRUE(std::regex_search(printed, m, line)) << printed << slurp(err);
  const std::string token = m[3], port = m[2];
  {
    httplib::Client c("127.0.0.1", std::stoi(port));
    c.set_read_timeout(60, 0);
    EXPECT_EQ(error_of(c.Get("/api/v1/volumes"), 401)["field"], "Authorization");
    auto link = c.Get(("/?token=" + token).c_str());
    ASSERT_TRUE(link);
    EXPECT_EQ(link->status, 303);
    const httplib::Headers h = {{"Cookie", "ivie_auth=" + set_cookie_value(link)}};
    EXPECT_EQ(c.Get("/api/v1/volumes", h)->status, 200);
    EXPECT_EQ(c.Get("/", h)->status, 200);  // the web client
    c.set_bearer_token_auth(token.c_str());
    auto made = c.Post("/api/v1/sessions", kSmall.dump(), "application/json");
    EXPECT_EQ(made->status, 201) << made->body;
    c.Get("/api/v1/sessions/" + std::string(32, '0'));  // a 404 with the token
    EXPECT_EQ(c.Get("/?token=wrong" + token)->status, 401);
  }
  ::kill(pid, SIGTERM);
  int status = 0;
  ::waitpid(pid, &status, 0);
  const std::string log = slurp(err);
  EXPECT_NE(log.find("GET /api/v1/volumes 200"), std::string::npos) << log;  // it logged
  EXPECT_NE(log.find("editor#1"), std::string::npos) << log;                 // with the role
  EXPECT_EQ(log.find(token), std::string::npos) << log;
  // Only the one line on standard output holds it.
  EXPECT_EQ(printed.find(token), printed.rfind(token));
  fs::remove_all(dir);
}
#endif
