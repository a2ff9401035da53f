// SPDX-License-Identifier: GPL-3.0-or-later
// model/json_value.h: typed reads of a user's JSON that refuse what does not fit instead of casting it.
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "model/json_value.h"

namespace {

using coverbal::model::json_value;
using coverbal::model::JsonValueError;
using json = nlohmann::json;

TEST(JsonValue, IntegersInRangeReadExactly) {
  EXPECT_EQ(json_value<int>(json::parse("-7")), -7);
  EXPECT_EQ(json_value<int>(json::parse("2147483647")), std::numeric_limits<int>::max());
  EXPECT_EQ(json_value<int>(json::parse("-2147483648")), std::numeric_limits<int>::min());
  EXPECT_EQ(json_value<std::uint64_t>(json::parse("18446744073709551615")), std::numeric_limits<std::uint64_t>::max());
  EXPECT_EQ(json_value<std::int64_t>(json::parse("-9223372036854775808")), std::numeric_limits<std::int64_t>::min());
  EXPECT_EQ(json_value<long>(json::parse("3.0")), 3);  // a whole number written as a float
}

TEST(JsonValue, IntegersOutOfRangeAreRefused) {
  // The fuzzer's finding: a float far beyond 64 bits where an unsigned offset is read.
  EXPECT_THROW(json_value<std::uint64_t>(json::parse("8.5e61")), JsonValueError);
  EXPECT_THROW(json_value<std::uint64_t>(json::parse("18446744073709551616.0")), JsonValueError);  // 2^64
  EXPECT_THROW(json_value<std::int64_t>(json::parse("9223372036854775808")), JsonValueError);     // 2^63
  EXPECT_THROW(json_value<std::int64_t>(json::parse("9223372036854775808.0")), JsonValueError);
  EXPECT_THROW(json_value<int>(json::parse("2147483648")), JsonValueError);
  EXPECT_THROW(json_value<int>(json::parse("-2147483649")), JsonValueError);
  EXPECT_THROW(json_value<int>(json::parse("1e10")), JsonValueError);
  EXPECT_THROW(json_value<std::uint64_t>(json::parse("-1")), JsonValueError);
  EXPECT_THROW(json_value<std::uint64_t>(json::parse("-0.5")), JsonValueError);
  EXPECT_THROW(json_value<int>(json::parse("2.5")), JsonValueError);
  EXPECT_THROW(json_value<int>(json::parse("\"3\"")), JsonValueError);
  EXPECT_THROW(json_value<int>(json::parse("true")), JsonValueError);
}

TEST(JsonValue, OtherTypesMustMatch) {
  EXPECT_DOUBLE_EQ(json_value<double>(json::parse("1e300")), 1e300);
  EXPECT_DOUBLE_EQ(json_value<double>(json::parse("18446744073709551615")), 18446744073709551615.0);
  EXPECT_THROW(json_value<double>(json::parse("null")), JsonValueError);
  EXPECT_TRUE(json_value<bool>(json::parse("true")));
  EXPECT_THROW(json_value<bool>(json::parse("1")), JsonValueError);
  EXPECT_EQ(json_value<std::string>(json::parse("\"a\"")), "a");
  EXPECT_THROW(json_value<std::string>(json::parse("[]")), JsonValueError);
  EXPECT_EQ(json_value<std::vector<int>>(json::parse("[1, 2]")), (std::vector<int>{1, 2}));
  EXPECT_THROW(json_value<std::vector<int>>(json::parse("[1, 1e99]")), JsonValueError);
  EXPECT_THROW(json_value<std::vector<int>>(json::parse("{}")), JsonValueError);
}

TEST(JsonValue, AKeyedReadNamesTheKeyAndIsANlohmannException) {
  const json o = json::parse(R"({"offsets": [0, 8.5e61]})");
  try {
    (void)json_value<std::vector<std::uint64_t>>(o, "offsets");
    FAIL() << "no error";
  } catch (const nlohmann::json::exception& e) {  // the handlers that name the file catch this type
    EXPECT_NE(std::string(e.what()).find("'offsets'"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("8.5e+61"), std::string::npos) << e.what();
  }
  EXPECT_THROW(json_value<int>(o, "missing"), nlohmann::json::exception);
}

}  // namespace
