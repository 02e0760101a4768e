// server/auth on its own: constant-time comparison, SipHash against its published vectors,
// cookies, loopback addresses, token files and the Gate's tokens and cookies.
// Depends on: server/auth, GoogleTest.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <set>
#include <thread>

#include "renderer/core/errors.h"
#include "server/auth/auth.h"

using namespace ivie;
namespace fs = std::filesystem;

TEST(SameSecret, EqualOnlyForTheSameBytes) {
  EXPECT_TRUE(auth::same_secret("", ""));
  EXPECT_TRUE(auth::same_secret("s3cret", "s3cret"));
  EXPECT_FALSE(auth::same_secret("s3cret", "s3creT"));
  EXPECT_FALSE(auth::same_secret("s3cret", "s3cre"));  // a prefix
  EXPECT_FALSE(auth::same_secret("s3cre", "s3cret"));  // longer
  EXPECT_FALSE(auth::same_secret("s3cret", ""));
  // A NUL byte is a byte like any other (no C-string comparison that stops at it).
  EXPECT_FALSE(auth::same_secret(std::string("ab\0c", 4), std::string("ab\0d", 4)));
  EXPECT_FALSE(auth::same_secret(std::string("ab\0", 3), "ab"));
  EXPECT_FALSE(auth::same_secret("\xff\xfe", "\x7f\x7e"));  // high bits count
}

// The comparison's time must not depend on where two equal-length strings first differ: a
// difference in the first byte and one in the last take the same time (within noise). An
// early-exit memcmp over 1 MiB differs by the whole string's length (a factor of ~100 and more),
// so a factor of 3 is loose. A busy machine only adds time, and to whichever run it interrupts:
// the two are measured in turns and each keeps its fastest run, which no interruption can raise.
TEST(SameSecret, TimeDoesNotDependOnWhereTheyDiffer) {
  const std::string a(1 << 20, 'x');
  std::string first = a, last = a;
  first.front() = 'y';
  last.back() = 'y';
  const auto ns = [&](const std::string& b) {
    const auto t0 = std::chrono::steady_clock::now();
    const bool eq = auth::same_secret(a, b);
    const auto t1 = std::chrono::steady_clock::now();
    EXPECT_FALSE(eq);
    return std::chrono::duration<double, std::nano>(t1 - t0).count();
  };
  ns(first);  // warm up
  double early = 1e300, late = 1e300;
  for (int i = 0; i < 31; ++i) {
    early = std::min(early, ns(first));
    late = std::min(late, ns(last));
  }
  EXPECT_LT(late / early, 3.0) << early << " ns vs " << late << " ns";
  EXPECT_LT(early / late, 3.0) << early << " ns vs " << late << " ns";
}

// SipHash-2-4's reference vectors (Aumasson & Bernstein, the paper's appendix and the reference
// implementation's vectors.h): key 00 01 .. 0f, messages 00 01 .. (n-1).
TEST(KeyedHash, MatchesSipHash24Vectors) {
  const std::uint64_t key[2] = {0x0706050403020100ULL, 0x0f0e0d0c0b0a0908ULL};
  std::string msg;
  for (int i = 0; i < 16; ++i) msg += static_cast<char>(i);
  EXPECT_EQ(auth::keyed_hash("", key), 0x726fdb47dd0e0e31ULL);
  EXPECT_EQ(auth::keyed_hash(msg.substr(0, 1), key), 0x74f839c593dc67fdULL);
  EXPECT_EQ(auth::keyed_hash(msg.substr(0, 8), key), 0x93f5f5799a932462ULL);
  EXPECT_EQ(auth::keyed_hash(msg.substr(0, 15), key), 0xa129ca6149be45e5ULL);
}

TEST(RandomToken, Is128BitsOfHexAndFresh) {
  std::set<std::string> seen;
  for (int i = 0; i < 100; ++i) {
    const std::string t = auth::random_token();
    ASSERT_EQ(t.size(), 32u);
    EXPECT_EQ(t.find_first_not_of("0123456789abcdef"), std::string::npos) << t;
    seen.insert(t);
  }
  EXPECT_EQ(seen.size(), 100u);
}

TEST(Loopback, OnlyAddressesThisMachineAloneReaches) {
  for (const char* h : {"127.0.0.1", "127.1.2.3", "localhost", "::1"})
    EXPECT_TRUE(auth::loopback(h)) << h;
  for (const char* h : {"0.0.0.0", "::", "", "10.0.0.1", "127.0.0.1.example", "127.256.0.1",
                        "128.0.0.1", "example.org", "127.0.0"})
    EXPECT_FALSE(auth::loopback(h)) << h;
}

