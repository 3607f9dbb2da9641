// The library under a full disk, a read-only connection, a busy file and a
// concurrent reader: a clear error, nothing lost, nothing half-visible.

#include <SQLiteCpp/SQLiteCpp.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <map>
#include <thread>

#include "db/route_library.h"
#include "tests/db/library_fixture.h"
#include "tests/db/route_maps.h"
#include "tests/support/temp_dir.h"

namespace ltnav::db {
namespace {

using engine::ErrorCode;
using engine::LtMap;
using engine::LtMapSnapshot;
using test::TaughtMap;

using Fixture = LibraryFixture;

TEST(RouteLibraryFailures, FullDiskFailsClearlyAndKeepsEarlierRoutes) {
  Fixture f;
  const LtMap kept = TaughtMap({.seed = 1});
  auto kept_id = f.library->SaveRoute({.name = "kept"}, kept);
  ASSERT_TRUE(kept_id.has_value());
  SQLite::Database& c = f.db->connection();
  const int pages = c.execAndGet("PRAGMA page_count").getInt();
  c.exec("PRAGMA max_page_count = " + std::to_string(pages + 4));
  const LtMap big = TaughtMap({.seed = 2, .viewframes = 60, .window = 100});

  auto id = f.library->SaveRoute({.name = "too big"}, big);

  ASSERT_FALSE(id.has_value());
  EXPECT_EQ(id.error().code, ErrorCode::kFailedPrecondition);
  EXPECT_NE(id.error().message.find("full"), std::string::npos)
      << id.error().message;
  EXPECT_NE(id.error().message.find("'too big'"), std::string::npos);
  RecordProperty("message", id.error().message);
  EXPECT_EQ(f.Count("routes"), 1);
  EXPECT_TRUE(f.library->LoadRoute(*kept_id)->Snapshot() == kept.Snapshot());
  EXPECT_EQ(c.execAndGet("PRAGMA integrity_check").getString(), "ok");
  // Room again: the same save now goes through.
  c.exec("PRAGMA max_page_count = 1073741823");
  auto retried = f.library->SaveRoute({.name = "too big"}, big);
  ASSERT_TRUE(retried.has_value()) << retried.error().message;
  EXPECT_TRUE(f.library->LoadRoute(*retried)->Snapshot() == big.Snapshot());
}

TEST(RouteLibraryFailures, FullDiskDuringAPruneKeepsTheCurrentVersion) {
  Fixture f;
  const LtMap map = TaughtMap({.seed = 3, .viewframes = 60, .window = 100});
  auto id = f.library->SaveRoute({.name = "r"}, map);
  ASSERT_TRUE(id.has_value());
  SQLite::Database& c = f.db->connection();
  c.exec("PRAGMA max_page_count = " +
         std::to_string(c.execAndGet("PRAGMA page_count").getInt() + 2));

  auto version = f.library->PruneLevels(*id, 1);

  ASSERT_FALSE(version.has_value());
  EXPECT_EQ(version.error().code, ErrorCode::kFailedPrecondition);
  EXPECT_EQ(f.library->ListVersions(*id)->size(), 1u);
  EXPECT_TRUE(f.library->LoadRoute(*id)->Snapshot() == map.Snapshot());
}

TEST(RouteLibraryFailures, ReadOnlyDatabaseRefusesWritesClearly) {
  Fixture f;
  auto id = f.library->SaveRoute({.name = "r"}, TaughtMap({.seed = 4}));
  ASSERT_TRUE(id.has_value());
  f.db->connection().exec("PRAGMA query_only = ON");

  auto saved = f.library->SaveRoute({.name = "s"}, TaughtMap({.seed = 5}));
  const auto renamed = f.library->RenameRoute(*id, "x");

  ASSERT_FALSE(saved.has_value());
  EXPECT_EQ(saved.error().code, ErrorCode::kFailedPrecondition);
  EXPECT_NE(saved.error().message.find("read-only"), std::string::npos)
      << saved.error().message;
  EXPECT_EQ(renamed.error().code, ErrorCode::kFailedPrecondition);
  EXPECT_EQ(f.library->GetRoute(*id)->name, "r");
  EXPECT_TRUE(f.library->LoadRoute(*id).has_value());
}

TEST(RouteLibraryFailures, AnotherWriterPastTheBusyTimeoutIsUnavailable) {
  Fixture f;
  SQLite::Database other(f.dir.File("ltnav.db"), SQLite::OPEN_READWRITE);
  other.exec("BEGIN IMMEDIATE");
  f.db->connection().setBusyTimeout(/*timeout_ms=*/20);
  const LtMap map = TaughtMap({.seed = 6});

  auto busy = f.library->SaveRoute({.name = "r"}, map);
  other.exec("ROLLBACK");
  auto retried = f.library->SaveRoute({.name = "r"}, map);

  ASSERT_FALSE(busy.has_value());
  EXPECT_EQ(busy.error().code, ErrorCode::kUnavailable);
  EXPECT_NE(busy.error().message.find("busy"), std::string::npos)
      << busy.error().message;
  ASSERT_TRUE(retried.has_value()) << retried.error().message;
  EXPECT_EQ(f.Count("routes"), 1);
}

TEST(RouteLibraryFailures,
     ReaderInATransactionSeesOneSnapshotWhileAWriterSaves) {
  Fixture f;
  ASSERT_TRUE(f.library->SaveRoute({.name = "a"}, TaughtMap({})).has_value());
  auto reader_db = Database::Open(f.dir.File("ltnav.db"));
  ASSERT_TRUE(reader_db.has_value());
  RouteLibrary reader(**reader_db, [] { return int64_t{0}; });
  (*reader_db)->connection().exec("BEGIN");
  ASSERT_EQ(reader.ListRoutes()->size(), 1u);

  auto saved = f.library->SaveRoute({.name = "b"}, TaughtMap({.seed = 2}));
  const std::size_t inside = reader.ListRoutes()->size();
  (*reader_db)->connection().exec("COMMIT");
  const std::size_t after = reader.ListRoutes()->size();

  ASSERT_TRUE(saved.has_value()) << saved.error().message;
  EXPECT_EQ(inside, 1u);
  EXPECT_EQ(after, 2u);
}

TEST(RouteLibraryFailures, ConcurrentReaderOnlyEverSeesWholeRoutes) {
  Fixture f;
  constexpr int kRoutes = 25;
  std::map<std::string, LtMapSnapshot> expected;
  std::vector<LtMap> maps;
  for (int i = 1; i <= kRoutes; ++i) {
    maps.push_back(TaughtMap({.seed = i, .viewframes = 12}));
    expected.emplace("seed " + std::to_string(i), maps.back().Snapshot());
  }
  auto reader_db = Database::Open(f.dir.File("ltnav.db"));
  ASSERT_TRUE(reader_db.has_value());
  RouteLibrary reader(**reader_db, [] { return int64_t{0}; });
  std::atomic<bool> writing{true};
  int writer_failures = 0;

  std::thread writer([&] {
    for (int i = 1; i <= kRoutes; ++i) {
      if (!f.library->SaveRoute({.name = "seed " + std::to_string(i)},
                                maps[static_cast<std::size_t>(i - 1)])) {
        ++writer_failures;
      }
    }
    writing = false;
  });
  int reads = 0;
  int mismatches = 0;
  int errors = 0;
  std::size_t last_seen = 0;
  bool shrank = false;
  while (writing || reads == 0) {
    auto routes = reader.ListRoutes();
    if (!routes) {
      ++errors;
      continue;
    }
    shrank = shrank || routes->size() < last_seen;
    last_seen = routes->size();
    for (const RouteInfo& r : *routes) {
      auto loaded = reader.LoadRoute(r.id);
      if (!loaded) {
        ++errors;
        continue;
      }
      ++reads;
      if (!(loaded->Snapshot() == expected.at(r.name))) ++mismatches;
    }
  }
  writer.join();

  EXPECT_EQ(writer_failures, 0);
  EXPECT_EQ(errors, 0);
  EXPECT_EQ(mismatches, 0);
  EXPECT_FALSE(shrank);
  EXPECT_EQ(reader.ListRoutes()->size(), static_cast<std::size_t>(kRoutes));
}

// A library file opened read-only (SQLITE_OPEN_READONLY: the way to get a
// truly read-only file even as root, who ignores chmod): every write is
// refused clearly and every route stays readable and exact.
TEST(RouteLibraryFailures, ReadOnlyFileRefusesEveryWriteAndLosesNothing) {
  test::TempDir dir;
  const std::string path = dir.File("ltnav.db");
  const LtMap map = TaughtMap({.seed = 8});
  int64_t id = 0;
  LtMapSnapshot pruned;
  {
    LibraryFixture f;  // a separate folder; copy its file below
    auto dock = f.library->CreateWorkspace("dock");
    auto saved =
        f.library->SaveRoute({.name = "r", .from_workspace_id = *dock}, map);
    ASSERT_TRUE(saved.has_value());
    id = *saved;
    ASSERT_TRUE(f.library->PruneLevels(id, 1).has_value());
    pruned = f.library->LoadRoute(id)->Snapshot();
    ASSERT_TRUE(f.db->Checkpoint().has_value());
    std::filesystem::copy_file(f.dir.File("ltnav.db"), path);
  }
  auto db = Database::Open(path, {.read_only = true});
  ASSERT_TRUE(db.has_value()) << db.error().message;
  EXPECT_TRUE((*db)->info().read_only);
  RouteLibrary library(**db, [] { return int64_t{1}; });

  std::vector<std::pair<std::string, engine::Error>> refused;
  auto refuse = [&refused](const std::string& what, auto result) {
    if (result.has_value()) {
      ADD_FAILURE() << what << " succeeded on a read-only file";
    } else {
      refused.emplace_back(what, result.error());
    }
  };
  refuse("save", library.SaveRoute({.name = "s"}, map));
  refuse("rename", library.RenameRoute(id, "x"));
  refuse("delete", library.DeleteRoute(id));
  refuse("prune", library.PruneLevels(id, 1));
  refuse("restore", library.RestoreVersion(id, 1));
  refuse("workspace", library.CreateWorkspace("cell"));
  refuse("run log", library.AddRunLog(
                        {.route_id = id, .version = 2, .outcome = "reached"}));
  refuse("begin teach", library.BeginTeach({.name = "t"}, LtMap::Options{}));
  refuse("import", library.ImportRouteBytes(*library.ExportRouteBytes(id)));

  ASSERT_EQ(refused.size(), 9u);
  for (const auto& [what, error] : refused) {
    EXPECT_EQ(error.code, ErrorCode::kFailedPrecondition) << what;
    EXPECT_NE(error.message.find("read-only"), std::string::npos)
        << what << ": " << error.message;
  }
  RecordProperty("message", refused.front().second.message);
  auto routes = library.ListRoutes();
  ASSERT_TRUE(routes.has_value()) << routes.error().message;
  ASSERT_EQ(routes->size(), 1u);
  EXPECT_EQ(routes->front().name, "r");
  EXPECT_EQ(routes->front().current_version, 2);
  EXPECT_TRUE(library.LoadRoute(id)->Snapshot() == pruned);
  EXPECT_TRUE(library.LoadVersion(id, 1)->Snapshot() == map.Snapshot());
  db->reset();
  // Writable again: everything as before, file intact.
  auto writable = Database::Open(path);
  ASSERT_TRUE(writable.has_value()) << writable.error().message;
  EXPECT_EQ((*writable)
                ->connection()
                .execAndGet("PRAGMA integrity_check")
                .getString(),
            "ok");
  RouteLibrary again(**writable, [] { return int64_t{2}; });
  EXPECT_TRUE(again.LoadRoute(id)->Snapshot() == pruned);
  EXPECT_TRUE(again.RenameRoute(id, "x").has_value());
}

TEST(RouteLibraryFailures, ReadOnlyFileOfAnOlderSchemaIsRefusedNotMigrated) {
  test::TempDir dir;
  const std::string path = dir.File("ltnav.db");
  {
    auto db = Database::Open(path);
    ASSERT_TRUE(db.has_value());
    (*db)->connection().exec(
        "DROP TABLE teach_checkpoints; PRAGMA user_version = 2;");
  }

  auto db = Database::Open(path, {.read_only = true});

  ASSERT_FALSE(db.has_value());
  EXPECT_EQ(db.error().code, ErrorCode::kFailedPrecondition);
  EXPECT_NE(db.error().message.find("read-only"), std::string::npos)
      << db.error().message;
  SQLite::Database raw(path, SQLite::OPEN_READONLY);
  EXPECT_EQ(raw.execAndGet("PRAGMA user_version").getInt(), 2);
}

// The same through file permissions, where they apply (not for root).
TEST(RouteLibraryFailures, WriteProtectedFileRefusesWritesClearly) {
  if (geteuid() == 0) GTEST_SKIP() << "root ignores file permissions";
  test::TempDir dir;
  const std::string path = dir.File("ltnav.db");
  {
    auto db = Database::Open(path);
    ASSERT_TRUE(db.has_value());
    RouteLibrary library(**db, [] { return int64_t{1}; });
    ASSERT_TRUE(library.SaveRoute({.name = "r"}, TaughtMap({})).has_value());
  }
  ASSERT_EQ(chmod(path.c_str(), 0444), 0);
  auto db = Database::Open(path);
  ASSERT_TRUE(db.has_value()) << db.error().message;
  RouteLibrary library(**db, [] { return int64_t{1}; });

  auto saved = library.SaveRoute({.name = "s"}, TaughtMap({.seed = 2}));

  ASSERT_FALSE(saved.has_value());
  EXPECT_EQ(saved.error().code, ErrorCode::kFailedPrecondition);
  EXPECT_NE(saved.error().message.find("read"), std::string::npos)
      << saved.error().message;
  EXPECT_EQ(library.ListRoutes()->size(), 1u);
  chmod(path.c_str(), 0644);
}

}  // namespace
}  // namespace ltnav::db
