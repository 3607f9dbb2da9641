#include "server/api/library_handlers.h"

// Workspaces, routes (list, get, rename, delete), run logs, export, import
// and route planning, and the registration of every library endpoint; a
// route's tree and versions are in version_handlers.cc, its prune in
// prune_handlers.cc, what they share in library_common.h.

#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "db/route_graph.h"
#include "db/route_library.h"
#include "server/api/json_body.h"
#include "server/api/library_common.h"
#include "server/api/problem.h"

namespace ltnav::server::api {
namespace {

using engine::Result;
using engine::Status;
using library::AddPruneRoutes;
using library::AddVersionRoutes;
using library::CheckIfMatch;
using library::CheckNotInUse;
using library::NoContent;
using library::ObjectBody;
using library::OptionalJson;
using library::PageOf;
using library::PageQueryOf;
using library::Problem;
using library::QueryId;
using library::RequireName;
using library::RouteById;
using library::RouteJson;
using library::WithETag;
using library::WithPointer;
using library::WithRouteId;
using nlohmann::json;
using runtime::LibraryService;

Response ListWorkspaces(LibraryService& service) {
  Result<std::vector<db::Workspace>> listed =
      service.Run([](db::RouteLibrary& l) { return l.ListWorkspaces(); });
  if (!listed) return ProblemResponse(listed.error());
  json out = json::array();
  for (const db::Workspace& w : *listed) {
    out.push_back({{"id", w.id},
                   {"name", w.name},
                   {"created_unix_ms", w.created_unix_ms}});
  }
  return JsonResponse(200, {{"workspaces", out}});
}

// The name of a body {"name": …}, the only field a new workspace and a
// renamed route take.
Result<std::string> NameOnlyBody(const Request& request) {
  Result<json> body = ObjectBody(request, false);
  if (!body) return body.error();
  if (Status s = RejectUnknownKeys(*body, {"name"}); !s) return s.error();
  return RequireName(*body);
}

Response CreateWorkspace(LibraryService& service, const Request& request) {
  Result<std::string> name = NameOnlyBody(request);
  if (!name) return ProblemResponse(name.error());
  std::string type;
  Result<json> created = service.Run([&](db::RouteLibrary& l) -> Result<json> {
    // A taken name is a conflict with the library, not a bad value: checked
    // here, under the library's lock, before the library would refuse it.
    Result<std::vector<db::Workspace>> before = l.ListWorkspaces();
    if (!before) return before.error();
    for (const db::Workspace& w : *before) {
      if (w.name == *name) {
        type = problem_type::kNameTaken;
        return engine::FailedPrecondition("workspace name '" + *name +
                                          "' is already used by workspace " +
                                          std::to_string(w.id));
      }
    }
    Result<int64_t> id = l.CreateWorkspace(*name);
    if (!id) return id.error();
    Result<std::vector<db::Workspace>> all = l.ListWorkspaces();
    if (!all) return all.error();
    for (const db::Workspace& w : *all) {
      if (w.id == *id) {
        return json{{"id", w.id},
                    {"name", w.name},
                    {"created_unix_ms", w.created_unix_ms}};
      }
    }
    return engine::Internal("workspace " + std::to_string(*id) +
                            " vanished after it was created");
  });
  if (!created) return Problem(created.error(), type);
  Response r = JsonResponse(201, *created);
  r.headers.emplace_back(
      "Location",
      "/api/v1/workspaces/" + std::to_string((*created)["id"].get<int64_t>()));
  return r;
}

Response ListRoutes(LibraryService& service, const Request& request) {
  Result<PageRequest> page = ParsePageRequest(request);
  if (!page) return ProblemResponse(page.error());
  // The page is read by SQLite (limit and cursor in the query), not cut
  // from the whole list.
  Result<db::PageOf<db::RouteInfo>> listed = service.Run(
      [&](db::RouteLibrary& l) { return l.ListRoutePage(PageQueryOf(*page)); });
  if (!listed) return ProblemResponse(listed.error());
  json out = json::array();
  for (const db::RouteInfo& r : listed->items) {
    out.push_back(RouteJson(r, service.UsedBy(r.id)));
  }
  return PageResponse(request, *page,
                      PageOf(listed->items.size(), listed->next_after_id),
                      {{"routes", out}});
}

Response GetRoute(LibraryService& service, int64_t id) {
  Result<json> route = service.Run(
      [&](db::RouteLibrary& l) { return RouteById(service, l, id); });
  if (!route) return ProblemResponse(route.error());
  return WithETag(JsonResponse(200, *route), *route);
}

Response RenameRoute(LibraryService& service, int64_t id,
                     const Request& request) {
  Result<std::string> name = NameOnlyBody(request);
  if (!name) return ProblemResponse(name.error());
  std::string type;
  Result<json> route = service.Run([&](db::RouteLibrary& l) -> Result<json> {
    Result<db::RouteInfo> info = l.GetRoute(id);
    if (!info) return info.error();
    if (Status s = CheckIfMatch(request, *info, &type); !s) return s.error();
    if (Status s = l.RenameRoute(id, *name); !s) return s.error();
    return RouteById(service, l, id);
  });
  if (!route) return Problem(route.error(), type);
  return WithETag(JsonResponse(200, *route), *route);
}

Response DeleteRoute(LibraryService& service, int64_t id,
                     const Request& request) {
  std::string type;
  Status deleted = service.Run([&](db::RouteLibrary& l) -> Status {
    // Unknown ids are a 404 even when someone "uses" them.
    Result<db::RouteInfo> info = l.GetRoute(id);
    if (!info) return info.error();
    if (Status s = CheckIfMatch(request, *info, &type); !s) return s;
    if (Status s = CheckNotInUse(service, id, "delete", &type); !s) return s;
    return l.DeleteRoute(id);
  });
  if (!deleted) return Problem(deleted.error(), type);
  return NoContent();
}

// A run log as runs and run-trace answers show it (route-runs.json).
json RunJson(const db::RunLog& run) {
  // Metrics are the writer's JSON text; shown as an object when it is one.
  json metrics = json::parse(run.metrics_json, nullptr, false);
  if (metrics.is_discarded() || !metrics.is_object()) {
    metrics = {{"text", run.metrics_json}};
  }
  return {{"id", run.id},
          {"version", run.version},
          {"reverse", run.reverse},
          {"trim_levels", run.trim_levels},
          {"started_unix_ms", run.started_unix_ms},
          {"ended_unix_ms", OptionalJson(run.ended_unix_ms)},
          {"outcome", run.outcome},
          {"metrics", metrics},
          {"trace_bytes", run.trace_bytes}};
}

Response ListRuns(LibraryService& service, int64_t id, const Request& request) {
  Result<PageRequest> page = ParsePageRequest(request);
  if (!page) return ProblemResponse(page.error());
  // Without the traces: a page reads its rows' trace lengths only.
  Result<db::PageOf<db::RunLog>> listed = service.Run([&](db::RouteLibrary& l) {
    return l.ListRunLogPage(id, PageQueryOf(*page));
  });
  if (!listed) return ProblemResponse(listed.error());
  json out = json::array();
  for (const db::RunLog& run : listed->items) out.push_back(RunJson(run));
  return PageResponse(request, *page,
                      PageOf(listed->items.size(), listed->next_after_id),
                      {{"route_id", id}, {"runs", out}});
}

Response ExportRoute(LibraryService& service, int64_t id) {
  Result<std::vector<uint8_t>> bytes =
      service.Run([&](db::RouteLibrary& l) { return l.ExportRouteBytes(id); });
  if (!bytes) return ProblemResponse(bytes.error());
  Response r;
  r.status = 200;
  r.content_type = "application/octet-stream";
  r.body.assign(bytes->begin(), bytes->end());
  // The id only: a route name could hold quotes or line breaks.
  r.headers.emplace_back(
      "Content-Disposition",
      "attachment; filename=\"route-" + std::to_string(id) + ".ltnavroute\"");
  r.headers.emplace_back("Cache-Control", "no-store");
  return r;
}

Response ImportRoute(LibraryService& service, const Request& request) {
  // The route table answered 415 for another media type (BodyType).
  if (request.body.empty()) {
    return ProblemResponse(engine::InvalidArgument(
        "body is empty: send an exported route file", "/file"));
  }
  Result<std::optional<int64_t>> from =
      QueryId(request, "from_workspace_id", false);
  if (!from) return ProblemResponse(from.error());
  Result<std::optional<int64_t>> to =
      QueryId(request, "to_workspace_id", false);
  if (!to) return ProblemResponse(to.error());
  const std::span<const uint8_t> bytes(
      reinterpret_cast<const uint8_t*>(request.body.data()),
      request.body.size());
  Result<json> route = service.Run([&](db::RouteLibrary& l) -> Result<json> {
    Result<int64_t> id = l.ImportRouteBytes(bytes, *from, *to);
    if (!id) return id.error();
    return RouteById(service, l, *id);
  });
  if (!route) return ProblemResponse(route.error());
  Response r = WithETag(JsonResponse(201, *route), *route);
  r.headers.emplace_back(
      "Location",
      "/api/v1/routes/" + std::to_string((*route)["id"].get<int64_t>()));
  return r;
}

Response Plan(LibraryService& service, const Request& request) {
  Result<std::optional<int64_t>> from =
      QueryId(request, "from_workspace_id", true);
  if (!from) return ProblemResponse(from.error());
  Result<std::optional<int64_t>> to = QueryId(request, "to_workspace_id", true);
  if (!to) return ProblemResponse(to.error());
  const std::string by = QueryParam(request.query(), "by").value_or("length");
  if (by != "length" && by != "viewframes") {
    return ProblemResponse(engine::InvalidArgument(
        "must be \"length\" or \"viewframes\", got \"" + by + "\"", "/by"));
  }
  const db::RouteCost cost =
      by == "length" ? db::RouteCost::kLength : db::RouteCost::kViewframes;
  Result<json> plan = service.Run([&](db::RouteLibrary& l) -> Result<json> {
    Result<db::RoutePlan> p = db::PlanRoutes(l, **from, **to, cost);
    if (!p) {
      // from == to is about the query, named as its field.
      return WithPointer(p.error(), "/to_workspace_id");
    }
    Result<std::vector<db::RouteInfo>> routes = l.ListRoutes();
    if (!routes) return routes.error();
    json legs = json::array();
    double length_m = 0.0;
    bool length_known = true;
    int64_t viewframes = 0;
    for (const db::RouteLeg& leg : p->legs) {
      legs.push_back({{"route_id", leg.route_id},
                      {"reverse", leg.reverse},
                      {"from_workspace_id", leg.from_workspace_id},
                      {"to_workspace_id", leg.to_workspace_id}});
      for (const db::RouteInfo& r : *routes) {
        if (r.id != leg.route_id) continue;
        viewframes += r.statistics.viewframe_count;
        if (r.length_m) {
          length_m += *r.length_m;
        } else {
          length_known = false;
        }
      }
    }
    return json{{"from_workspace_id", **from},
                {"to_workspace_id", **to},
                {"by", by},
                {"legs", legs},
                {"length_m", length_known ? json(length_m) : json(nullptr)},
                {"viewframes", viewframes}};
  });
  if (!plan) return ProblemResponse(plan.error());
  return JsonResponse(200, *plan);
}

}  // namespace

void AddLibraryRoutes(RouteTable& routes, LibraryService& library) {
  LibraryService* service = &library;
  routes.Add("GET", "/api/v1/workspaces",
             [service](const Request&, const PathParams&) {
               return ListWorkspaces(*service);
             });
  routes.Add("POST", "/api/v1/workspaces",
             [service](const Request& r, const PathParams&) {
               return CreateWorkspace(*service, r);
             });
  routes.Add("GET", "/api/v1/routes",
             [service](const Request& r, const PathParams&) {
               return ListRoutes(*service, r);
             });
  routes.Add(
      "POST", "/api/v1/routes/import",
      [service](const Request& r, const PathParams&) {
        return ImportRoute(*service, r);
      },
      BodyType::kOctetStream);
  routes.Add(
      "GET", "/api/v1/routes/{id}",
      WithRouteId(library, [](LibraryService& s, int64_t id, const Request&,
                              const PathParams&) { return GetRoute(s, id); }));
  routes.Add("PATCH", "/api/v1/routes/{id}",
             WithRouteId(library, [](LibraryService& s, int64_t id,
                                     const Request& r, const PathParams&) {
               return RenameRoute(s, id, r);
             }));
  routes.Add("DELETE", "/api/v1/routes/{id}",
             WithRouteId(library, [](LibraryService& s, int64_t id,
                                     const Request& r, const PathParams&) {
               return DeleteRoute(s, id, r);
             }));
  AddVersionRoutes(routes, library);
  routes.Add("GET", "/api/v1/routes/{id}/runs",
             WithRouteId(library,
                         [](LibraryService& s, int64_t id, const Request& r,
                            const PathParams&) { return ListRuns(s, id, r); }));
  routes.Add("GET", "/api/v1/routes/{id}/export",
             WithRouteId(library,
                         [](LibraryService& s, int64_t id, const Request&,
                            const PathParams&) { return ExportRoute(s, id); }));
  AddPruneRoutes(routes, library);
  routes.Add("GET", "/api/v1/plan",
             [service](const Request& r, const PathParams&) {
               return Plan(*service, r);
             });
}

}  // namespace ltnav::server::api