// RFC 7235 section 2.1: the scheme is case-insensitive and 1*SP precedes the token (issue 23:
// "bearer TOKEN" was refused).
TEST(BearerToken, SchemeInAnyCaseThenSpacesThenTheToken) {
  for (const char* h : {"Bearer s3cret", "bearer s3cret", "BEARER s3cret", "Bearer   s3cret"})
    EXPECT_EQ(auth::bearer_token(h), std::optional<std::string_view>("s3cret")) << h;
  for (const char* h : {"", "Bearer", "Bearer ", "Bearer   ", "Bearers3cret", "Basic czNjcmV0",
                        "s3cret", "Bearerx s3cret"})
    EXPECT_FALSE(auth::bearer_token(h).has_value()) << h;
}

TEST(Cookies, ParsedByNameAndSetHttpOnlyStrict) {
  EXPECT_EQ(auth::cookie_value("a=1; ivie_auth=abc; b=2", "ivie_auth"), "abc");
  EXPECT_EQ(auth::cookie_value("ivie_auth=abc", "ivie_auth"), "abc");
  EXPECT_EQ(auth::cookie_value("xivie_auth=abc", "ivie_auth"), "");
  EXPECT_EQ(auth::cookie_value("", "ivie_auth"), "");
  const std::string c = auth::set_cookie("ivie_auth", "v", std::chrono::seconds(60), false);
  EXPECT_EQ(c, "ivie_auth=v; Path=/; HttpOnly; SameSite=Strict; Max-Age=60");
  EXPECT_EQ(auth::set_cookie("ivie_auth", "v", std::chrono::seconds(60), true), c + "; Secure");
  EXPECT_NE(auth::set_cookie("ivie_auth", "", std::chrono::seconds(60), false).find("Max-Age=0"),
            std::string::npos);
}

TEST(TokenFile, RolesPerLineAndErrorsThatNeverQuoteAToken) {
  const fs::path p = fs::temp_directory_path() / ("ivie-tokens-" + auth::random_token());
  std::ofstream(p) << "# lab tokens\n\nplain1\nviewer  v2\neditor e1\n";
  const auto c = auth::read_token_file(p.string());
  ASSERT_EQ(c.size(), 3u);
  EXPECT_EQ(c[0].token, "plain1");
  EXPECT_EQ(c[0].role, auth::Role::viewer);
  EXPECT_EQ(c[1].token, "v2");
  EXPECT_EQ(c[2].token, "e1");
  EXPECT_EQ(c[2].role, auth::Role::editor);
  std::ofstream(p) << "admin s3cretvalue\n";
  try {
    auth::read_token_file(p.string());
    ADD_FAILURE() << "accepted an unknown role";
  } catch (const UserError& e) {
    EXPECT_EQ(e.field(), "--token-file");
    EXPECT_EQ(std::string(e.what()).find("s3cretvalue"), std::string::npos) << e.what();
  }
  fs::remove(p);
  EXPECT_THROW(auth::read_token_file(p.string()), UserError);
}

TEST(Gate, TokensHaveIdentitiesAndCookiesStandForThem) {
  auth::Gate g(
      {{"vvv", auth::Role::viewer}, {"eee", auth::Role::editor}, {"v2", auth::Role::viewer}},
      std::chrono::seconds(1));
  EXPECT_FALSE(g.open());
  EXPECT_EQ(g.check_token("vvv")->name, "viewer#1");
  EXPECT_EQ(g.check_token("v2")->name, "viewer#2");
  EXPECT_EQ(g.check_token("eee")->role, auth::Role::editor);
  EXPECT_FALSE(g.check_token("vv"));
  EXPECT_FALSE(g.check_token(""));
  const std::string cookie = g.issue_cookie(*g.check_token("eee"));
  EXPECT_EQ(cookie.size(), 32u);
  EXPECT_EQ(g.check_cookie(cookie)->name, "editor#1");
  EXPECT_FALSE(g.check_cookie(cookie.substr(0, 31) + (cookie.back() == 'a' ? "b" : "a")));
  EXPECT_FALSE(g.check_cookie("vvv"));  // a token is not a cookie
  const std::string other = g.issue_cookie(*g.check_token("vvv"));
  g.revoke_cookie(other);
  EXPECT_FALSE(g.check_cookie(other));
  std::this_thread::sleep_for(std::chrono::milliseconds(1100));  // the TTL is 1 s
  EXPECT_FALSE(g.check_cookie(cookie));
  EXPECT_TRUE(auth::Gate({}, std::chrono::seconds(1)).open());
}

TEST(Gate, HoldsAtMostItsLimitOfCookies) {
  auth::Gate g({{"t", auth::Role::viewer}}, std::chrono::seconds(60), 3);
  const auto who = *g.check_token("t");
  const std::string first = g.issue_cookie(who);
  for (int i = 0; i < 5; ++i) g.issue_cookie(who);
  EXPECT_EQ(g.cookies(), 3u);
  EXPECT_FALSE(g.check_cookie(first));  // the oldest went first
}
