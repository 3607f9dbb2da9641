#include "db/route_graph.h"

#include <gtest/gtest.h>

#include "tests/db/route_maps.h"
#include "tests/support/temp_dir.h"

namespace ltnav::db {
namespace {

using engine::ErrorCode;

RouteInfo Route(int64_t id, int64_t from, int64_t to,
                std::optional<double> length_m, int64_t viewframes) {
  RouteInfo r;
  r.id = id;
  r.from_workspace_id = from;
  r.to_workspace_id = to;
  r.length_m = length_m;
  r.statistics.viewframe_count = viewframes;
  return r;
}

// Workspaces 1..5: 1->2->3 short, 1->3 direct but long, 4->3 (used in
// reverse from 3), 5 alone.
std::vector<RouteInfo> Library() {
  return {Route(10, 1, 2, 10.0, 50), Route(11, 2, 3, 10.0, 50),
          Route(12, 1, 3, 30.0, 40), Route(13, 4, 3, 5.0, 5)};
}

TEST(RouteGraph, ShortestByLengthChainsTwoRoutesForwards) {
  const auto plan = PlanRoutes(Library(), 1, 3, RouteCost::kLength);

  ASSERT_TRUE(plan.has_value()) << plan.error().message;
  ASSERT_EQ(plan->legs.size(), 2u);
  EXPECT_EQ(plan->legs[0].route_id, 10);
  EXPECT_EQ(plan->legs[1].route_id, 11);
  EXPECT_FALSE(plan->legs[0].reverse);
  EXPECT_FALSE(plan->legs[1].reverse);
  EXPECT_DOUBLE_EQ(plan->total_cost, 20.0);
}

TEST(RouteGraph, ShortestByViewframesTakesTheDirectRoute) {
  const auto plan = PlanRoutes(Library(), 1, 3, RouteCost::kViewframes);

  ASSERT_TRUE(plan.has_value()) << plan.error().message;
  ASSERT_EQ(plan->legs.size(), 1u);
  EXPECT_EQ(plan->legs[0].route_id, 12);
  EXPECT_DOUBLE_EQ(plan->total_cost, 40.0);
}

TEST(RouteGraph, UsesRoutesInReverseAndNamesEachLegsEnds) {
  const auto plan = PlanRoutes(Library(), 4, 1, RouteCost::kLength);

  ASSERT_TRUE(plan.has_value()) << plan.error().message;
  ASSERT_EQ(plan->legs.size(), 3u);
  EXPECT_EQ(plan->legs[0].route_id, 13);
  EXPECT_FALSE(plan->legs[0].reverse);
  EXPECT_EQ(plan->legs[1].route_id, 11);
  EXPECT_TRUE(plan->legs[1].reverse);
  EXPECT_EQ(plan->legs[1].from_workspace_id, 3);
  EXPECT_EQ(plan->legs[1].to_workspace_id, 2);
  EXPECT_EQ(plan->legs[2].route_id, 10);
  EXPECT_TRUE(plan->legs[2].reverse);
  EXPECT_EQ(plan->legs[2].to_workspace_id, 1);
  EXPECT_DOUBLE_EQ(plan->total_cost, 25.0);
}

TEST(RouteGraph, NoChainIsNotFoundNotAnEmptyPlan) {
  const auto plan = PlanRoutes(Library(), 1, 5, RouteCost::kLength);

  ASSERT_FALSE(plan.has_value());
  EXPECT_EQ(plan.error().code, ErrorCode::kNotFound);
  EXPECT_EQ(plan.error().message,
            "no chain of routes connects workspace 1 to workspace 5 (4 routes "
            "with both workspaces considered)");
}

TEST(RouteGraph, RoutesWithoutALengthAreLeftOutOfLengthPlansAndSaidSo) {
  const std::vector<RouteInfo> routes = {Route(1, 1, 2, std::nullopt, 10)};

  const auto by_length = PlanRoutes(routes, 1, 2, RouteCost::kLength);
  const auto by_viewframes = PlanRoutes(routes, 1, 2, RouteCost::kViewframes);

  ASSERT_FALSE(by_length.has_value());
  EXPECT_NE(by_length.error().message.find("1 without a known length"),
            std::string::npos)
      << by_length.error().message;
  ASSERT_TRUE(by_viewframes.has_value());
  EXPECT_EQ(by_viewframes->legs.size(), 1u);
}

TEST(RouteGraph, SameStartAndGoalIsInvalid) {
  const auto plan = PlanRoutes(Library(), 2, 2, RouteCost::kLength);

  ASSERT_FALSE(plan.has_value());
  EXPECT_EQ(plan.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(plan.error().pointer, "/to_workspace_id");
}

TEST(RouteGraph, PlansOverTheLibraryAndRejectsUnknownWorkspaces) {
  test::TempDir dir;
  auto db = Database::Open(dir.File("ltnav.db"));
  ASSERT_TRUE(db.has_value());
  RouteLibrary library(**db, [] { return int64_t{0}; });
  const int64_t dock = library.CreateWorkspace("dock").value();
  const int64_t bay = library.CreateWorkspace("bay").value();
  const int64_t cell = library.CreateWorkspace("cell").value();
  const engine::LtMap map = test::TaughtMap({});
  const int64_t a =
      library
          .SaveRoute(
              {.name = "a", .from_workspace_id = dock, .to_workspace_id = bay},
              map)
          .value();
  const int64_t b =
      library
          .SaveRoute(
              {.name = "b", .from_workspace_id = cell, .to_workspace_id = bay},
              map)
          .value();

  const auto plan = PlanRoutes(library, dock, cell, RouteCost::kLength);
  const auto unknown = PlanRoutes(library, dock, 99, RouteCost::kLength);

  ASSERT_TRUE(plan.has_value()) << plan.error().message;
  ASSERT_EQ(plan->legs.size(), 2u);
  EXPECT_EQ(plan->legs[0].route_id, a);
  EXPECT_FALSE(plan->legs[0].reverse);
  EXPECT_EQ(plan->legs[1].route_id, b);
  EXPECT_TRUE(plan->legs[1].reverse);
  ASSERT_FALSE(unknown.has_value());
  EXPECT_EQ(unknown.error().code, ErrorCode::kNotFound);
  EXPECT_EQ(unknown.error().message, "workspace 99 not found");
}

}  // namespace
}  // namespace ltnav::db
