// Regression tests of the server's hardening (issue 9): text that is not UTF-8, numbers JSON
// cannot hold, chunked bodies, Range, NUL in names, one copy per file whatever its spelling,
// chain parameters checked where they are set, memory parts, slow and greedy clients.
// Depends on: server (in-process, stand-in renderers), cpp-httplib, POSIX sockets, GoogleTest.
#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdio>
#include <future>
#include <limits>
#include <nlohmann/json.hpp>
#include <thread>

#include "../volume/files.h"
#include "harness.h"
#include "renderer/filters/scratch.h"
#include "server/memory/memory.h"
#include "server/store/store.h"

using namespace ivie;
using nlohmann::json;
namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

namespace {

struct DataRoot {
  fs::path root = fs::temp_directory_path() / ("ivie-hardening-" + session::random_id());
  DataRoot() {
    fs::create_directories(root / "sub");
    std::ofstream(root / "a.vol") << "FAKE 16 16 16";
  }
  ~DataRoot() { fs::remove_all(root); }
};

// A raw connection for what a client library will not send.
class Raw {
 public:
  explicit Raw(int port) : fd_(socket(AF_INET, SOCK_STREAM, 0)) {
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    ok_ = connect(fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
  }
  ~Raw() { close(fd_); }
  bool ok() const { return ok_; }
  void send_text(const std::string& s) { (void)!::send(fd_, s.data(), s.size(), MSG_NOSIGNAL); }
  // What arrives until the server closes or `timeout` passes.
  std::string read_all(std::chrono::milliseconds timeout) {
    std::string out;
    const auto end = Clock::now() + timeout;
    while (Clock::now() < end) {
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, 50) <= 0) continue;
      char buf[4096];
      const ssize_t n = recv(fd_, buf, sizeof buf, 0);
      if (n <= 0) break;
      out.append(buf, static_cast<std::size_t>(n));
    }
    return out;
  }
  // True if the server has answered or closed the connection: something to read now.
  bool heard_from() const {
    pollfd p{fd_, POLLIN, 0};
    return poll(&p, 1, 0) > 0;
  }
  // True once the server has closed the connection (within `timeout`).
  bool closed_within(std::chrono::milliseconds timeout) {
    const auto end = Clock::now() + timeout;
    while (Clock::now() < end) {
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, 50) > 0) {
        char c;
        if (recv(fd_, &c, 1, MSG_PEEK) <= 0) return true;
        (void)recv(fd_, &c, 1, 0);
      }
    }
    return false;
  }

 private:
  int fd_;
  bool ok_ = false;
};

json error_of(const httplib::Result& r, int status) {
  EXPECT_TRUE(r);
  if (!r) return {};
  EXPECT_EQ(r->status, status) << r->body;
  return json::parse(r->body)["error"];  // throws (fails the test) when not JSON
}

struct Hardening : ::testing::Test {
  test::FakeStats stats;
  DataRoot data;
  http::Options options() {
    http::Options o;
    o.data_root = data.root;
    return o;
  }
};

}  // namespace

TEST_F(Hardening, InvalidUtf8AnywhereIsAnsweredAndTheServerLives) {
  test::Running s(options(), test::fake_services(stats));
  auto c = s.client();
  // Each of these ended the process (nlohmann type_error 316 from dumping the echoed bytes).
  EXPECT_EQ(error_of(c.Get("/%ff%fe"), 404)["field"], "path");
  EXPECT_EQ(error_of(c.Get("/api/v1/volumes?%ff=1"), 400)["code"], "bad_query");
  std::string deep = "/api/v1/sessions/%ff";
  for (int i = 0; i < 31; ++i) deep += "/%ff";
  EXPECT_EQ(error_of(c.Get(deep), 404)["code"], "not_found");
  for (const char* bad : {"\xFF\xFE", "\xC3\x28"}) {
    const std::string path = std::string(R"({"volume":{"path":")") + bad + "\"}}";
    EXPECT_EQ(error_of(c.Post("/api/v1/sessions", path, "application/json"), 400)["code"],
              "bad_json");
    const std::string op = std::string(R"({"transfer":{"chain":[{"op":")") + bad + "\"}]}}";
    EXPECT_EQ(error_of(c.Post("/api/v1/render", op, "application/json"), 400)["field"], "body");
  }
  Raw raw(s.port());
  ASSERT_TRUE(raw.ok());
  raw.send_text("GET /api/v1/\xFF HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n");
  const std::string answer = raw.read_all(std::chrono::seconds(5));
  EXPECT_NE(answer.find("HTTP/1.1 404"), std::string::npos) << answer;
  EXPECT_TRUE(json::accept(answer.substr(answer.find("\r\n\r\n") + 4)));
  EXPECT_EQ(c.Get("/healthz")->status, 200);
}

