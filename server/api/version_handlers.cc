// The library's version endpoints, part of AddLibraryRoutes: a version's
// tree for drawing, the stored versions, one of them, and a restore.

#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "db/route_library.h"
#include "engine/ltmap/lt_map.h"
#include "server/api/json_body.h"
#include "server/api/library_common.h"
#include "server/api/problem.h"

namespace ltnav::server::api::library {
namespace {

using engine::LtMap;
using engine::Result;
using engine::Status;
using nlohmann::json;
using runtime::LibraryService;

// The tree for drawing (the paper's Fig. 2): nodes with their parents and
// landmark counts, levels by depth, and each viewframe as the branch from
// the root to its end node.
json TreeJson(const LtMap& map) {
  json nodes = json::array();
  std::vector<json> levels(static_cast<std::size_t>(map.height()));
  for (int d = 0; d < map.height(); ++d) {
    levels[static_cast<std::size_t>(d)] = {
        {"depth", d}, {"nodes", json::array()}, {"landmarks", 0}};
  }
  for (int n = 0; n < map.node_count(); ++n) {
    const int parent = map.node_parent(n);
    const int depth = map.node_depth(n);
    const auto landmarks = static_cast<int64_t>(map.node_landmarks(n).size());
    nodes.push_back({{"id", n},
                     {"parent", parent < 0 ? json(nullptr) : json(parent)},
                     {"depth", depth},
                     {"landmarks", landmarks}});
    if (depth >= 0 && depth < map.height()) {
      json& level = levels[static_cast<std::size_t>(depth)];
      level["nodes"].push_back(n);
      level["landmarks"] = level["landmarks"].get<int64_t>() + landmarks;
    }
  }
  json viewframes = json::array();
  std::vector<int32_t> branch;
  for (int k = 0; k < map.viewframe_count(); ++k) {
    const engine::Viewframe& v = map.viewframe(k);
    map.BranchNodes(k, &branch);
    json vf = {{"index", k},
               {"node", v.end_node},
               {"landmarks", map.ViewframeLandmarkCount(k)},
               {"branch", branch},
               {"merged_count", v.merged_count}};
    // Absent, not null, without a position (the tree's schema has it so).
    if (v.has_position) vf["position_m"] = PositionJson(v);
    viewframes.push_back(std::move(vf));
  }
  return {{"height", map.height()},
          {"complete", map.complete()},
          {"levels", levels},
          {"nodes", nodes},
          {"viewframes", viewframes}};
}

Response GetTree(LibraryService& service, int64_t id, const Request& request) {
  Result<RequestedVersion> loaded = service.Run([&](db::RouteLibrary& l) {
    return LoadRequestedVersion(l, id, request);
  });
  if (!loaded) return ProblemResponse(loaded.error());
  json body = TreeJson(loaded->map);
  body["route_id"] = id;
  return JsonResponse(200, body);
}

json VersionJson(const db::RouteVersion& v) {
  return {{"version", v.version},
          {"created_unix_ms", v.created_unix_ms},
          {"origin", v.origin},
          {"current", v.current},
          {"statistics", StatisticsJson(v.statistics)}};
}

Response ListVersions(LibraryService& service, int64_t id) {
  Result<std::vector<db::RouteVersion>> listed =
      service.Run([&](db::RouteLibrary& l) { return l.ListVersions(id); });
  if (!listed) return ProblemResponse(listed.error());
  json out = json::array();
  for (const db::RouteVersion& v : *listed) out.push_back(VersionJson(v));
  return JsonResponse(200, {{"route_id", id}, {"versions", out}});
}

// One stored version (where a stored prune's Location points).
Response GetVersion(LibraryService& service, int64_t id,
                    const PathParams& params) {
  Result<int64_t> version = params.Id("version");
  if (!version) return ProblemResponse(version.error());
  Result<std::vector<db::RouteVersion>> listed =
      service.Run([&](db::RouteLibrary& l) { return l.ListVersions(id); });
  if (!listed) return ProblemResponse(listed.error());
  for (const db::RouteVersion& v : *listed) {
    if (v.version == *version) {
      json body = VersionJson(v);
      body["route_id"] = id;
      return JsonResponse(200, body);
    }
  }
  return ProblemResponse(engine::NotFound("route " + std::to_string(id) +
                                          " has no version " +
                                          std::to_string(*version)));
}

Response RestoreVersion(LibraryService& service, int64_t id,
                        const Request& request, const PathParams& params) {
  Result<int64_t> version = params.Id("version");
  if (!version) return ProblemResponse(version.error());
  std::string type;
  Result<json> route = service.Run([&](db::RouteLibrary& l) -> Result<json> {
    Result<db::RouteInfo> info = l.GetRoute(id);
    if (!info) return info.error();
    if (*version > std::numeric_limits<int>::max()) {
      return engine::NotFound("route " + std::to_string(id) +
                              " has no version " + std::to_string(*version));
    }
    if (Status s = CheckIfMatch(request, *info, &type); !s) return s.error();
    if (Status s = CheckNotInUse(service, id, "restore", &type); !s)
      return s.error();
    if (Status s = l.RestoreVersion(id, static_cast<int>(*version)); !s) {
      return s.error();
    }
    return RouteById(service, l, id);
  });
  if (!route) return Problem(route.error(), type);
  return WithETag(JsonResponse(200, *route), *route);
}

}  // namespace

void AddVersionRoutes(RouteTable& routes, LibraryService& service) {
  routes.Add("GET", "/api/v1/routes/{id}/tree",
             WithRouteId(service,
                         [](LibraryService& s, int64_t id, const Request& r,
                            const PathParams&) { return GetTree(s, id, r); }));
  routes.Add("GET", "/api/v1/routes/{id}/versions",
             WithRouteId(service, [](LibraryService& s, int64_t id,
                                     const Request&, const PathParams&) {
               return ListVersions(s, id);
             }));
  routes.Add("GET", "/api/v1/routes/{id}/versions/{version}",
             WithRouteId(service, [](LibraryService& s, int64_t id,
                                     const Request&, const PathParams& p) {
               return GetVersion(s, id, p);
             }));
  routes.Add("POST", "/api/v1/routes/{id}/versions/{version}/restore",
             WithRouteId(service, [](LibraryService& s, int64_t id,
                                     const Request& r, const PathParams& p) {
               return RestoreVersion(s, id, r, p);
             }));
}

}  // namespace ltnav::server::api::library
