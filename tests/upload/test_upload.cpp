// Uploads (POST /api/v1/volumes) through a real ivie::http::App on a loopback port with the
// stand-in volume source of tests/server: names, the quota, validation by loading, listing, and
// deletion (DELETE /api/v1/volumes/uploads/NAME; its roles are in tests/server/test_access.cpp).
// Depends on: server/http, server/upload, cpp-httplib, GoogleTest.
#include <nlohmann/json.hpp>

#include "../server/harness.h"
#include "../server/raw_http.h"
#include "server/session/session.h"
#include "server/upload/upload.h"

using namespace ivie;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

const std::string kVolume = "FAKE 4 4 4\n";  // a volume to the stand-in source (tests/server)

struct Uploads : ::testing::Test {
  test::FakeStats stats;
  fs::path root = fs::temp_directory_path() / ("ivie-upload-test-" + session::random_id());
  std::unique_ptr<test::Running> server;

  void SetUp() override { fs::create_directories(root); }
  void TearDown() override {
    server.reset();
    fs::remove_all(root);
  }
  void start(std::size_t quota = 1 << 20, std::size_t max_body = 1 << 20) {
    http::Options o;
    o.data_root = root;
    o.upload_quota = quota;
    o.max_body_bytes = max_body;
    server = std::make_unique<test::Running>(o, test::fake_services(stats));
  }
  // The files in uploads/ (temporary ones included: none may be left behind).
  std::vector<std::string> stored() const {
    std::vector<std::string> out;
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(root / "uploads", ec))
      out.push_back(e.path().filename().string());
    std::sort(out.begin(), out.end());
    return out;
  }
  httplib::Result raw(const std::string& query, const std::string& bytes) {
    auto c = server->client();
    return c.Post(("/api/v1/volumes" + query).c_str(), bytes, "application/octet-stream");
  }
};

json error_of(const httplib::Result& r, int status) {
  EXPECT_TRUE(r);
  if (!r) return json::object();
  EXPECT_EQ(r->status, status) << r->body;
  return json::parse(r->body)["error"];
}

TEST(UploadNames, KeepTheLastComponentAndRefuseWhatIsNotPlainText) {
  EXPECT_EQ(upload::clean_name("cell.tif", "name"), "cell.tif");
  EXPECT_EQ(upload::clean_name("Zelle_\xc3\xa4 1.ome.tif", "name"), "Zelle_\xc3\xa4 1.ome.tif");
  EXPECT_EQ(upload::clean_name("C:\\Users\\me\\cell.tif", "name"), "cell.tif");
  EXPECT_EQ(upload::clean_name("../../etc/passwd", "name"), "passwd");
  // Names that only start like a device are names.
  for (const char* ok : {"CONSOLE.tif", "icon.tif", "com10.tif", "a con.tif", "lpt.tif"})
    EXPECT_EQ(upload::clean_name(ok, "name"), ok);
  for (const std::string& bad :
       {std::string(""), std::string("a/"), std::string(".."), std::string(".hidden.tif"),
        std::string("a\0b.tif", 7), std::string("a\x01.tif"), std::string("\xff.tif"),
        std::string("\xc0\xaf.tif"),      // overlong '/'
        std::string("\xed\xa0\x80.tif"),  // a UTF-16 surrogate
        std::string("\xe2\x82.tif"),      // cut off
        std::string(201, 'a'),
        // Not printable as a name (issue 23): blank, spaces around it, bidirectional controls
        // (U+202E shows "\u202eexe.tif" as "fit.exe"; U+2066, U+200F, U+061C), U+2028.
        std::string(" "), std::string(" cell.tif"), std::string("cell.tif "),
        std::string("\xe2\x80\xae"
                    "exe.tif"),
        std::string("a\xe2\x81\xa6"
                    "b.tif"),
        std::string("a\xe2\x80\x8f.tif"), std::string("a\xd8\x9c.tif"),
        std::string("a\xe2\x80\xa8.tif"),
        // Windows device names, whatever the case and extension.
        std::string("CON.tif"), std::string("con"), std::string("Aux.nrrd"),
        std::string("lpt1.ome.tif"), std::string("COM9.tif"), std::string("nul.tar.gz"),
        std::string("PRN")}) {
    try {
      upload::clean_name(bad, "name");
      ADD_FAILURE() << "accepted '" << bad << "'";
    } catch (const UserError& e) {
      EXPECT_EQ(e.field(), "name");
    }
  }
}

