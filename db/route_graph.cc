#include "db/route_graph.h"

#include <algorithm>
#include <functional>
#include <limits>
#include <map>
#include <queue>
#include <string>
#include <tuple>

namespace ltnav::db {

engine::Result<RoutePlan> PlanRoutes(std::span<const RouteInfo> routes,
                                     int64_t from_workspace_id,
                                     int64_t to_workspace_id, RouteCost cost) {
  if (from_workspace_id == to_workspace_id) {
    return engine::InvalidArgument("to_workspace_id " +
                                       std::to_string(to_workspace_id) +
                                       " must differ from from_workspace_id",
                                   "/to_workspace_id");
  }
  // Edges by start workspace, both directions of each usable route.
  std::map<int64_t, std::vector<RouteLeg>> edges;
  int usable = 0;
  int without_length = 0;
  for (const RouteInfo& r : routes) {
    if (!r.from_workspace_id || !r.to_workspace_id) continue;
    if (*r.from_workspace_id == *r.to_workspace_id) continue;  // a loop
    double c = static_cast<double>(r.statistics.viewframe_count);
    if (cost == RouteCost::kLength) {
      if (!r.length_m) {
        ++without_length;
        continue;
      }
      c = *r.length_m;
    }
    ++usable;
    edges[*r.from_workspace_id].push_back(
        {r.id, false, *r.from_workspace_id, *r.to_workspace_id, c});
    edges[*r.to_workspace_id].push_back(
        {r.id, true, *r.to_workspace_id, *r.from_workspace_id, c});
  }

  // Dijkstra; the queue orders by (cost, hops, route id) for determinism.
  using Entry = std::tuple<double, int, int64_t>;  // cost, hops, workspace
  std::priority_queue<Entry, std::vector<Entry>, std::greater<Entry>> queue;
  std::map<int64_t, double> best;
  std::map<int64_t, RouteLeg> arrived_by;
  best[from_workspace_id] = 0.0;
  queue.emplace(0.0, 0, from_workspace_id);
  while (!queue.empty()) {
    const auto [c, hops, at] = queue.top();
    queue.pop();
    if (c > best[at]) continue;
    if (at == to_workspace_id) break;
    for (const RouteLeg& leg : edges[at]) {
      const double next = c + leg.cost;
      auto it = best.find(leg.to_workspace_id);
      if (it != best.end() && !(next < it->second)) continue;
      best[leg.to_workspace_id] = next;
      arrived_by[leg.to_workspace_id] = leg;
      queue.emplace(next, hops + 1, leg.to_workspace_id);
    }
  }
  if (!arrived_by.contains(to_workspace_id)) {
    std::string message = "no chain of routes connects workspace " +
                          std::to_string(from_workspace_id) + " to workspace " +
                          std::to_string(to_workspace_id) + " (" +
                          std::to_string(usable) +
                          " routes with both workspaces considered";
    if (without_length > 0) {
      message += ", " + std::to_string(without_length) +
                 " without a known length left out";
    }
    return engine::NotFound(message + ")");
  }
  RoutePlan plan;
  plan.total_cost = best[to_workspace_id];
  for (int64_t at = to_workspace_id; at != from_workspace_id;) {
    const RouteLeg& leg = arrived_by.at(at);
    plan.legs.push_back(leg);
    at = leg.from_workspace_id;
  }
  std::reverse(plan.legs.begin(), plan.legs.end());
  return plan;
}

engine::Result<RoutePlan> PlanRoutes(RouteLibrary& library,
                                     int64_t from_workspace_id,
                                     int64_t to_workspace_id, RouteCost cost) {
  engine::Result<std::vector<Workspace>> workspaces = library.ListWorkspaces();
  if (!workspaces) return workspaces.error();
  for (int64_t id : {from_workspace_id, to_workspace_id}) {
    const bool known =
        std::any_of(workspaces->begin(), workspaces->end(),
                    [id](const Workspace& w) { return w.id == id; });
    if (!known) {
      return engine::NotFound("workspace " + std::to_string(id) + " not found");
    }
  }
  engine::Result<std::vector<RouteInfo>> routes = library.ListRoutes();
  if (!routes) return routes.error();
  return PlanRoutes(*routes, from_workspace_id, to_workspace_id, cost);
}

}  // namespace ltnav::db
