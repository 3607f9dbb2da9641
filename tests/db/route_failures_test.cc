// The library under a full disk, a read-only connection, a busy file and a
// concurrent reader: a clear error, nothing lost, nothing half-visible.

#include <SQLiteCpp/SQLiteCpp.h>

#include <atomic>
#include <map>
#include <thread>

#include <gtest/gtest.h>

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

TEST(RouteLibraryFailures, ReaderInATransactionSeesOneSnapshotWhileAWriterSaves) {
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

}  // namespace
}  // namespace ltnav::db
