#include "server/api/request_fields.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace ltnav::server::api {
namespace {

using nlohmann::json;
using ::testing::AllOf;
using ::testing::Eq;
using ::testing::Field;
using ::testing::HasSubstr;
using ::testing::Optional;

// Matches a failed Result whose error is kInvalidArgument at `pointer` with
// a message containing `text`.
MATCHER_P2(FailsAt, pointer, text, "") {
  if (arg.has_value()) {
    *result_listener << "holds a value";
    return false;
  }
  return ::testing::ExplainMatchResult(
      AllOf(
          Field(&engine::Error::code, Eq(engine::ErrorCode::kInvalidArgument)),
          Field(&engine::Error::pointer, Eq(pointer)),
          Field(&engine::Error::message, HasSubstr(text))),
      arg.error(), result_listener);
}

MATCHER_P(Holds, value, "") {
  return arg.has_value() &&
         ::testing::ExplainMatchResult(value, *arg, result_listener);
}

TEST(RequestFields, IntegerInRangeWithAZeroFractionCounting) {
  const json body = {
      {"a", 3},      {"b", 3.0}, {"c", 3.5},   {"d", "3"},
      {"e", true},   {"f", -1},  {"g", 1e300}, {"h", 18446744073709551615ull},
      {"n", nullptr}};

  EXPECT_THAT(OptionalInteger(body, "a", 0, 64), Holds(Optional(3)));
  EXPECT_THAT(OptionalInteger(body, "b", 0, 64), Holds(Optional(3)));
  EXPECT_THAT(OptionalInteger(body, "c", 0, 64),
              FailsAt("/c", "must be an integer in [0, 64], got 3.5"));
  EXPECT_THAT(OptionalInteger(body, "d", 0, 64), FailsAt("/d", "got \"3\""));
  EXPECT_THAT(OptionalInteger(body, "e", 0, 64), FailsAt("/e", "got true"));
  EXPECT_THAT(OptionalInteger(body, "f", 0, 64), FailsAt("/f", "got -1"));
  EXPECT_THAT(OptionalInteger(body, "g", 0, 64), FailsAt("/g", "got 1e+300"));
  EXPECT_THAT(OptionalInteger(body, "h", 0, 64),
              FailsAt("/h", "got 18446744073709551615"));
  EXPECT_THAT(OptionalInteger(body, "n", 0, 64), Holds(Eq(std::nullopt)));
  EXPECT_THAT(OptionalInteger(body, "absent", 0, 64), Holds(Eq(std::nullopt)));
}

TEST(RequestFields, RequiredIntegerSaysSoWhenAbsentOrNull) {
  const json body = {{"id", 7}, {"n", nullptr}};

  EXPECT_THAT(RequireInteger(body, "id", 1, 10), Holds(7));
  EXPECT_THAT(RequireInteger(body, "n", 1, 10), FailsAt("/n", "is required"));
  EXPECT_THAT(RequireInteger(body, "x", 1, 10), FailsAt("/x", "is required"));
  EXPECT_THAT(RequireInteger(body, "id", 8, 10), FailsAt("/id", "in [8, 10]"));
}

TEST(RequestFields, BoolStringAndChoice) {
  const json body = {{"dry", true}, {"one", 1},         {"name", "dock"},
                     {"num", 5},    {"dir", "reverse"}, {"bad", "up"}};

  EXPECT_THAT(OptionalBool(body, "dry", false), Holds(true));
  EXPECT_THAT(OptionalBool(body, "absent", true), Holds(true));
  EXPECT_THAT(OptionalBool(body, "one", false),
              FailsAt("/one", "must be true or false, got 1"));
  EXPECT_THAT(RequireString(body, "name"), Holds(std::string("dock")));
  EXPECT_THAT(RequireString(body, "num"),
              FailsAt("/num", "must be a string, got 5"));
  EXPECT_THAT(RequireString(body, "absent"), FailsAt("/absent", "is required"));
  EXPECT_THAT(OptionalChoice(body, "dir", {"forward", "reverse"}, "forward"),
              Holds(std::string("reverse")));
  EXPECT_THAT(OptionalChoice(body, "absent", {"forward", "reverse"}, "forward"),
              Holds(std::string("forward")));
  EXPECT_THAT(OptionalChoice(body, "bad", {"forward", "reverse"}, "forward"),
              FailsAt("/bad", "must be one of forward, reverse, got \"up\""));
}

}  // namespace
}  // namespace ltnav::server::api
