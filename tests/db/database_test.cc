#include "db/database.h"

#include <SQLiteCpp/SQLiteCpp.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "db/route_library.h"
#include "tests/db/route_maps.h"
#include "tests/support/temp_dir.h"

namespace ltnav::db {
namespace {

TEST(Database, CreatesFileInWalModeAtLatestSchema) {
  test::TempDir dir;
  const std::string path = dir.File("ltnav.db");

  auto db = Database::Open(path);

  ASSERT_TRUE(db.has_value()) << db.error().message;
  EXPECT_TRUE(std::filesystem::exists(path));
  EXPECT_EQ((*db)->info().journal_mode, "wal");
  EXPECT_EQ((*db)->info().integrity, "ok");
  EXPECT_EQ((*db)->info().schema_version, Database::LatestSchemaVersion());
  EXPECT_GE(Database::LatestSchemaVersion(), 1);
}

TEST(Database, ReopenKeepsDataAndDoesNotRemigrate) {
  test::TempDir dir;
  const std::string path = dir.File("ltnav.db");
  { ASSERT_TRUE(Database::Open(path).has_value()); }
  {
    SQLite::Database raw(path, SQLite::OPEN_READWRITE);
    raw.exec("INSERT INTO meta (key, value) VALUES ('probe', 'kept')");
  }

  auto db = Database::Open(path);

  ASSERT_TRUE(db.has_value()) << db.error().message;
  SQLite::Database raw(path, SQLite::OPEN_READONLY);
  EXPECT_EQ(
      raw.execAndGet("SELECT value FROM meta WHERE key = 'probe'").getString(),
      "kept");
  EXPECT_EQ(raw.execAndGet("SELECT count(*) FROM meta WHERE key = 'created_by'")
                .getInt(),
            1);
}

TEST(Database, RefusesAFileThatIsNotADatabase) {
  test::TempDir dir;
  const std::string path = dir.File("ltnav.db");
  { std::ofstream(path) << "this is not an SQLite file, just some text....."; }

  auto db = Database::Open(path);

  ASSERT_FALSE(db.has_value());
  EXPECT_EQ(db.error().code, engine::ErrorCode::kFailedPrecondition);
  EXPECT_NE(db.error().message.find(path), std::string::npos)
      << db.error().message;
}

TEST(Database, RefusesASchemaNewerThanThisBuild) {
  test::TempDir dir;
  const std::string path = dir.File("ltnav.db");
  {
    SQLite::Database raw(path, SQLite::OPEN_READWRITE | SQLite::OPEN_CREATE);
    raw.exec("PRAGMA user_version = 999");
  }

  auto db = Database::Open(path);

  ASSERT_FALSE(db.has_value());
  EXPECT_NE(db.error().message.find("schema version 999"), std::string::npos)
      << db.error().message;
}

TEST(Database, FailsCleanlyWhenTheFolderIsMissing) {
  test::TempDir dir;

  auto db = Database::Open(dir.File("missing/ltnav.db"));

  ASSERT_FALSE(db.has_value());
  EXPECT_NE(db.error().message.find("cannot open database"), std::string::npos);
}

TEST(Database, CheckpointMovesTheLogIntoTheFile) {
  test::TempDir dir;
  const std::string path = dir.File("ltnav.db");
  auto db = Database::Open(path);
  ASSERT_TRUE(db.has_value());
  (*db)->connection().exec(
      "INSERT INTO meta (key, value) VALUES ('probe', printf('%.100000c', "
      "'x'))");
  ASSERT_GT(std::filesystem::file_size(path + "-wal"), 100000u);

  const auto checkpointed = (*db)->Checkpoint();

  ASSERT_TRUE(checkpointed.has_value()) << checkpointed.error().message;
  EXPECT_EQ(std::filesystem::file_size(path + "-wal"), 0u);
  EXPECT_GT(std::filesystem::file_size(path), 100000u);
}

TEST(Database, MigratesAFileOfSchemaVersionOneKeepingItsData) {
  test::TempDir dir;
  const std::string path = dir.File("ltnav.db");
  {
    // Schema version 1 as released (migration 1, frozen).
    SQLite::Database raw(path, SQLite::OPEN_READWRITE | SQLite::OPEN_CREATE);
    raw.exec(
        "CREATE TABLE meta (key TEXT PRIMARY KEY NOT NULL, value TEXT NOT "
        "NULL) STRICT;"
        "INSERT INTO meta (key, value) VALUES ('created_by', 'ltnav');"
        "INSERT INTO meta (key, value) VALUES ('probe', 'kept');"
        "PRAGMA user_version = 1;");
  }

  auto db = Database::Open(path);

  ASSERT_TRUE(db.has_value()) << db.error().message;
  EXPECT_EQ((*db)->info().schema_version, Database::LatestSchemaVersion());
  SQLite::Database& c = (*db)->connection();
  EXPECT_EQ(
      c.execAndGet("SELECT value FROM meta WHERE key = 'probe'").getString(),
      "kept");
  for (const char* table :
       {"workspaces", "routes", "route_versions", "nodes", "landmark_blobs",
        "viewframes", "run_logs", "teach_checkpoints"}) {
    EXPECT_TRUE(c.tableExists(table)) << table;
  }
  SQLite::Statement violations(c, "PRAGMA foreign_key_check");
  EXPECT_FALSE(violations.executeStep());
}

TEST(Database, MigratesAFileOfSchemaVersionTwoKeepingItsRoutes) {
  test::TempDir dir;
  const std::string path = dir.File("ltnav.db");
  const engine::LtMap map = test::TaughtMap({.seed = 11});
  int64_t route_id = 0;
  {
    // A version-2 file: the library of this build, rolled back to schema 2
    // by dropping what migration 3 added (migrations 1-2 are frozen).
    auto db = Database::Open(path);
    ASSERT_TRUE(db.has_value()) << db.error().message;
    RouteLibrary library(**db, [] { return int64_t{5}; });
    auto dock = library.CreateWorkspace("dock");
    ASSERT_TRUE(dock.has_value());
    auto id =
        library.SaveRoute({.name = "kept", .from_workspace_id = *dock}, map);
    ASSERT_TRUE(id.has_value());
    route_id = *id;
    (*db)->connection().exec(
        "DROP TABLE teach_checkpoints; PRAGMA user_version = 2;");
  }

  auto db = Database::Open(path);

  ASSERT_TRUE(db.has_value()) << db.error().message;
  EXPECT_EQ((*db)->info().schema_version, Database::LatestSchemaVersion());
  EXPECT_TRUE((*db)->connection().tableExists("teach_checkpoints"));
  RouteLibrary library(**db, [] { return int64_t{6}; });
  auto loaded = library.LoadRoute(route_id);
  ASSERT_TRUE(loaded.has_value()) << loaded.error().message;
  EXPECT_TRUE(loaded->Snapshot() == map.Snapshot());
  EXPECT_EQ(library.ListWorkspaces()->size(), 1u);
  auto teach = library.BeginTeach({.name = "new"}, engine::LtMap::Options{});
  EXPECT_TRUE(teach.has_value()) << teach.error().message;
  SQLite::Statement violations((*db)->connection(), "PRAGMA foreign_key_check");
  EXPECT_FALSE(violations.executeStep());
}

}  // namespace
}  // namespace ltnav::db
