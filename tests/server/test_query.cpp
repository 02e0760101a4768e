// Tests of what a client sends, read in one place (server/http/query): UTF-8 hygiene against an
// independent check, query parsing, JSON bodies whose errors name the field.
// Depends on: server/http, GoogleTest.
#include <gtest/gtest.h>

#include <random>

#include "renderer/core/errors.h"
#include "server/http/errors.h"
#include "server/http/query.h"

using namespace ivie;
using namespace ivie::http;

namespace {
// An independent validity check: decode by the RFC 3629 table, reject what it excludes.
bool valid_utf8(const std::string& s) {
  for (std::size_t i = 0; i < s.size();) {
    const auto c = static_cast<unsigned char>(s[i]);
    std::uint32_t cp = 0;
    std::size_t n = 0;
    if (c < 0x80)
      cp = c, n = 1;
    else if ((c & 0xE0) == 0xC0)
      cp = c & 0x1F, n = 2;
    else if ((c & 0xF0) == 0xE0)
      cp = c & 0x0F, n = 3;
    else if ((c & 0xF8) == 0xF0)
      cp = c & 0x07, n = 4;
    else
      return false;
    if (i + n > s.size()) return false;
    for (std::size_t k = 1; k < n; ++k) {
      const auto b = static_cast<unsigned char>(s[i + k]);
      if ((b & 0xC0) != 0x80) return false;
      cp = (cp << 6) | (b & 0x3F);
    }
    const std::uint32_t min[] = {0, 0, 0x80, 0x800, 0x10000};
    if (cp < min[n] || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return false;
    i += n;
  }
  return true;
}

std::string field_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const UserError& e) {
    return e.field();
  }
  return "(no error)";
}
}  // namespace

TEST(Utf8Safe, KeepsValidTextAndReplacesEveryBadByte) {
  EXPECT_EQ(utf8_safe("plain ascii"), "plain ascii");
  EXPECT_EQ(utf8_safe("10 \xC2\xB5m \xE2\x82\xAC \xF0\x9F\x94\xAC"),
            "10 \xC2\xB5m \xE2\x82\xAC \xF0\x9F\x94\xAC");
  const std::string r = "\xEF\xBF\xBD";
  EXPECT_EQ(utf8_safe("\xFF\xFE"), r + r);
  EXPECT_EQ(utf8_safe("\xC3\x28"), r + "(");                // a lead byte without its continuation
  EXPECT_EQ(utf8_safe("\xC0\xAF"), r + r);                  // overlong '/'
  EXPECT_EQ(utf8_safe("\xED\xA0\x80"), r + r + r);          // a UTF-16 surrogate
  EXPECT_EQ(utf8_safe("\xF4\x90\x80\x80"), r + r + r + r);  // above U+10FFFF
  EXPECT_EQ(utf8_safe("a\nb\rc\x1b"), "a" + r + "b" + r + "c" + r);  // no forged log lines
  EXPECT_EQ(utf8_safe(std::string("a\0b", 3)), "a" + r + "b");
}

TEST(Utf8Safe, AnyBytesBecomeValidUtf8ThatErrorBodiesCanHold) {
  std::mt19937 rng(7);
  for (int t = 0; t < 2000; ++t) {
    std::string s(static_cast<std::size_t>(rng() % 24), '\0');
    for (char& c : s) c = static_cast<char>(rng());
    const std::string safe = utf8_safe(s);
    ASSERT_TRUE(valid_utf8(safe)) << t;
    // The error body used to throw nlohmann's type_error 316 (and end the process) on such text.
    EXPECT_NO_THROW(error_body({400, "bad_query", s, s}));
    EXPECT_NE(error_body({400, "bad_query", s, s}).find("\"field\""), std::string::npos);
  }
}

TEST(Query, DecodesChecksAndRefuses) {
  const Query q = parse_query("/x?a=1&b=%41%2b+c&&", {"a", "b"});
  EXPECT_EQ(q.at("a"), "1");
  EXPECT_EQ(q.at("b"), "A+ c");
  EXPECT_EQ(percent_decode("%4"), "%4");
  EXPECT_EQ(percent_decode("%zz%41"), "%zzA");
  EXPECT_EQ(field_of([] { parse_query("/x?c=1", {"a"}); }), "c");
  EXPECT_EQ(field_of([] { parse_query("/x?a=1&a=2", {"a"}); }), "a");
  // A decoded key of raw bytes is named as it is (the error body makes it safe).
  EXPECT_EQ(field_of([] { parse_query("/x?%ff=1", {"a"}); }), "\xFF");
}

TEST(JsonBody, NamesTheFieldOfAnUnrepresentableNumber) {
  EXPECT_EQ(field_of([] { parse_json_body(R"({"camera":{"zoom":1e999}})"); }), "camera.zoom");
  EXPECT_EQ(field_of([] { parse_json_body(R"({"camera":{"zoom":-1e999}})"); }), "camera.zoom");
  EXPECT_EQ(field_of([] {
              parse_json_body(R"({"transfer":{"colormap":[[0,0,0,0,0],[1e999,1,1,1,1]]}})");
            }),
            "transfer.colormap[1][0]");
  EXPECT_EQ(field_of([] { parse_json_body(R"({"a":[1,{"b":[2,3,1e400]}]})"); }), "a[1].b[2]");
  EXPECT_EQ(field_of([] { parse_json_body("{\"volume\":{\"path\":\"\xFF\xFE\"}}"); }), "body");
  EXPECT_EQ(field_of([] { parse_json_body("[1]"); }), "body");
  EXPECT_EQ(field_of([] { parse_json_body(""); }), "body");
  EXPECT_EQ(parse_json_body(R"({"a":[1,{"b":2}]})")["a"][1]["b"], 2);
}
