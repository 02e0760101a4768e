// Session affinity (server/affinity, docs/deploy.md): ids that carry their owner's tag and the
// balancer's routing key, X-Ivie-Server on every answer, 503 session_lost for a session another
// process made, 409 for a key in use; and the OpenAPI document served at /api/v1/openapi.yaml.
// Depends on: server/affinity, server/http, tests/server/harness.h.
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "server/affinity/affinity.h"
#include "tests/server/harness.h"

using nlohmann::json;
using namespace ivie;

namespace {

const char* kScene = R"({"image": {"width": 32, "height": 32}})";

TEST(Affinity, IdsCarryTagAndKey) {
  const std::string tag = affinity::random_tag();
  ASSERT_EQ(tag.size(), 8u);
  EXPECT_NE(tag, affinity::random_tag());  // 32 random bits: equal once in 4e9
  const std::string id = affinity::new_session_id(tag, "");
  EXPECT_EQ(id.size(), 32u);
  EXPECT_EQ(id.substr(0, 8), tag);
  EXPECT_NO_THROW(session::check_id(id));
  EXPECT_EQ(affinity::new_session_id(tag, "0123456789abcdef01234567"),
            tag + "0123456789abcdef01234567");
  for (const char* bad : {"0123", "0123456789ABCDEF01234567", "0123456789abcdef0123456g",
                          "0123456789abcdef012345678"}) {
    try {
      affinity::new_session_id(tag, bad);
      ADD_FAILURE() << bad;
    } catch (const UserError& e) {
      EXPECT_EQ(e.field(), "X-Ivie-Session-Key");
    }
  }
  EXPECT_FALSE(affinity::made_elsewhere(id, tag));
  EXPECT_TRUE(affinity::made_elsewhere("ffffffff" + id.substr(8), tag == "ffffffff" ? "0" : tag));
  EXPECT_FALSE(affinity::made_elsewhere("not-an-id", tag));  // a bad shape stays 400
}

TEST(Affinity, InstanceIdFlag) {
  EXPECT_EQ(http::parse_options({"--instance-id", "ivie-7"}).instance_id, "ivie-7");
  EXPECT_EQ(http::parse_options({}).instance_id, "");  // the App fills in <hostname>-<pid>
  EXPECT_NE(http::usage().find("--instance-id"), std::string::npos);
  EXPECT_TRUE(http::parse_options({"--behind-balancer"}).behind_balancer);
  EXPECT_FALSE(http::parse_options({}).behind_balancer);
  EXPECT_NE(http::usage().find("--behind-balancer"), std::string::npos);
}

TEST(Affinity, OverHttp) {
  test::FakeStats stats;
  http::Options o;
  o.instance_id = "ivie-test";
  o.behind_balancer = true;  // a peer may have made a session: session_lost is possible
  test::Running server(o, test::fake_services(stats));
  auto c = server.client();
  // Every answer names the instance: JSON, errors, a route that does not exist.
  for (const char* path : {"/healthz", "/metrics", "/api/v1/volumes", "/api/v1/nothing"}) {
    auto r = c.Get(path);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->get_header_value("X-Ivie-Server"), "ivie-test") << path;
  }
  EXPECT_EQ(json::parse(c.Get("/healthz")->body)["instance"], "ivie-test");

  // A create with a routing key: the id is this server's tag, then the key.
  const httplib::Headers keyed = {{"X-Ivie-Session-Key", "00112233445566778899aabb"}};
  auto r = c.Post("/api/v1/sessions", keyed, kScene, "application/json");
  ASSERT_EQ(r->status, 201) << r->body;
  const std::string id = json::parse(r->body)["id"];
  EXPECT_EQ(id.substr(8), "00112233445566778899aabb");
  // The same key again on this server: a conflict, not a replacement of the first session.
  auto again = c.Post("/api/v1/sessions", keyed, kScene, "application/json");
  EXPECT_EQ(again->status, 409);
  EXPECT_EQ(json::parse(again->body)["error"]["code"], "session_exists");
  EXPECT_EQ(c.Get("/api/v1/sessions/" + id)->status, 200);
  auto bad =
      c.Post("/api/v1/sessions", {{"X-Ivie-Session-Key", "xyz"}}, kScene, "application/json");
  EXPECT_EQ(bad->status, 400);
  EXPECT_EQ(json::parse(bad->body)["error"]["field"], "X-Ivie-Session-Key");

  // Unknown sessions: this process's tag is 404 (ended); behind a balancer another's is 503
  // session_lost (its owner is gone), for every session route (404 on a server alone:
  // tests/server/test_bad_input.cpp).
  const std::string tag = id.substr(0, 8);
  const std::string other = (tag == "00000000" ? "11111111" : "00000000") + id.substr(8);
  EXPECT_EQ(c.Delete("/api/v1/sessions/" + id)->status, 204);
  EXPECT_EQ(c.Get("/api/v1/sessions/" + id)->status, 404);
  for (const std::string suffix : {"", "/frame", "/histogram"}) {
    auto lost = c.Get("/api/v1/sessions/" + other + suffix);
    ASSERT_TRUE(lost);
    EXPECT_EQ(lost->status, 503) << suffix;
    const json e = json::parse(lost->body)["error"];
    EXPECT_EQ(e["code"], "session_lost");
    EXPECT_EQ(e["field"], "id");
    EXPECT_FALSE(lost->has_header("Retry-After"));  // retrying cannot help: create it again
  }
  EXPECT_EQ(c.Patch("/api/v1/sessions/" + other, "{}", "application/json")->status, 503);

  // The OpenAPI document, as built from protocol/openapi.yaml.
  auto doc = c.Get("/api/v1/openapi.yaml");
  ASSERT_EQ(doc->status, 200);
  std::ifstream in(std::string(IVIE_SOURCE_ROOT) + "/protocol/openapi.yaml");
  std::stringstream file;
  file << in.rdbuf();
  EXPECT_EQ(doc->body, file.str());
  EXPECT_EQ(c.Get("/api/v1/openapi.yaml?x=1")->status, 400);
}

}  // namespace