TEST_F(Hardening, NumbersJsonCannotHoldAre400NamingTheField) {
  test::Running s(options(), test::fake_services(stats));
  auto c = s.client();
  EXPECT_EQ(error_of(c.Post("/api/v1/sessions", R"({"camera":{"zoom":1e999}})", "application/json"),
                     400)["field"],
            "camera.zoom");
  EXPECT_EQ(error_of(c.Post("/api/v1/render",
                            R"({"transfer":{"colormap":[[0,0,0,0,0],[1e999,1,1,1,1]]}})",
                            "application/json"),
                     400)["field"],
            "transfer.colormap[1][0]");
}

TEST_F(Hardening, OneResidentCopyWhateverTheSpellingAndNoNul) {
  test::Running s(options(), test::fake_services(stats));
  auto c = s.client();
  for (const char* name : {"a.vol", "./a.vol", "sub/../a.vol", "sub/.././a.vol"}) {
    const json scene = {{"volume", {{"path", name}}}};
    EXPECT_EQ(c.Post("/api/v1/sessions", scene.dump(), "application/json")->status, 201) << name;
  }
  const json h = json::parse(c.Get("/healthz")->body);
  // One 16^3 uint8 volume (and nothing else resident: the listing was never asked for).
  EXPECT_EQ(h["memory"]["parts"]["volumes"]["bytes"], 16 * 16 * 16);
  const json nul = {{"volume", {{"path", std::string("a.vol\0.txt", 9)}}}};
  EXPECT_EQ(error_of(c.Post("/api/v1/sessions", nul.dump(), "application/json"), 400)["field"],
            "volume.path");
}

TEST_F(Hardening, ChainParametersAreCheckedWhereTheyAreSet) {
  test::Running s(options(), test::fake_services(stats));
  auto c = s.client();
  auto r = c.Post("/api/v1/sessions", json::object().dump(), "application/json");
  const std::string id = json::parse(r->body)["id"];
  // The demo's z spacing is 0.5: sigma 40 physical units is 80 voxels, beyond the limit. It was
  // accepted here and then every frame was 400.
  const json patch = {
      {"transfer",
       {{"chain", {{{"op", "gaussian"}, {"sigma", {1, 1, 40}}, {"units", "physical"}}}}}}};
  EXPECT_EQ(
      error_of(c.Patch("/api/v1/sessions/" + id, patch.dump(), "application/json"), 400)["field"],
      "transfer.chain[0].sigma[2]");
  EXPECT_EQ(c.Get("/api/v1/sessions/" + id + "/frame")->status, 200);  // the old scene stands
}

TEST_F(Hardening, ChunkedBodiesAreRefusedAndRangeIsIgnored) {
  test::Running s(options(), test::fake_services(stats));
  {
    Raw raw(s.port());
    raw.send_text(
        "POST /api/v1/render HTTP/1.1\r\nHost: x\r\nTransfer-Encoding: chunked\r\n"
        "Content-Type: application/json\r\n\r\n2\r\n{}\r\n0\r\n\r\n");
    const std::string answer = raw.read_all(std::chrono::seconds(5));
    EXPECT_NE(answer.find("HTTP/1.1 411"), std::string::npos) << "[" << answer << "]";
    EXPECT_NE(answer.find("\"field\":\"Transfer-Encoding\""), std::string::npos) << answer;
  }
  auto c = s.client();
  // The whole document, not its first 11 bytes (/healthz's malloc figures change between two
  // calls, so its size is no reference).
  const auto ranged = c.Get("/healthz", {{"Range", "bytes=0-10"}});
  ASSERT_TRUE(ranged);
  EXPECT_EQ(ranged->status, 200);
  EXPECT_GT(ranged->body.size(), 11u);
  EXPECT_TRUE(json::parse(ranged->body).contains("memory")) << ranged->body;
  const auto bad = c.Get("/healthz", {{"Range", "bytes=x-"}});
  ASSERT_TRUE(bad);
  EXPECT_EQ(bad->status, 416);
  EXPECT_EQ(json::parse(bad->body)["error"]["field"], "Range");
}

