#include "server/api/problem.h"

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

namespace ltnav::server::api {
namespace {

using engine::ErrorCode;

TEST(Problem, MapsEveryErrorCodeToItsStatus) {
  EXPECT_EQ(HttpStatusFor(ErrorCode::kInvalidArgument), 400);
  EXPECT_EQ(HttpStatusFor(ErrorCode::kNotFound), 404);
  EXPECT_EQ(HttpStatusFor(ErrorCode::kFailedPrecondition), 409);
  EXPECT_EQ(HttpStatusFor(ErrorCode::kUnavailable), 503);
  EXPECT_EQ(HttpStatusFor(ErrorCode::kDeadlineExceeded), 504);
  EXPECT_EQ(HttpStatusFor(ErrorCode::kInternal), 500);
}

TEST(Problem, FieldErrorRendersPointerInErrors) {
  const Response r = ProblemResponse(
      engine::InvalidArgument("must be > 0, got -0.2", "/max_speed_mps"));

  const nlohmann::json body = nlohmann::json::parse(r.body);
  EXPECT_EQ(r.status, 400);
  EXPECT_EQ(r.content_type, "application/problem+json");
  EXPECT_EQ(body["type"], "/problems/invalid-argument");
  EXPECT_EQ(body["title"], "Invalid argument");
  EXPECT_EQ(body["status"], 400);
  EXPECT_EQ(body["errors"][0]["pointer"], "#/max_speed_mps");
  EXPECT_EQ(body["errors"][0]["detail"], "must be > 0, got -0.2");
}

TEST(Problem, ErrorWithoutFieldHasNoErrorsList) {
  const Response r = ProblemResponse(engine::NotFound("route 17 not found"));

  const nlohmann::json body = nlohmann::json::parse(r.body);
  EXPECT_EQ(r.status, 404);
  EXPECT_EQ(body["detail"], "route 17 not found");
  EXPECT_FALSE(body.contains("errors"));
}

TEST(Problem, ACauseGetsItsOwnTypeAndTitleKeepingTheDetail) {
  const Response r = ProblemResponse(
      engine::FailedPrecondition("cannot prune route 3: in use"),
      problem_type::kRouteInUse);
  const nlohmann::json body = nlohmann::json::parse(r.body);
  EXPECT_EQ(r.status, 409);
  EXPECT_EQ(body["type"], "/problems/route-in-use");
  EXPECT_EQ(body["title"], "Route in use");
  EXPECT_EQ(body["detail"], "cannot prune route 3: in use");

  const Response stale =
      ProblemResponse(engine::FailedPrecondition("route 3 is at version 4"),
                      problem_type::kPreconditionFailed);
  EXPECT_EQ(stale.status, 412);
  EXPECT_EQ(nlohmann::json::parse(stale.body)["status"], 412);
}

}  // namespace
}  // namespace ltnav::server::api
