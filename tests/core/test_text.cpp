// parse_number: the one reader of numbers in flags, query parameters and file headers.
#include <gtest/gtest.h>

#include "renderer/core/text.h"

TEST(Text, ParsesWholeFiniteNumbers) {
  EXPECT_EQ(ivie::parse_number("42"), 42.0);
  EXPECT_EQ(ivie::parse_number(" -0.5\r"), -0.5);
  EXPECT_EQ(ivie::parse_number("+1e3"), 1000.0);
  EXPECT_EQ(ivie::parse_number("0.2417"), 0.2417);
}

TEST(Text, RejectsEverythingElse) {
  for (const char* bad : {"", " ", "12abc", "1,5", "inf", "nan", "1e999", "--1", "0x10", "+"})
    EXPECT_FALSE(ivie::parse_number(bad).has_value()) << "'" << bad << "'";
}

TEST(ValidUtf8, AcceptsWellFormedAndRefusesEveryMalformedKind) {
  // Well-formed: ASCII, 2-, 3- and 4-byte sequences up to U+10FFFF, and the empty string.
  for (const char* s :
       {"", "plain", "\xC2\xB5m", "\xE2\x82\xAC", "\xF0\x9D\x84\x9E", "\xF4\x8F\xBF\xBF"})
    EXPECT_TRUE(ivie::valid_utf8(s)) << s;
  // RFC 3629's malformed kinds: lone continuation, bad lead bytes, truncation at the end,
  // overlong forms, UTF-16 surrogates, past U+10FFFF, a non-continuation inside a sequence.
  for (const char* s : {"\x80", "\xFF", "\xFE", "a\xC3", "\xE2\x82", "\xC0\x80", "\xE0\x80\xAF",
                        "\xF0\x80\x80\xAF", "\xED\xA0\x80", "\xF4\x90\x80\x80", "\xC3\x28"})
    EXPECT_FALSE(ivie::valid_utf8(s)) << s;
}