using memory::kSanitizerMalloc;

TEST_F(Hardening, MemoryPartsAreReported) {
  test::Running s(options(), test::fake_services(stats));
  auto c = s.client();
  const json h = json::parse(c.Get("/healthz")->body);
  const auto plan = http::plan_memory(options());
  EXPECT_EQ(h["memory"]["parts"]["volumes"]["budget"], plan.volumes);
  EXPECT_EQ(h["memory"]["parts"]["chain"]["budget"], plan.chain);
  EXPECT_EQ(h["memory"]["parts"]["scratch"]["budget"], plan.scratch);
  EXPECT_EQ(plan.volumes + plan.chain + plan.scratch + plan.gl + plan.frames,
            options().memory_budget);
  // malloc's own figures beside the parts: what resident memory no part accounts for is made of.
  for (const char* kind : {"in_use", "free", "heap", "mapped"})
    EXPECT_TRUE(h["memory"]["allocator"][kind].is_number_unsigned()) << kind << " " << h.dump();
  if (!kSanitizerMalloc) {
    EXPECT_GT(h["memory"]["allocator"]["in_use"].get<double>(), 0);
  }
  const std::string m = c.Get("/metrics")->body;
  EXPECT_NE(m.find("ivie_memory_bytes{part=\"frames\"}"), std::string::npos) << m;
  EXPECT_NE(m.find("ivie_allocator_bytes{kind=\"in_use\"}"), std::string::npos) << m;
}

