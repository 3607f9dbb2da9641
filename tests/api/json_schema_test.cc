// The contract checker itself must catch what it claims to catch, or the
// contract tests that use it prove nothing.

#include "tests/support/json_schema.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "tests/support/source_dir.h"

namespace ltnav::test {
namespace {

using nlohmann::json;
using ::testing::Contains;
using ::testing::HasSubstr;
using ::testing::IsEmpty;
using ::testing::Not;

TEST(JsonSchema, AcceptsAValidHealthAnswer) {
  const json health = {{"status", "ok"},        {"reasons", json::array()},
                       {"robot_name", "ltnav"}, {"version", "0.1.0"},
                       {"uptime_s", 2.5},       {"robot_loop", true}};

  EXPECT_THAT(ValidateAgainstSchema(health, LoadSchema("health.json")),
              IsEmpty());
}

TEST(JsonSchema, ReportsMissingWrongTypedAndExtraFields) {
  const json health = {{"status", "ok"}, {"uptime_s", "2.5"}, {"extra", 1}};

  const std::vector<std::string> errors =
      ValidateAgainstSchema(health, LoadSchema("health.json"));

  EXPECT_THAT(errors,
              Contains(HasSubstr("#: must have required property 'version'")));
  EXPECT_THAT(errors, Contains(HasSubstr("#/uptime_s: must be number")));
  EXPECT_THAT(
      errors,
      Contains(HasSubstr("must NOT have additional properties \"extra\"")));
}

TEST(JsonSchema, ChecksEnumsBoundsAndArrayItems) {
  const json problem = {{"type", "/problems/x"},
                        {"title", "X"},
                        {"status", 200},
                        {"detail", "d"},
                        {"errors", json::array({{{"pointer", 1}}})}};

  const std::vector<std::string> errors =
      ValidateAgainstSchema(problem, LoadSchema("problem.json"));

  EXPECT_THAT(errors, Contains(HasSubstr("#/status: must be >= 400")));
  EXPECT_THAT(errors,
              Contains(HasSubstr("#/errors/0/pointer: must be string")));
  EXPECT_THAT(
      errors,
      Contains(HasSubstr("#/errors/0: must have required property 'detail'")));
}

TEST(JsonSchema, NullIsAcceptedOnlyWhereTheTypeAllowsIt) {
  json status = {{"mode", "idle"},
                 {"estop_latched", false},
                 {"frames", 1},
                 {"frame_timeouts", 0},
                 {"camera_errors", 0},
                 {"loop_overruns", 0},
                 {"loop_rate_hz", 5.0},
                 {"landmarks", 300},
                 {"commanded", {{"linear_mps", 0.0}, {"angular_radps", 0.0}}},
                 {"odometry", nullptr},
                 {"last_error", ""},
                 {"route", nullptr},
                 {"viewframe", nullptr},
                 {"viewframe_count", nullptr},
                 {"heading_rad", 0.0},
                 {"speed_mps", 0.0},
                 {"memory_bytes", 0},
                 {"operation_id", nullptr},
                 {"camera", {{"panorama", false}}},
                 {"fault", nullptr},
                 {"base",
                  {{"link", "connected"},
                   {"state", "connected"},
                   {"battery_v", nullptr},
                   {"connects", 1},
                   {"last_error", ""}}}};
  EXPECT_THAT(ValidateAgainstSchema(status, LoadSchema("status.json")),
              IsEmpty());

  status["commanded"] = nullptr;
  EXPECT_THAT(ValidateAgainstSchema(status, LoadSchema("status.json")),
              Contains(HasSubstr("#/commanded: must be object")));
}

// The keywords the small checker this replaced ignored.
TEST(JsonSchema, ChecksPatternsExclusiveBoundsAndArrayLengths) {
  const json schema = {
      {"type", "object"},
      {"properties",
       {{"etag", {{"type", "string"}, {"pattern", "^\"[1-9][0-9]*\"$"}}},
        {"rate_hz", {{"type", "number"}, {"exclusiveMinimum", 0}}},
        {"position", {{"type", "array"}, {"minItems", 3}, {"maxItems", 3}}},
        {"kind",
         {{"oneOf", json::array({{{"const", "a"}}, {{"const", "b"}}})}}}}}};
  EXPECT_THAT(ValidateAgainstSchema({{"etag", "\"3\""},
                                     {"rate_hz", 0.5},
                                     {"position", {1, 2, 3}},
                                     {"kind", "a"}},
                                    schema),
              IsEmpty());
  const std::vector<std::string> errors = ValidateAgainstSchema(
      {{"etag", "3"}, {"rate_hz", 0}, {"position", {1, 2}}, {"kind", "c"}},
      schema);
  EXPECT_THAT(errors, Contains(HasSubstr("#/etag: must match pattern")));
  EXPECT_THAT(errors, Contains(HasSubstr("#/rate_hz: must be > 0")));
  EXPECT_THAT(
      errors,
      Contains(HasSubstr("#/position: must NOT have fewer than 3 items")));
  EXPECT_THAT(
      errors,
      Contains(HasSubstr("#/kind: must match exactly one schema in oneOf")));
  EXPECT_THAT(
      ValidateAgainstSchema({{"position", {1, 2, 3, 4}}}, schema),
      Contains(HasSubstr("#/position: must NOT have more than 3 items")));
}

// Every file in proto/schemas compiles in ajv's strict mode (an unknown
// keyword or a $ref to a missing sibling would be an error there).
TEST(JsonSchema, EverySchemaFileCompiles) {
  int files = 0;
  for (const auto& entry : std::filesystem::directory_iterator(
           ltnav::test::SourceDir() + "/proto/schemas")) {
    if (entry.path().extension() != ".json") continue;
    ++files;
    const std::string name = entry.path().filename().string();
    const json schema = LoadSchema(name);
    ASSERT_FALSE(schema.is_discarded()) << name;
    EXPECT_EQ(schema.value("$schema", ""),
              "https://json-schema.org/draft/2020-12/schema")
        << name;
    for (const std::string& e : ValidateAgainstSchema(json(), schema)) {
      EXPECT_THAT(e, Not(HasSubstr("could not check"))) << name;
      EXPECT_THAT(e, Not(HasSubstr("validator"))) << name;
    }
  }
  EXPECT_GE(files, 30);
}

}  // namespace
}  // namespace ltnav::test
