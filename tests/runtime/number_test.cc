// dag/number.h: the one reading of a number on a command line.
#include "dag/number.h"

#include <gtest/gtest.h>

#include <string>

namespace {

TEST(ReadNumberTest, ReadsDecimals) {
  const std::pair<const char*, double> cases[] = {
      {"0", 0.0},    {"42", 42.0},   {"-3", -3.0},    {"+3", 3.0},
      {"2.5", 2.5},  {"2.", 2.0},    {".5", 0.5},     {"-.5", -0.5},
      {"1e3", 1000}, {"1E-2", 0.01}, {"1.5e+2", 150}, {"1e-400", 0.0}};
  for (const auto& [text, want] : cases) {
    double got = -99.0;
    EXPECT_EQ(dag::ReadNumber(text, &got), dag::NumberText::kFinite) << text;
    EXPECT_EQ(got, want) << text;
  }
}

TEST(ReadNumberTest, RefusesWhatStrtodWouldRead) {
  // strtod reads all of these (hex, leading spaces, words): ReadNumber none.
  for (const char* text :
       {"0x10", "0X1p3", " 5", "\t5", "5 ", "", "+", "-", ".", "e5", "1e",
        "1e+", "1.2.3", "1_000", "abc", "5x", "--5", "1,5"}) {
    double got = -99.0;
    EXPECT_EQ(dag::ReadNumber(text, &got), dag::NumberText::kNotANumber)
        << "'" << text << "'";
    EXPECT_EQ(got, -99.0) << text;  // untouched
  }
}

TEST(ReadNumberTest, TellsNonFiniteApart) {
  // As dagc's settings: the words after any signs, any case, and decimals
  // beyond a double's range.
  for (const char* text : {"nan", "NaN", "-nan", "inf", "+Inf", "-infinity",
                           "INFINITY", "++inf", "1e400", "-1e999"}) {
    double got = -99.0;
    EXPECT_EQ(dag::ReadNumber(text, &got), dag::NumberText::kNonFinite) << text;
    EXPECT_EQ(got, -99.0) << text;
  }
  // Not words of that kind.
  double got = 0.0;
  EXPECT_EQ(dag::ReadNumber("nan1", &got), dag::NumberText::kNotANumber);
  EXPECT_EQ(dag::ReadNumber(" inf", &got), dag::NumberText::kNotANumber);
}

TEST(ReadNumberTest, AViewNeedNotEndTheString) {
  const std::string text = "12345";
  double got = 0.0;
  ASSERT_TRUE(
      dag::ParseFiniteNumber(std::string_view(text).substr(0, 2), &got));
  EXPECT_EQ(got, 12.0);
}

TEST(ParseWholeNumberTest, WholeAndInRange) {
  long long n = -1;
  EXPECT_TRUE(dag::ParseWholeNumber("200", 10, 1000, &n));
  EXPECT_EQ(n, 200);
  EXPECT_TRUE(dag::ParseWholeNumber("2e2", 10, 1000, &n));
  EXPECT_EQ(n, 200);
  EXPECT_TRUE(dag::ParseWholeNumber("10", 10, 1000, &n));
  EXPECT_EQ(n, 10);
  EXPECT_TRUE(dag::ParseWholeNumber("1000", 10, 1000, &n));
  EXPECT_EQ(n, 1000);
  n = -1;
  for (const char* text :
       {"9", "1001", "2.5", "0x20", " 20", "nan", "inf", ""}) {
    EXPECT_FALSE(dag::ParseWholeNumber(text, 10, 1000, &n)) << text;
    EXPECT_EQ(n, -1) << text;
  }
}

}  // namespace