// The filters' recycled buffers were resident memory that no part counted (the ~450 MB of issue
// 23's soak, at 0 sessions): they are a part of their own, within its share, and once no session
// is open the janitor gives them back to the system.
TEST_F(Hardening, IdleFilterBuffersAreCountedAndGivenBackWhenNoSessionIsOpen) {
  test::Running s(options(), test::fake_services(stats));
  auto c = s.client();
  const auto scratch = [&] {
    return json::parse(c.Get("/healthz")->body)["memory"]["parts"]["scratch"]["bytes"];
  };
  auto r = c.Post("/api/v1/sessions", R"({"volume":{"path":"a.vol"}})", "application/json");
  ASSERT_EQ(r->status, 201) << r->body;
  const std::size_t bytes = std::size_t{32} << 20;
  ASSERT_LE(bytes, http::plan_memory(options()).scratch);
  filters::recycle_bytes(std::vector<std::byte>(bytes));  // what a chain's temporaries leave
  EXPECT_EQ(scratch(), bytes);
  EXPECT_EQ(filters::pool_capacity(), http::plan_memory(options()).scratch);
  ASSERT_EQ(c.Delete("/api/v1/sessions/" + json::parse(r->body)["id"].get<std::string>())->status,
            204);
  // The janitor gives memory back every 5 s; 30 s only ends a test whose janitor never does.
  const auto until = Clock::now() + std::chrono::seconds(30);
  while (scratch() != 0 && Clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(scratch(), 0u);
  EXPECT_EQ(filters::pooled_bytes(), 0u);
}

TEST_F(Hardening, TricklingClientsAreCutOffAndHealthzStaysQuick) {
  auto o = options();
  o.request_timeout = std::chrono::milliseconds(3000);
  test::Running s(o, test::fake_services(stats));
  std::vector<std::unique_ptr<Raw>> slow;
  for (int i = 0; i < 64; ++i) {
    slow.push_back(std::make_unique<Raw>(s.port()));
    slow.back()->send_text("GET /healthz HTTP/1.1\r\n");  // and never the rest
  }
  auto c = s.client();
  EXPECT_EQ(c.Get("/healthz")->status, 200);
  // Answered while every slow client still holds its connection: /healthz did not wait for them
  // to be cut off (3 s, a hundred times what the answer takes; no clock is compared).
  for (auto& r : slow) EXPECT_FALSE(r->heard_from());
  // A client sending a header byte every 200 ms never hits the 5 s per-read timeout; the total
  // request time cuts it off (3 s, watched every 250 ms). The loop gives up after 60 bytes
  // (12 s and more): a client never cut off fails, however busy the machine.
  Raw trickle(s.port());
  bool cut = false;
  for (int i = 0; i < 60 && !cut; ++i) {
    trickle.send_text("X");
    cut = trickle.closed_within(std::chrono::milliseconds(200));
  }
  EXPECT_TRUE(cut);
  for (auto& r : slow) EXPECT_TRUE(r->closed_within(std::chrono::seconds(5)));
}

TEST_F(Hardening, ConnectionsPerClientAreCappedAndBurstsAreNotReset) {
  auto o = options();
  o.max_connections_per_client = 4;
  test::Running s(o, test::fake_services(stats));
  std::vector<std::unique_ptr<Raw>> held;
  for (int i = 0; i < 4; ++i) held.push_back(std::make_unique<Raw>(s.port()));
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // accepted and registered
  Raw fifth(s.port());
  const std::string answer = fifth.read_all(std::chrono::seconds(3));
  EXPECT_NE(answer.find("503"), std::string::npos) << answer;
  EXPECT_NE(answer.find("too_many_connections"), std::string::npos) << answer;
  held.clear();
  std::this_thread::sleep_for(std::chrono::milliseconds(600));  // the watchdog forgets them
  EXPECT_EQ(s.client().Get("/healthz")->status, 200);
}

TEST_F(Hardening, ABurstOfConnectsIsAccepted) {
  test::Running s(options(), test::fake_services(stats));
  // The library listens with a backlog of 5: 64 connects at once overflowed it (resets).
  std::vector<std::unique_ptr<Raw>> burst;
  for (int i = 0; i < 64; ++i) burst.push_back(std::make_unique<Raw>(s.port()));
  int answered = 0;
  for (auto& r : burst)
    r->send_text("GET /healthz HTTP/1.1\r\nHost: x\r\nConnection: close\r\n\r\n");
  for (auto& r : burst)
    answered += r->read_all(std::chrono::seconds(10)).find("200 OK") != std::string::npos;
  EXPECT_EQ(answered, 64);
}

TEST_F(Hardening, OneRoundTripFramePatchesAndRenders) {
  test::Running s(options(), test::fake_services(stats));
  auto c = s.client();
  const std::string id = json::parse(
      c.Post("/api/v1/sessions", json::object().dump(), "application/json")->body)["id"];
  const std::string url = "/api/v1/sessions/" + id + "/frame?motion=1";
  auto r = c.Post(url, R"({"camera":{"azimuth_deg":40}})", "application/json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "image/jpeg");
  EXPECT_EQ(r->get_header_value("X-Ivie-Scene-Version"), "2");
  EXPECT_EQ(r->get_header_value("X-Ivie-Motion"), "1");
  const json scene = json::parse(c.Get("/api/v1/sessions/" + id)->body);
  EXPECT_EQ(scene["camera"]["azimuth_deg"], 40);
  // A bad patch renders nothing and changes nothing; an empty body renders the scene as it is.
  EXPECT_EQ(error_of(c.Post(url, R"({"camera":{"zoom":-1}})", "application/json"), 400)["field"],
            "camera.zoom");
  EXPECT_EQ(error_of(c.Post(url + "&bogus=1", R"({"camera":{"zoom":2}})", "application/json"),
                     400)["field"],
            "bogus");
  auto again = c.Post(url, "", "application/json");
  EXPECT_EQ(again->status, 200);
  EXPECT_EQ(again->get_header_value("X-Ivie-Scene-Version"), "2");
}

TEST_F(Hardening, HopelessReferenceFramesAreRefusedByTheirCost) {
  auto o = options();
  o.max_frame_ms = std::chrono::milliseconds(1000);
  test::Running s(o, test::fake_services(stats));
  auto c = s.client();
  // 4096^2 rays through the demo (radius ~35 units) at 0.01 unit steps: ~6e10 samples, hours.
  const json huge = {{"render", {{"method", "reference"}, {"step", 0.01}}},
                     {"image", {{"width", 4096}, {"height", 4096}}}};
  const json e = error_of(c.Post("/api/v1/render", huge.dump(), "application/json"), 422);
  EXPECT_EQ(e["code"], "too_costly");
  EXPECT_EQ(e["field"], "render.step");
  EXPECT_EQ(stats.renders, 0);  // refused before it took the render thread
  // A small one is admitted (and then refused only because the stand-in renders slices2d).
  const json small = {{"render", {{"method", "reference"}}},
                      {"image", {{"width", 32}, {"height", 32}}}};
  EXPECT_EQ(error_of(c.Post("/api/v1/render", small.dump(), "application/json"), 422)["code"],
            "unsupported");
}

// Issue 23's gzip bomb (1 MB on disk, 1 GiB inflated) through the server: under a 1 GiB budget
// (576 MiB of it for volumes) it is refused from its header, naming the budget, before the
// loader runs. Had it been inflated, the peak resident set would have grown by 1 GiB.
TEST_F(Hardening, AGzipBombIsRefusedAtTheVolumeBudgetBeforeItIsRead) {
  std::ofstream(data.root / "bomb.nrrd", std::ios::binary)
      << "NRRD0004\ntype: uchar\ndimension: 3\nsizes: 1024 1024 1024\nencoding: gzip\n\n"
      << test::gzip_zeros(std::size_t{1} << 30);
  http::Services services = test::fake_services(stats);
  services.volumes = store::default_source();
  auto loads = std::make_shared<std::atomic<int>>(0);
  services.volumes.load = [load = services.volumes.load, loads](const fs::path& p,
                                                                std::size_t budget, int time) {
    ++*loads;
    return load(p, budget, time);
  };
  auto o = options();
  o.memory_budget = std::size_t{1} << 30;
  test::Running s(o, std::move(services));
  auto c = s.client();
  const std::size_t peak = test::peak_resident_bytes();
  const json e = error_of(
      c.Post("/api/v1/sessions", R"({"volume":{"path":"bomb.nrrd"}})", "application/json"), 507);
  EXPECT_EQ(e["code"], "over_memory_budget");
  EXPECT_NE(e["message"].get<std::string>().find("memory budget"), std::string::npos) << e;
  EXPECT_EQ(*loads, 0) << "the loader ran";
  // A sanitizer's own allocator and shadow memory move the peak by hundreds of MB (TSan: 230).
  if (!kSanitizerMalloc) {
    EXPECT_LT(test::peak_resident_bytes(), peak + (std::size_t{64} << 20));
  }
  EXPECT_EQ(json::parse(c.Get("/healthz")->body)["memory"]["parts"]["volumes"]["bytes"], 0u);
}

TEST_F(Hardening, ATimePointTheVolumeLacksIsRefusedNotReplaced) {
  test::Running s(options(), test::fake_services(stats));
  auto c = s.client();
  EXPECT_EQ(error_of(c.Post("/api/v1/sessions", R"({"volume":{"time":3}})", "application/json"),
                     400)["field"],
            "volume.time");
  EXPECT_EQ(c.Post("/api/v1/sessions", R"({"volume":{"time":0}})", "application/json")->status,
            201);
}

// "What was seen" 11: NaN and +-Inf voxels made the histogram's lo/hi NaN, which JSON writes as
// null. They are the range of the finite samples, and the others are counted apart. A 4^3 float
// NRRD (the real loaders) of v[i] = i/2 - 3 with two NaNs, one +Inf and one -Inf: the finite
// range is v[1] = -2.5 .. v[62] = 28, and the bins hold the 60 finite samples.
TEST_F(Hardening, HistogramsOfNonFiniteVoxelsAreFiniteAndCountThem) {
  std::vector<float> v(64);
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = static_cast<float>(i) * 0.5f - 3.0f;
  v[0] = v[5] = std::numeric_limits<float>::quiet_NaN();
  v[10] = std::numeric_limits<float>::infinity();
  v[63] = -std::numeric_limits<float>::infinity();
  {
    std::ofstream f(data.root / "nonfinite.nrrd", std::ios::binary);
    f << "NRRD0004\ntype: float\ndimension: 3\nsizes: 4 4 4\nencoding: raw\nendian: little\n\n";
    f.write(reinterpret_cast<const char*>(v.data()),
            static_cast<std::streamsize>(v.size() * sizeof(float)));
  }
  http::Services services = test::fake_services(stats);
  services.volumes = store::default_source();
  test::Running s(options(), std::move(services));
  auto c = s.client();
  auto r = c.Post("/api/v1/sessions", R"({"volume":{"path":"nonfinite.nrrd"}})", "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const std::string id = json::parse(r->body)["id"];
  r = c.Get("/api/v1/sessions/" + id + "/histogram?bins=16");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const json h = json::parse(r->body);
  ASSERT_TRUE(h["lo"].is_number()) << h["lo"];
  ASSERT_TRUE(h["hi"].is_number()) << h["hi"];
  // The samples are exact in float: the range is exact too.
  EXPECT_EQ(h["lo"].get<double>(), -2.5);
  EXPECT_EQ(h["hi"].get<double>(), 28.0);
  EXPECT_EQ(h["nonfinite"]["nan"], 2);
  EXPECT_EQ(h["nonfinite"]["pos_inf"], 1);
  EXPECT_EQ(h["nonfinite"]["neg_inf"], 1);
  std::uint64_t counted = 0;
  for (const auto& n : h["counts"]) counted += n.get<std::uint64_t>();
  EXPECT_EQ(counted, 60u);
}

// "What was seen" 5: a large load (a 1 MB gzip NRRD that inflates to 1 GiB: 18-20 s) held the
// store's one load mutex throughout, so every other load waited behind it. The stand-in load
// of big.vol waits at a gate the test opens, so the load is in progress for exactly as long as
// the test looks (a real inflate's duration depends on the machine's load and could end before
// the probes, passing without testing anything). Meanwhile a loaded session's frame and a load
// of another file answer at once.
TEST_F(Hardening, ALoadInProgressBlocksNeitherOtherLoadsNorFrames) {
  std::ofstream(data.root / "big.vol") << "FAKE 16 16 16";
  std::ofstream(data.root / "b.vol") << "FAKE 8 8 8";
  std::promise<void> gate;
  std::shared_future<void> open = gate.get_future().share();
  auto big_started = std::make_shared<std::atomic<bool>>(false);
  http::Services services = test::fake_services(stats);
  services.volumes.load = [load = services.volumes.load, open, big_started](
                              const fs::path& p, std::size_t budget, int time) {
    if (p.filename() == "big.vol") {
      *big_started = true;
      open.wait();
    }
    return load(p, budget, time);
  };
  test::Running s(options(), std::move(services));
  auto c = s.client();
  // Probes give up after 5 s: the old store held them until the gate opened (never, here).
  c.set_read_timeout(5, 0);
  const std::string image = R"("image":{"width":64,"height":64})";
  auto r = c.Post("/api/v1/sessions", R"({"volume":{"path":"a.vol"},)" + image + "}",
                  "application/json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 201) << r->body;
  const std::string id = json::parse(r->body)["id"];
  ASSERT_EQ(c.Get("/api/v1/sessions/" + id + "/frame")->status, 200);
  const std::size_t held_before =
      json::parse(c.Get("/healthz")->body)["memory"]["parts"]["volumes"]["bytes"];
  ASSERT_GT(held_before, 0u);

  std::atomic<int> big_status{0};
  std::thread big([&] {
    auto b = s.client().Post("/api/v1/sessions", R"({"volume":{"path":"big.vol"}})",
                             "application/json");
    big_status = b ? b->status : -1;
  });
  // Opens the gate and joins, at the latest when a failed assertion leaves (before the server
  // stops).
  struct Release {
    std::promise<void>& gate;
    std::thread& t;
    void now() {
      if (!t.joinable()) return;
      gate.set_value();
      t.join();
    }
    ~Release() { now(); }
  } release{gate, big};
  const auto until = Clock::now() + std::chrono::seconds(10);
  while (!*big_started && Clock::now() < until)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_TRUE(*big_started) << "the big load never started";
  // The load in progress is counted: its reservation (big.vol's declared samples, as many as
  // a.vol's) beside the resident a.vol, before a byte of it has been read or inflated.
  EXPECT_EQ(json::parse(c.Get("/healthz")->body)["memory"]["parts"]["volumes"]["bytes"],
            2 * held_before);

  // A new view (not in the frame cache): rendered while big.vol loads. The gate stays shut
  // until release.now(): a probe that waited for big.vol would wait for ever and fail on the
  // client's read timeout, so no clock is needed.
  r = c.Post("/api/v1/sessions/" + id + "/frame", R"({"camera":{"azimuth_deg":40}})",
             "application/json");
  ASSERT_TRUE(r) << "no frame while another load was in progress";
  EXPECT_EQ(r->status, 200) << r->body;
  r = c.Post("/api/v1/sessions", R"({"volume":{"path":"b.vol"}})", "application/json");
  ASSERT_TRUE(r) << "a load of another file waited for the one in progress";
  EXPECT_EQ(r->status, 201) << r->body;
  EXPECT_EQ(big_status, 0) << "big.vol's load finished before the gate opened";
  release.now();
  EXPECT_EQ(big_status, 201) << "the big load, once let through";
}