TEST(UploadNames, FreeNameCountsBeforeTheFullExtension) {
  const std::set<std::string> taken = {"a.ome.tif", "a-2.ome.tif", "raw"};
  const auto is_taken = [&](const std::string& n) { return taken.count(n) > 0; };
  EXPECT_EQ(upload::free_name("a.ome.tif", is_taken), "a-3.ome.tif");
  EXPECT_EQ(upload::free_name("raw", is_taken), "raw-2");
  EXPECT_EQ(upload::free_name("new.tif", is_taken), "new.tif");
}

TEST_F(Uploads, RawBodyIsStoredListedAndRenderable) {
  start();
  auto r = raw("?name=cell.fake", kVolume);
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const json entry = json::parse(r->body);
  EXPECT_EQ(entry["name"], "uploads/cell.fake");
  EXPECT_EQ(entry["dims"], json({4, 4, 4}));
  EXPECT_EQ(stored(), std::vector<std::string>{"cell.fake"});
  auto c = server->client();
  auto list = json::parse(c.Get("/api/v1/volumes")->body)["volumes"];
  EXPECT_TRUE(std::any_of(list.begin(), list.end(),
                          [](const json& v) { return v["name"] == "uploads/cell.fake"; }));
  const json scene = {{"volume", {{"path", "uploads/cell.fake"}}},
                      {"image", {{"width", 32}, {"height", 32}}}};
  auto s = c.Post("/api/v1/sessions", scene.dump(), "application/json");
  ASSERT_TRUE(s);
  EXPECT_EQ(s->status, 201) << s->body;
  // The same name again is stored beside it, not over it (a session may be showing the first).
  r = raw("?name=cell.fake", kVolume);
  ASSERT_TRUE(r);
  EXPECT_EQ(json::parse(r->body)["name"], "uploads/cell-2.fake");
}

TEST_F(Uploads, MultipartFilePartIsStoredUnderItsFileName) {
  start();
  auto c = server->client();
  httplib::MultipartFormDataItems items = {{"note", "ignored", "", ""},
                                           {"file", kVolume, "C:\\data\\stack.fake", ""}};
  auto r = c.Post("/api/v1/volumes", items);
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  EXPECT_EQ(json::parse(r->body)["name"], "uploads/stack.fake");
  EXPECT_EQ(stored(), std::vector<std::string>{"stack.fake"});
  httplib::MultipartFormDataItems two = {{"file", kVolume, "a.fake", ""},
                                         {"file", kVolume, "b.fake", ""}};
  EXPECT_EQ(error_of(c.Post("/api/v1/volumes", two), 400)["field"], "file");
  httplib::MultipartFormDataItems none = {{"note", "x", "", ""}};
  EXPECT_EQ(error_of(c.Post("/api/v1/volumes", none), 400)["field"], "file");
  EXPECT_EQ(stored(), std::vector<std::string>{"stack.fake"});
}

TEST_F(Uploads, UnreadableFileIsRefusedWithTheLoadersMessageAndDeleted) {
  start();
  const json e = error_of(raw("?name=notes.tif", "just some text, not a volume"), 400);
  EXPECT_EQ(e["code"], "bad_file");
  EXPECT_EQ(e["field"], "file");
  const std::string message = e["message"];
  EXPECT_NE(message.find("'uploads/notes.tif'"), std::string::npos) << message;
  EXPECT_NE(message.find("not a fake volume"), std::string::npos) << message;
  EXPECT_EQ(message.find(root.string()), std::string::npos) << "names the server's folders";
  EXPECT_EQ(stored(), std::vector<std::string>{});
  EXPECT_EQ(error_of(raw("?name=empty.fake", ""), 400)["field"], "file");
}

