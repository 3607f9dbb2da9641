// Pages of routes and runs read by SQLite (limit + cursor in the query), on a
// real file: every item once, in id order, the traces left out of a listing,
// and the query plans free of a full scan or a sort.

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "db/route_library.h"
#include "tests/db/library_fixture.h"
#include "tests/db/route_maps.h"

namespace ltnav::db {
namespace {

using engine::ErrorCode;
using test::TaughtMap;

// Every id of a paged list, following next_after_id page by page.
template <typename ReadPage>
std::vector<int64_t> Follow(ReadPage read, int64_t limit, int* pages) {
  std::vector<int64_t> ids;
  PageQuery query{.after_id = std::nullopt, .limit = limit};
  *pages = 0;
  while (true) {
    auto page = read(query);
    EXPECT_TRUE(page.has_value()) << page.error().message;
    if (!page) return ids;
    ++*pages;
    EXPECT_LE(static_cast<int64_t>(page->items.size()), limit);
    for (const auto& item : page->items) ids.push_back(item.id);
    if (!page->next_after_id) break;
    EXPECT_EQ(*page->next_after_id, page->items.back().id);
    query.after_id = page->next_after_id;
  }
  return ids;
}

// The plan SQLite picks for `sql` (EXPLAIN QUERY PLAN's detail column).
std::string Plan(SQLite::Database& c, const std::string& sql) {
  SQLite::Statement q(c, "EXPLAIN QUERY PLAN " + sql);
  std::string plan;
  while (q.executeStep()) plan += q.getColumn(3).getString() + "\n";
  return plan;
}

TEST(RoutePaging, RoutesComeOncePerPageInIdOrder) {
  LibraryFixture f;
  const engine::LtMap map = TaughtMap({.seed = 3, .viewframes = 3});
  std::vector<int64_t> saved;
  for (int i = 0; i < 7; ++i) {
    // (Not "r" + to_string: GCC 12 warns falsely about that operator+.)
    std::string name = std::to_string(i);
    name.insert(name.begin(), 'r');
    saved.push_back(f.library->SaveRoute({.name = name}, map).value());
  }
  ASSERT_TRUE(f.library->DeleteRoute(saved[2]).has_value());
  saved.erase(saved.begin() + 2);

  int pages = 0;
  const auto ids =
      Follow([&](const PageQuery& q) { return f.library->ListRoutePage(q); }, 2,
             &pages);
  EXPECT_EQ(ids, saved);
  EXPECT_EQ(pages, 3);  // 2 + 2 + 2, the last one without a cursor

  // A limit of the exact size has no next page; one past the end is empty.
  auto all = f.library->ListRoutePage({.limit = 6});
  ASSERT_TRUE(all.has_value());
  EXPECT_EQ(all->items.size(), 6u);
  EXPECT_FALSE(all->next_after_id.has_value());
  auto after = f.library->ListRoutePage({.after_id = saved.back(), .limit = 5});
  ASSERT_TRUE(after.has_value());
  EXPECT_TRUE(after->items.empty());
  EXPECT_EQ(f.library->ListRoutePage({.limit = 0}).error().code,
            ErrorCode::kInvalidArgument);
}

TEST(RoutePaging, RunsArePagedWithoutTheirTracesAndOneRunReadsItsTrace) {
  LibraryFixture f;
  const engine::LtMap map = TaughtMap({.seed = 4, .viewframes = 3});
  const int64_t a = f.library->SaveRoute({.name = "a"}, map).value();
  const int64_t b = f.library->SaveRoute({.name = "b"}, map).value();
  std::vector<int64_t> runs_of_a;
  for (int i = 0; i < 5; ++i) {
    // Interleaved with another route's runs: a page holds only its route's.
    RunLog run{.route_id = a,
               .version = 1,
               .started_unix_ms = i,
               .outcome = "reached",
               .trace = std::vector<uint8_t>(static_cast<size_t>(10 + i), 7)};
    runs_of_a.push_back(f.library->AddRunLog(run).value());
    run.route_id = b;
    ASSERT_TRUE(f.library->AddRunLog(run).has_value());
  }

  int pages = 0;
  const auto ids = Follow(
      [&](const PageQuery& q) { return f.library->ListRunLogPage(a, q); }, 3,
      &pages);
  EXPECT_EQ(ids, runs_of_a);
  EXPECT_EQ(pages, 2);

  auto first = f.library->ListRunLogPage(a, {.limit = 1});
  ASSERT_TRUE(first.has_value());
  ASSERT_EQ(first->items.size(), 1u);
  EXPECT_TRUE(first->items[0].trace.empty());
  EXPECT_EQ(first->items[0].trace_bytes, 10);

  auto one = f.library->GetRunLog(a, runs_of_a[4]);
  ASSERT_TRUE(one.has_value()) << one.error().message;
  EXPECT_EQ(one->trace, std::vector<uint8_t>(14, 7));
  EXPECT_EQ(one->trace_bytes, 14);
  EXPECT_EQ(one->outcome, "reached");
  // A run of another route is not found under this one.
  EXPECT_EQ(f.library->GetRunLog(b, runs_of_a[0]).error().code,
            ErrorCode::kNotFound);
  EXPECT_EQ(f.library->GetRunLog(a + b + 10, runs_of_a[0]).error().code,
            ErrorCode::kNotFound);
  EXPECT_EQ(f.library->ListRunLogPage(a + b + 10, {}).error().code,
            ErrorCode::kNotFound);
}

TEST(RoutePaging, PagesAreRangeScansWithoutASort) {
  LibraryFixture f;
  SQLite::Database& c = f.db->connection();
  const std::string runs = Plan(c,
                                "SELECT id FROM run_logs WHERE route_id = 1 "
                                "AND id > 5 ORDER BY id LIMIT 11");
  EXPECT_NE(runs.find("run_logs_route"), std::string::npos) << runs;
  EXPECT_EQ(runs.find("TEMP B-TREE"), std::string::npos) << runs;
  const std::string routes =
      Plan(c, "SELECT id FROM routes WHERE id > 5 ORDER BY id LIMIT 11");
  EXPECT_NE(routes.find("INTEGER PRIMARY KEY"), std::string::npos) << routes;
  EXPECT_EQ(routes.find("TEMP B-TREE"), std::string::npos) << routes;
}

}  // namespace
}  // namespace ltnav::db
