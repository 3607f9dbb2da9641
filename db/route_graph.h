#pragma once

// Route graph planning: workspaces are vertices, every route with
// both ends set is an edge usable forwards (from -> to) or in reverse
// (to -> from, repeating back to its origin, db/README.md). Plans the chain
// of routes with the smallest total cost by Dijkstra's algorithm.

#include <cstdint>
#include <span>
#include <vector>

#include "db/route_library.h"
#include "engine/common/result.h"

namespace ltnav::db {

enum class RouteCost {
  kLength,      // metres; routes without a known length are not used
  kViewframes,  // viewframe count of the current version
};

struct RouteLeg {
  int64_t route_id = 0;
  bool reverse = false;           // drive to -> from
  int64_t from_workspace_id = 0;  // where this leg starts
  int64_t to_workspace_id = 0;    // where it ends
  double cost = 0.0;
};

struct RoutePlan {
  std::vector<RouteLeg> legs;  // in driving order, at least one
  double total_cost = 0.0;
};

// kInvalidArgument when from == to; kNotFound, saying how many routes were
// considered, when no chain connects them. Ties go to the route listed
// first.
engine::Result<RoutePlan> PlanRoutes(std::span<const RouteInfo> routes,
                                     int64_t from_workspace_id,
                                     int64_t to_workspace_id, RouteCost cost);

// The same over the library's routes now. kNotFound naming a workspace id
// that does not exist.
engine::Result<RoutePlan> PlanRoutes(RouteLibrary& library,
                                     int64_t from_workspace_id,
                                     int64_t to_workspace_id, RouteCost cost);

}  // namespace ltnav::db