TEST_F(Uploads, NamesNeverLeaveTheFolder) {
  start();
  auto r = raw("?name=..%2F..%2Fescape.fake", kVolume);
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  EXPECT_EQ(json::parse(r->body)["name"], "uploads/escape.fake");
  EXPECT_FALSE(fs::exists(root / "escape.fake"));
  EXPECT_FALSE(fs::exists(root.parent_path() / "escape.fake"));
  EXPECT_EQ(error_of(raw("?name=a%00b.fake", kVolume), 400)["field"], "name");
  EXPECT_EQ(error_of(raw("?name=%FF.fake", kVolume), 400)["field"], "name");
  EXPECT_EQ(error_of(raw("?name=.profile", kVolume), 400)["field"], "name");
  EXPECT_EQ(error_of(raw("", kVolume), 400)["field"], "name");
  EXPECT_EQ(error_of(raw("?name=a.fake&x=1", kVolume), 400)["field"], "x");
  EXPECT_EQ(stored(), std::vector<std::string>{"escape.fake"});
}

TEST_F(Uploads, QuotaCountsStoredFilesAndRefusesWhatDoesNotFit) {
  start(/*quota=*/2 * kVolume.size() + 4);
  ASSERT_EQ(raw("?name=a.fake", kVolume)->status, 201);
  ASSERT_EQ(raw("?name=b.fake", kVolume)->status, 201);
  // The third does not fit the space left (4 bytes); the connection stays usable after it.
  auto c = server->client();
  c.set_keep_alive(true);
  const json e = error_of(c.Post("/api/v1/volumes?name=c.fake", kVolume, "text/plain"), 413);
  EXPECT_EQ(e["code"], "too_large");
  EXPECT_EQ(e["field"], "file");
  auto again = c.Get("/healthz");
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 200);
  // Larger than the whole quota: httplib's own body limit answers, in the same words.
  EXPECT_EQ(error_of(raw("?name=big.fake", std::string(1000, 'x')), 413)["field"], "file");
  EXPECT_EQ(stored(), (std::vector<std::string>{"a.fake", "b.fake"}));
}

TEST_F(Uploads, OtherBodiesKeepTheirSmallerLimit) {
  start(/*quota=*/1 << 20, /*max_body=*/1024);
  // A scene body of 2 KiB is over --max-body, an upload of 2 KiB is not.
  const json scene = {{"image", {{"width", 32}, {"height", 32}}},
                      {"volume", {{"path", "demo"}}},
                      {"padding", std::string(2048, ' ')}};
  auto c = server->client();
  EXPECT_EQ(error_of(c.Post("/api/v1/sessions", scene.dump(), "application/json"), 413)["code"],
            "too_large");
  auto r = raw("?name=padded.fake", kVolume + std::string(2048, ' '));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 201) << r->body;
}

TEST_F(Uploads, DeleteRemovesTheFileTheListingEntryAndItsQuota) {
  start(/*quota=*/kVolume.size());  // room for one file
  ASSERT_EQ(raw("?name=a.fake", kVolume)->status, 201);
  EXPECT_EQ(error_of(raw("?name=b.fake", kVolume), 413)["field"], "file");
  auto c = server->client();
  auto r = c.Delete("/api/v1/volumes/uploads/a.fake");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 204) << r->body;
  EXPECT_EQ(stored(), std::vector<std::string>{});
  EXPECT_EQ(c.Get("/api/v1/volumes")->body.find("uploads/a.fake"), std::string::npos);
  EXPECT_EQ(raw("?name=b.fake", kVolume)->status, 201);  // its bytes are free again
  // A name the server never stored; a second delete of the same file.
  EXPECT_EQ(error_of(c.Delete("/api/v1/volumes/uploads/a.fake"), 404)["field"], "name");
  EXPECT_EQ(error_of(c.Delete("/api/v1/volumes/uploads/nothing.fake"), 404)["field"], "name");
  EXPECT_EQ(error_of(c.Delete("/api/v1/volumes/uploads/b.fake?x=1"), 400)["field"], "x");
  EXPECT_EQ(stored(), std::vector<std::string>{"b.fake"});
}

