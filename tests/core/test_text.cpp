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
