// The contract checker itself must catch what it claims to catch, or the
// contract tests that use it prove nothing.

#include "tests/support/json_schema.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace ltnav::test {
namespace {

using nlohmann::json;
using ::testing::Contains;
using ::testing::HasSubstr;
using ::testing::IsEmpty;

TEST(JsonSchema, AcceptsAValidHealthAnswer) {
  const json health = {{"status", "ok"},     {"reasons", json::array()}, {"robot_name", "ltnav"},
                       {"version", "0.1.0"}, {"uptime_s", 2.5},          {"robot_loop", true}};

  EXPECT_THAT(ValidateAgainstSchema(health, LoadSchema("health.json")), IsEmpty());
}

TEST(JsonSchema, ReportsMissingWrongTypedAndExtraFields) {
  const json health = {{"status", "ok"}, {"uptime_s", "2.5"}, {"extra", 1}};

  const std::vector<std::string> errors =
      ValidateAgainstSchema(health, LoadSchema("health.json"));

  EXPECT_THAT(errors, Contains(HasSubstr("missing required \"version\"")));
  EXPECT_THAT(errors, Contains(HasSubstr("#/uptime_s: expected \"number\"")));
  EXPECT_THAT(errors, Contains(HasSubstr("unexpected property \"extra\"")));
}

TEST(JsonSchema, ChecksEnumsBoundsAndArrayItems) {
  const json problem = {{"type", "/problems/x"}, {"title", "X"}, {"status", 200},
                        {"detail", "d"}, {"errors", json::array({{{"pointer", 1}}})}};

  const std::vector<std::string> errors =
      ValidateAgainstSchema(problem, LoadSchema("problem.json"));

  EXPECT_THAT(errors, Contains(HasSubstr("#/status: 200 below minimum")));
  EXPECT_THAT(errors, Contains(HasSubstr("#/errors/0/pointer: expected")));
  EXPECT_THAT(errors, Contains(HasSubstr("#/errors/0: missing required \"detail\"")));
}

TEST(JsonSchema, NullIsAcceptedOnlyWhereTheTypeAllowsIt) {
  json status = {{"mode", "idle"}, {"estop_latched", false}, {"frames", 1},
                 {"frame_timeouts", 0}, {"camera_errors", 0}, {"loop_overruns", 0},
                 {"loop_rate_hz", 5.0}, {"landmarks", 300},
                 {"commanded", {{"linear_mps", 0.0}, {"angular_radps", 0.0}}},
                 {"odometry", nullptr}, {"last_error", ""},
                 {"route", nullptr}, {"viewframe", nullptr}, {"viewframe_count", nullptr},
                 {"heading_rad", 0.0}, {"speed_mps", 0.0}, {"memory_bytes", 0},
                 {"operation_id", nullptr}, {"camera", {{"panorama", false}}},
                 {"fault", nullptr},
                 {"base", {{"link", "connected"}, {"state", "connected"}, {"battery_v", nullptr},
                           {"connects", 1}, {"last_error", ""}}}};
  EXPECT_THAT(ValidateAgainstSchema(status, LoadSchema("status.json")), IsEmpty());

  status["commanded"] = nullptr;
  EXPECT_THAT(ValidateAgainstSchema(status, LoadSchema("status.json")),
              Contains(HasSubstr("#/commanded: expected \"object\"")));
}

TEST(JsonSchema, EverySchemaFileParses) {
  for (const char* name : {"health.json", "problem.json", "status.json", "pose.json",
                           "velocity.json", "stream-hello.json", "stream-telemetry.json",
                           "operation.json", "operations.json", "teach-request.json",
                           "repeat-request.json", "mission-request.json",
                           "interrupted-teaches.json", "stream-event.json"}) {
    EXPECT_FALSE(LoadSchema(name).is_discarded()) << name;
  }
}

}  // namespace
}  // namespace ltnav::test