TEST_F(Uploads, DeleteNeverLeavesTheFolderNorFollowsALink) {
  start();
  ASSERT_EQ(raw("?name=kept.fake", kVolume)->status, 201);
  // Files the requests below name by escaping: one in the data root beside uploads/, one outside
  // the data root, and a link in uploads/ to the latter.
  std::ofstream(root / "beside.fake") << kVolume;
  const fs::path outside = fs::temp_directory_path() / ("ivie-outside-" + session::random_id());
  std::ofstream(outside) << kVolume;
  fs::create_symlink(outside, root / "uploads" / "link.fake");
  fs::create_directory(root / "uploads" / "folder");
  const std::string o = outside.filename().string();
  auto c = server->client();
  const auto del = [&](const std::string& name) {
    return c.Delete(("/api/v1/volumes/uploads/" + name).c_str());
  };
  for (const std::string& name : std::vector<std::string>{
           "..%2Fbeside.fake", "../beside.fake", "..%2F..%2F" + o, "%2E%2E%2Fbeside.fake",
           "..%5Cbeside.fake", "sub%2F..%2F..%2Fbeside.fake", outside.string(),
           "%2F" + outside.string().substr(1), "..", ".", "kept.fake%00x", ".incoming-1"}) {
    const json e = error_of(del(name), 400);
    EXPECT_EQ(e["field"], "name") << name;
  }
  const json link = error_of(del("link.fake"), 403);
  EXPECT_EQ(link["field"], "name");
  EXPECT_EQ(error_of(del("folder"), 404)["field"], "name");
  // Nothing was deleted: not the files named by escape, not the link nor what it points to.
  EXPECT_TRUE(fs::exists(root / "beside.fake"));
  EXPECT_TRUE(fs::exists(outside));
  EXPECT_TRUE(fs::is_symlink(root / "uploads" / "link.fake"));
  EXPECT_TRUE(fs::is_directory(root / "uploads" / "folder"));
  EXPECT_EQ(stored(), (std::vector<std::string>{"folder", "kept.fake", "link.fake"}));
  fs::remove(outside);
}

// A refusal after the name's checks (here the folder's: a symlinked uploads/ that leads out of
// the data root) still reads the body before it answers: the server closed with 5 MB unread,
// and the client's send failed (EPIPE) before it could read the 403 (issue 23).
TEST_F(Uploads, ARefusedUploadIsReadWholeBeforeItsAnswer) {
  const fs::path outside = root.string() + "-outside";
  fs::create_directories(outside);
  fs::create_directory_symlink(outside, root / "uploads");
  start(/*quota=*/8 << 20);
  const std::string body(5 << 20, 'x');
  const auto deadline = std::chrono::steady_clock::now() + test::Millis(20000);
  const test::Socket s = test::start_connect(server->port());
  ASSERT_TRUE(test::wait_writable(s, deadline));
  // What curl saw: the send fails once the server has closed with the body unread (Linux still
  // hands over the answer that came before the reset, so the answer alone proves nothing).
  EXPECT_TRUE(test::send_all(
      s,
      "POST /api/v1/volumes?name=big.fake HTTP/1.1\r\nHost: 127.0.0.1\r\n"
      "Connection: close\r\nContent-Type: application/octet-stream\r\nContent-Length: " +
          std::to_string(body.size()) + "\r\n\r\n" + body,
      deadline))
      << "the server closed before it read the body";
  const auto a =
      test::parse_answers(test::read_until(s, deadline, [](const std::string&) { return false; }));
  ASSERT_EQ(a.size(), 1u) << "no answer";
  EXPECT_EQ(a[0].status, 403) << a[0].body;
  EXPECT_EQ(json::parse(a[0].body)["error"]["field"], "--data-root");
  EXPECT_TRUE(fs::is_empty(outside));
  fs::remove_all(outside);
}

TEST_F(Uploads, TurnedOffWithoutQuotaOrDataRoot) {
  start(/*quota=*/0);
  EXPECT_EQ(error_of(raw("?name=a.fake", kVolume), 403)["field"], "--upload-quota");
  server.reset();
  http::Options o;
  server = std::make_unique<test::Running>(o, test::fake_services(stats));
  EXPECT_EQ(error_of(raw("?name=a.fake", kVolume), 403)["field"], "--data-root");
  // Deleting is refused the same way: a server that takes no uploads deletes none.
  EXPECT_EQ(error_of(server->client().Delete("/api/v1/volumes/uploads/a.fake"), 403)["field"],
            "--data-root");
  server.reset();
  fs::create_directories(root / "uploads");
  std::ofstream(root / "uploads" / "a.fake") << kVolume;
  start(/*quota=*/0);
  EXPECT_EQ(error_of(server->client().Delete("/api/v1/volumes/uploads/a.fake"), 403)["field"],
            "--upload-quota");
  EXPECT_TRUE(fs::exists(root / "uploads" / "a.fake"));
}

}  // namespace
