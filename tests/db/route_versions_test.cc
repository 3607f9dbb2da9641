#include <gtest/gtest.h>

#include "db/route_library.h"
#include "tests/db/library_fixture.h"
#include "tests/db/route_maps.h"
#include "tests/support/temp_dir.h"

namespace ltnav::db {
namespace {

using engine::ErrorCode;
using engine::LtMap;
using test::TaughtMap;

struct Fixture : LibraryFixture {
  int64_t route_id = 0;
  LtMap map = TaughtMap({.seed = 11, .viewframes = 30});

  Fixture() { route_id = library->SaveRoute({.name = "r"}, map).value(); }
};

TEST(RouteVersions, PruneLevelsStoresThePrunedMapAsTheNextCurrentVersion) {
  Fixture f;
  LtMap expected = f.map;
  ASSERT_TRUE(expected.PruneLevels(1).has_value());

  auto version = f.library->PruneLevels(f.route_id, 1);

  ASSERT_TRUE(version.has_value()) << version.error().message;
  EXPECT_EQ(*version, 2);
  EXPECT_TRUE(f.library->LoadRoute(f.route_id)->Snapshot() ==
              expected.Snapshot());
  EXPECT_TRUE(f.library->LoadVersion(f.route_id, 1)->Snapshot() ==
              f.map.Snapshot());
  const RouteInfo info = f.library->GetRoute(f.route_id).value();
  EXPECT_EQ(info.current_version, 2);
  EXPECT_EQ(info.statistics.map_bytes, expected.Memory().total_bytes());
  EXPECT_EQ(info.statistics.height, expected.height());
}

TEST(RouteVersions, PruneToBudgetFitsTheBudget) {
  Fixture f;
  const int64_t budget = f.map.Memory().total_bytes() / 2;

  auto version = f.library->PruneToBudget(f.route_id, budget);

  ASSERT_TRUE(version.has_value()) << version.error().message;
  const auto loaded = f.library->LoadRoute(f.route_id);
  ASSERT_TRUE(loaded.has_value());
  EXPECT_LE(loaded->Memory().total_bytes(), budget);
  EXPECT_EQ(f.library->GetRoute(f.route_id)->statistics.map_bytes,
            loaded->Memory().total_bytes());
}

TEST(RouteVersions, AFailedPruneAddsNoVersion) {
  Fixture f;

  auto version = f.library->PruneLevels(f.route_id, f.map.height());

  ASSERT_FALSE(version.has_value());
  EXPECT_EQ(version.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(f.library->ListVersions(f.route_id)->size(), 1u);
  EXPECT_EQ(f.library->PruneToBudget(f.route_id, 1).error().code,
            ErrorCode::kInvalidArgument);
  EXPECT_EQ(f.library->ListVersions(f.route_id)->size(), 1u);
  EXPECT_EQ(f.library->PruneLevels(f.route_id + 1, 1).error().message,
            "route " + std::to_string(f.route_id + 1) + " not found");
}

TEST(RouteVersions, ListVersionsShowsOriginsAndTheCurrentOne) {
  Fixture f;
  ASSERT_TRUE(f.library->PruneLevels(f.route_id, 1).has_value());
  ASSERT_TRUE(f.library->PruneLevels(f.route_id, 1).has_value());

  auto versions = f.library->ListVersions(f.route_id);

  ASSERT_TRUE(versions.has_value()) << versions.error().message;
  ASSERT_EQ(versions->size(), 3u);
  EXPECT_EQ((*versions)[0].origin, "saved");
  EXPECT_EQ((*versions)[1].origin, "prune levels=1");
  EXPECT_FALSE((*versions)[1].current);
  EXPECT_TRUE((*versions)[2].current);
  EXPECT_EQ((*versions)[2].version, 3);
  EXPECT_GT((*versions)[0].statistics.landmark_count,
            (*versions)[2].statistics.landmark_count);
  EXPECT_LT((*versions)[0].created_unix_ms, (*versions)[2].created_unix_ms);
}

TEST(RouteVersions, RestoreUndoesAPrune) {
  Fixture f;
  ASSERT_TRUE(f.library->PruneLevels(f.route_id, 2).has_value());

  ASSERT_TRUE(f.library->RestoreVersion(f.route_id, 1).has_value());

  EXPECT_TRUE(f.library->LoadRoute(f.route_id)->Snapshot() == f.map.Snapshot());
  EXPECT_EQ(f.library->GetRoute(f.route_id)->current_version, 1);
  const auto missing = f.library->RestoreVersion(f.route_id, 9);
  EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
  EXPECT_EQ(missing.error().message,
            "route " + std::to_string(f.route_id) + " has no version 9");
}

TEST(RouteVersions, DeleteVersionRefusesTheCurrentOneAndRemovesOthers) {
  Fixture f;
  ASSERT_TRUE(f.library->PruneLevels(f.route_id, 1).has_value());

  const auto current = f.library->DeleteVersion(f.route_id, 2);
  ASSERT_TRUE(f.library->DeleteVersion(f.route_id, 1).has_value());

  EXPECT_EQ(current.error().code, ErrorCode::kFailedPrecondition);
  ASSERT_EQ(f.library->ListVersions(f.route_id)->size(), 1u);
  EXPECT_EQ(f.library->LoadVersion(f.route_id, 1).error().code,
            ErrorCode::kNotFound);
  EXPECT_TRUE(f.library->LoadRoute(f.route_id).has_value());
}

TEST(RunLogs, AddThenListKeepsEveryFieldAndTheVersionDriven) {
  Fixture f;
  ASSERT_TRUE(f.library->PruneLevels(f.route_id, 1).has_value());
  const RunLog run{.route_id = f.route_id,
                   .version = 2,
                   .reverse = true,
                   .trim_levels = 1,
                   .started_unix_ms = 1000,
                   .ended_unix_ms = 61000,
                   .outcome = "reached",
                   .metrics_json = R"({"path_error_m": 0.12})",
                   .trace = {1, 2, 3, 0, 255}};

  auto id = f.library->AddRunLog(run);
  auto runs = f.library->ListRunLogs(f.route_id);

  ASSERT_TRUE(id.has_value()) << id.error().message;
  ASSERT_TRUE(runs.has_value()) << runs.error().message;
  ASSERT_EQ(runs->size(), 1u);
  const RunLog& got = runs->front();
  EXPECT_EQ(got.id, *id);
  EXPECT_EQ(got.version, 2);
  EXPECT_TRUE(got.reverse);
  EXPECT_EQ(got.trim_levels, 1);
  EXPECT_EQ(got.started_unix_ms, 1000);
  EXPECT_EQ(got.ended_unix_ms, 61000);
  EXPECT_EQ(got.outcome, "reached");
  EXPECT_EQ(got.metrics_json, run.metrics_json);
  EXPECT_EQ(got.trace, run.trace);
}

TEST(RunLogs, RejectsBadRunsAndKeepsRunsOfADeletedVersion) {
  Fixture f;
  ASSERT_TRUE(f.library->PruneLevels(f.route_id, 1).has_value());
  RunLog run{.route_id = f.route_id, .version = 1, .outcome = "lost"};
  ASSERT_TRUE(f.library->AddRunLog(run).has_value());

  RunLog no_outcome = run;
  no_outcome.outcome = "";
  RunLog backwards = run;
  backwards.started_unix_ms = 10;
  backwards.ended_unix_ms = 5;
  RunLog unknown = run;
  unknown.version = 7;
  ASSERT_TRUE(f.library->DeleteVersion(f.route_id, 1).has_value());

  EXPECT_EQ(f.library->AddRunLog(no_outcome).error().pointer, "/outcome");
  EXPECT_EQ(f.library->AddRunLog(backwards).error().pointer, "/ended_unix_ms");
  EXPECT_EQ(f.library->AddRunLog(unknown).error().code, ErrorCode::kNotFound);
  ASSERT_EQ(f.library->ListRunLogs(f.route_id)->size(), 1u);
  EXPECT_EQ(f.library->ListRunLogs(f.route_id)->front().version, 0);
  EXPECT_EQ(f.library->ListRunLogs(f.route_id + 1).error().code,
            ErrorCode::kNotFound);
}

}  // namespace
TEST(RunLogs, AStartedRunIsRunningUntilFinishedWithItsOutcome) {
  Fixture f;
  const RunLog start{
      .route_id = f.route_id,
      .version = 1,
      .reverse = true,
      .started_unix_ms = 1000,
      .ended_unix_ms = 5000,  // ignored: a running run has no end
      .outcome = "reached"};  // ignored: it is "running"

  auto id = f.library->StartRunLog(start);
  ASSERT_TRUE(id.has_value()) << id.error().message;
  const RunLog running = f.library->ListRunLogs(f.route_id)->front();
  EXPECT_EQ(running.outcome, "running");
  EXPECT_FALSE(running.ended_unix_ms.has_value());

  const RunLog end{.ended_unix_ms = 9000,
                   .outcome = "lost",
                   .metrics_json = R"({"frames": 40})",
                   .trace = {7, 8}};
  ASSERT_TRUE(f.library->FinishRunLog(*id, end).has_value());
  const RunLog got = f.library->ListRunLogs(f.route_id)->front();
  EXPECT_EQ(got.id, *id);
  EXPECT_EQ(got.outcome, "lost");
  EXPECT_EQ(got.started_unix_ms, 1000);
  EXPECT_EQ(got.ended_unix_ms, 9000);
  EXPECT_TRUE(got.reverse);
  EXPECT_EQ(got.metrics_json, end.metrics_json);
  EXPECT_EQ(got.trace, end.trace);

  // Once ended it stays ended; unknown runs and bad outcomes are refused.
  EXPECT_EQ(f.library->FinishRunLog(*id, end).error().code,
            ErrorCode::kFailedPrecondition);
  EXPECT_EQ(f.library->FinishRunLog(*id + 100, end).error().code,
            ErrorCode::kNotFound);
  auto other = f.library->StartRunLog(start);
  ASSERT_TRUE(other.has_value());
  RunLog still_running = end;
  still_running.outcome = "running";
  EXPECT_EQ(f.library->FinishRunLog(*other, still_running).error().pointer,
            "/outcome");
  RunLog backwards = end;
  backwards.ended_unix_ms = 999;
  EXPECT_EQ(f.library->FinishRunLog(*other, backwards).error().pointer,
            "/ended_unix_ms");
}

TEST(RunLogs, RunsStillRunningWhenTheLibraryReopensAreAborted) {
  Fixture f;
  auto cut = f.library->StartRunLog(
      {.route_id = f.route_id, .version = 1, .started_unix_ms = 1000});
  auto done = f.library->StartRunLog(
      {.route_id = f.route_id, .version = 1, .started_unix_ms = 2000});
  ASSERT_TRUE(cut.has_value());
  ASSERT_TRUE(done.has_value());
  ASSERT_TRUE(
      f.library
          ->FinishRunLog(*done, {.ended_unix_ms = 3000, .outcome = "reached"})
          .has_value());

  // What the server does on open, before any repeat runs.
  auto aborted = f.library->AbortRunningRunLogs();

  ASSERT_TRUE(aborted.has_value()) << aborted.error().message;
  EXPECT_EQ(*aborted, 1);
  const std::vector<RunLog> runs = f.library->ListRunLogs(f.route_id).value();
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_EQ(runs[0].outcome, "aborted");
  EXPECT_FALSE(runs[0].ended_unix_ms.has_value());
  EXPECT_EQ(runs[1].outcome, "reached");
  EXPECT_EQ(f.library->AbortRunningRunLogs().value(), 0);
}

}  // namespace ltnav::db
