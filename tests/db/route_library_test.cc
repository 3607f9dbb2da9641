#include "db/route_library.h"

#include <SQLiteCpp/SQLiteCpp.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "tests/db/library_fixture.h"
#include "tests/db/route_maps.h"
#include "tests/support/temp_dir.h"

namespace ltnav::db {
namespace {

using engine::ErrorCode;
using engine::LtMap;
using test::TaughtMap;

// A library on a fresh file with a clock that ticks 1 ms per call.
struct Fixture : LibraryFixture {
  Fixture() : LibraryFixture(/*start_ms=*/1'700'000'000'000) {}
};

TEST(RouteLibrary, LoadReturnsExactlyTheSavedMap) {
  Fixture f;
  const LtMap map = TaughtMap({.seed = 3});

  auto id = f.library->SaveRoute({.name = "dock to bay"}, map);
  ASSERT_TRUE(id.has_value()) << id.error().message;
  auto loaded = f.library->LoadRoute(*id);

  ASSERT_TRUE(loaded.has_value()) << loaded.error().message;
  EXPECT_GT(map.height(), 2);
  EXPECT_TRUE(loaded->Snapshot() == map.Snapshot());
}

TEST(RouteLibrary, LoadKeepsTheTeachStateOfAnUnfinishedMap) {
  Fixture f;
  const LtMap map = TaughtMap({.seed = 4, .finish = false});
  ASSERT_FALSE(map.complete());

  auto id = f.library->SaveRoute({.name = "half taught"}, map);
  ASSERT_TRUE(id.has_value()) << id.error().message;
  auto loaded = f.library->LoadRoute(*id);

  ASSERT_TRUE(loaded.has_value()) << loaded.error().message;
  EXPECT_FALSE(loaded->complete());
  EXPECT_TRUE(loaded->Snapshot() == map.Snapshot());
}

TEST(RouteLibrary, ListReportsWorkspacesAndStatisticsWithoutLoading) {
  Fixture f;
  auto dock = f.library->CreateWorkspace("dock");
  auto bay = f.library->CreateWorkspace("bay");
  ASSERT_TRUE(dock.has_value() && bay.has_value());
  const LtMap map = TaughtMap({.seed = 5, .viewframes = 11});

  auto id = f.library->SaveRoute(
      {.name = "r", .from_workspace_id = *dock, .to_workspace_id = *bay}, map);
  ASSERT_TRUE(id.has_value()) << id.error().message;
  auto routes = f.library->ListRoutes();

  ASSERT_TRUE(routes.has_value()) << routes.error().message;
  ASSERT_EQ(routes->size(), 1u);
  const RouteInfo& r = routes->front();
  EXPECT_EQ(r.id, *id);
  EXPECT_EQ(r.name, "r");
  EXPECT_EQ(r.from_workspace_id, *dock);
  EXPECT_EQ(r.to_workspace_id, *bay);
  EXPECT_GT(r.created_unix_ms, 1'700'000'000'000);
  EXPECT_EQ(r.current_version, 1);
  EXPECT_TRUE(r.complete);
  EXPECT_TRUE(r.parameters == map.options());
  const engine::MemoryUsage usage = map.Memory();
  EXPECT_EQ(r.statistics.viewframe_count, usage.viewframe_count);
  EXPECT_EQ(r.statistics.landmark_count, usage.landmark_count);
  EXPECT_EQ(r.statistics.node_count, usage.node_count);
  EXPECT_EQ(r.statistics.map_bytes, usage.total_bytes());
  EXPECT_EQ(r.statistics.height, map.height());
  ASSERT_TRUE(r.length_m.has_value());
  EXPECT_DOUBLE_EQ(*r.length_m, 0.5 * 10);  // viewframes 0.5 m apart
}

TEST(RouteLibrary, LengthIsUnknownWhenAViewframeHasNoPosition) {
  Fixture f;
  LtMap map = TaughtMap({.seed = 6, .viewframes = 3, .finish = false});
  ASSERT_TRUE(map.AddViewframe(test::Tracked(6 * 100000 + 40, 60)).has_value());

  auto id = f.library->SaveRoute({.name = "r"}, map);
  ASSERT_TRUE(id.has_value());

  EXPECT_FALSE(f.library->GetRoute(*id)->length_m.has_value());
}

TEST(RouteLibrary, SaveRejectsAnEmptyNameNamingTheField) {
  Fixture f;

  auto id = f.library->SaveRoute({.name = ""}, TaughtMap({}));

  ASSERT_FALSE(id.has_value());
  EXPECT_EQ(id.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(id.error().pointer, "/name");
  EXPECT_EQ(f.Count("routes"), 0);
}

TEST(RouteLibrary, SaveRejectsAnUnknownWorkspaceAndStoresNothing) {
  Fixture f;

  auto id =
      f.library->SaveRoute({.name = "r", .to_workspace_id = 42}, TaughtMap({}));

  ASSERT_FALSE(id.has_value());
  EXPECT_EQ(id.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(id.error().message, "to_workspace_id 42 names no workspace");
  EXPECT_EQ(f.Count("routes"), 0);
  EXPECT_EQ(f.Count("route_versions"), 0);
}

TEST(RouteLibrary, LoadOfAMissingRouteIsNotFoundNamingTheId) {
  Fixture f;

  auto loaded = f.library->LoadRoute(17);

  ASSERT_FALSE(loaded.has_value());
  EXPECT_EQ(loaded.error().code, ErrorCode::kNotFound);
  EXPECT_EQ(loaded.error().message, "route 17 not found");
}

TEST(RouteLibrary, RenameChangesTheNameAndKeepsTheMap) {
  Fixture f;
  const LtMap map = TaughtMap({.seed = 7});
  auto id = f.library->SaveRoute({.name = "old"}, map);
  ASSERT_TRUE(id.has_value());

  ASSERT_TRUE(f.library->RenameRoute(*id, "new").has_value());

  EXPECT_EQ(f.library->GetRoute(*id)->name, "new");
  EXPECT_TRUE(f.library->LoadRoute(*id)->Snapshot() == map.Snapshot());
  EXPECT_EQ(f.library->RenameRoute(*id + 1, "x").error().code,
            ErrorCode::kNotFound);
  EXPECT_EQ(f.library->RenameRoute(*id, "").error().pointer, "/name");
}

TEST(RouteLibrary, DeleteRemovesTheRouteAndEveryRowOfItsTree) {
  Fixture f;
  auto keep = f.library->SaveRoute({.name = "keep"}, TaughtMap({.seed = 8}));
  auto gone = f.library->SaveRoute({.name = "gone"}, TaughtMap({.seed = 9}));
  ASSERT_TRUE(keep.has_value() && gone.has_value());
  const int64_t nodes_of_keep =
      f.library->GetRoute(*keep)->statistics.node_count;

  ASSERT_TRUE(f.library->DeleteRoute(*gone).has_value());

  EXPECT_EQ(f.library->LoadRoute(*gone).error().code, ErrorCode::kNotFound);
  EXPECT_EQ(f.library->DeleteRoute(*gone).error().message,
            "route " + std::to_string(*gone) + " not found");
  EXPECT_EQ(f.Count("routes"), 1);
  EXPECT_EQ(f.Count("nodes"), nodes_of_keep);
  EXPECT_EQ(f.Count("landmark_blobs"), 1);
  EXPECT_TRUE(f.library->LoadRoute(*keep)->Snapshot() ==
              TaughtMap({.seed = 8}).Snapshot());
}

TEST(RouteLibrary, IdsOfDeletedRoutesAreNeverGivenAgain) {
  Fixture f;
  auto first = f.library->SaveRoute({.name = "a"}, TaughtMap({.seed = 1}));
  auto newest = f.library->SaveRoute({.name = "b"}, TaughtMap({.seed = 2}));
  ASSERT_TRUE(first.has_value() && newest.has_value());
  ASSERT_TRUE(f.library->DeleteRoute(*newest).has_value());

  auto next = f.library->SaveRoute({.name = "c"}, TaughtMap({.seed = 3}));
  const auto deleted_again = f.library->GetRoute(*newest);

  ASSERT_TRUE(next.has_value()) << next.error().message;
  EXPECT_GT(*next, *newest);
  EXPECT_EQ(deleted_again.error().code, ErrorCode::kNotFound);
}

TEST(RouteLibrary, WorkspaceNamesAreUnique) {
  Fixture f;
  ASSERT_TRUE(f.library->CreateWorkspace("dock").has_value());

  auto again = f.library->CreateWorkspace("dock");

  ASSERT_FALSE(again.has_value());
  EXPECT_EQ(again.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(again.error().pointer, "/name");
  ASSERT_EQ(f.library->ListWorkspaces()->size(), 1u);
  EXPECT_EQ(f.library->ListWorkspaces()->front().name, "dock");
}

TEST(RouteLibrary, FileStaysWithinOneAndAHalfTimesTheLandmarkPayload) {
  Fixture f;
  const LtMap map =
      TaughtMap({.seed = 2, .viewframes = 400, .window = 120, .step = 24});
  const int64_t landmarks = map.Memory().landmark_count;
  ASSERT_GE(landmarks, 10000);

  ASSERT_TRUE(f.library->SaveRoute({.name = "big"}, map).has_value());
  f.db->connection().exec("PRAGMA wal_checkpoint(TRUNCATE)");

  const auto file_bytes =
      static_cast<double>(std::filesystem::file_size(f.dir.File("ltnav.db")));
  EXPECT_LE(file_bytes / (72.0 * static_cast<double>(landmarks)), 1.5)
      << file_bytes << " bytes for " << landmarks << " landmarks";
}

}  // namespace
}  // namespace ltnav::db
