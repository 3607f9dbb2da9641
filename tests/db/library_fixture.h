#pragma once

// A route library on a real SQLite file in a fresh temporary folder, with a
// manual clock that ticks 1 ms per reading. Shared by the db tests.

#include <SQLiteCpp/SQLiteCpp.h>
#include <gtest/gtest.h>

#include <cstdint>
#include <memory>
#include <string>

#include "db/database.h"
#include "db/route_library.h"
#include "tests/support/temp_dir.h"

namespace ltnav::db {

struct LibraryFixture {
  explicit LibraryFixture(int64_t start_ms = 0) : clock_ms(start_ms) {
    auto opened = Database::Open(dir.File("ltnav.db"));
    EXPECT_TRUE(opened.has_value()) << opened.error().message;
    db = std::move(opened).value();
    library =
        std::make_unique<RouteLibrary>(*db, [this] { return ++clock_ms; });
  }

  int64_t Count(const std::string& table) {
    return db->connection()
        .execAndGet("SELECT count(*) FROM " + table)
        .getInt64();
  }

  test::TempDir dir;
  std::unique_ptr<Database> db;
  std::unique_ptr<RouteLibrary> library;
  int64_t clock_ms;
};

}  // namespace ltnav::db
