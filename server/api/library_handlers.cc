#include "server/api/library_handlers.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "db/route_graph.h"
#include "db/route_library.h"
#include "engine/ltmap/lt_map.h"
#include "engine/ltmap/lt_map_value.h"
#include "server/api/json_body.h"
#include "server/api/problem.h"
#include "server/api/request_fields.h"

namespace ltnav::server::api {
namespace {

using engine::Error;
using engine::LtMap;
using engine::Result;
using engine::Status;
using nlohmann::json;
using runtime::LibraryService;

// Largest trim or budget a client may ask for (far above any real map).
constexpr int64_t kMaxLevels = 1000;
constexpr int64_t kMaxBudgetBytes = int64_t{1} << 40;

Response NoContent() {
  Response r;
  r.status = 204;
  r.content_type.clear();
  return r;
}

json OptionalJson(const std::optional<int64_t>& v) {
  return v ? json(*v) : json(nullptr);
}

json StatisticsJson(const db::MapStatistics& s) {
  return {{"viewframes", s.viewframe_count},
          {"landmarks", s.landmark_count},
          {"nodes", s.node_count},
          {"bytes", s.map_bytes},
          {"height", s.height}};
}

json ParametersJson(const LtMap::Options& o) {
  return {{"alive_fraction", o.alive_fraction},
          {"alive_needs_alive_parent", o.alive_needs_alive_parent},
          {"rehome_tracked", o.rehome_tracked},
          {"min_homing_landmarks", o.min_homing_landmarks},
          {"budget_bytes", o.budget_bytes}};
}

json RouteJson(const db::RouteInfo& r, const std::string& used_by) {
  return {{"id", r.id},
          {"name", r.name},
          {"from_workspace_id", OptionalJson(r.from_workspace_id)},
          {"to_workspace_id", OptionalJson(r.to_workspace_id)},
          {"created_unix_ms", r.created_unix_ms},
          {"length_m", r.length_m ? json(*r.length_m) : json(nullptr)},
          {"current_version", r.current_version},
          {"complete", r.complete},
          {"in_use_by", used_by.empty() ? json(nullptr) : json(used_by)},
          {"statistics", StatisticsJson(r.statistics)},
          {"parameters", ParametersJson(r.parameters)}};
}

// --- Reading input ------------------------------------------------------

// A required non-empty name of at most kMaxNameBytes.
Result<std::string> RequireName(const json& object) {
  if (!object.contains("name")) {
    return engine::InvalidArgument("is required", "/name");
  }
  const json& v = object["name"];
  if (!v.is_string()) {
    return engine::InvalidArgument("must be a string, got " + v.dump(),
                                   "/name");
  }
  std::string name = v.get<std::string>();
  if (name.empty()) {
    return engine::InvalidArgument("must not be empty", "/name");
  }
  if (name.size() > kMaxNameBytes) {
    return engine::InvalidArgument(
        "must be at most " + std::to_string(kMaxNameBytes) + " bytes, got " +
            std::to_string(name.size()),
        "/name");
  }
  return name;
}

// A JSON object body; an empty body counts as {} when `empty_ok`.
Result<json> ObjectBody(const Request& request, bool empty_ok) {
  if (empty_ok && request.body.empty()) return json::object();
  return ParseJsonObject(request);
}

// A positive id in the query at `key`: nullopt when absent; 400 naming the
// parameter when present but not a positive integer.
Result<std::optional<int64_t>> QueryId(const Request& request,
                                       const std::string& key, bool required) {
  const std::optional<std::string> text = QueryParam(request.query(), key);
  if (!text) {
    if (required) return engine::InvalidArgument("is required", "/" + key);
    return std::optional<int64_t>();
  }
  int64_t id = 0;
  const auto [end, ec] =
      std::from_chars(text->data(), text->data() + text->size(), id);
  if (text->empty() || ec != std::errc() ||
      end != text->data() + text->size() || id <= 0) {
    return engine::InvalidArgument(
        "must be a positive integer id, got '" + *text + "'", "/" + key);
  }
  return std::optional<int64_t>(id);
}

// --- Handlers -------------------------------------------------------------

// `error` as a problem of `type` (problem_type::k*), or of its code's type
// when `type` is empty.
Response Problem(const Error& error, const std::string& type) {
  return type.empty() ? ProblemResponse(error) : ProblemResponse(error, type);
}

// A route's entity tag: its current version, quoted ("3"). It changes with
// every prune and restore; a rename keeps it (the map is what it guards).
std::string ETagOf(int64_t version) { return "\"" + std::to_string(version) + "\""; }

// The answer with the ETag of `route` (a route.json object).
Response WithETag(Response response, const json& route) {
  response.headers.emplace_back("ETag", ETagOf(route["current_version"].get<int64_t>()));
  return response;
}

// If-Match against the route's current version: absent, "*" or one of its
// strong entity tags equal to the route's ETag passes; anything else sets
// `type` to precondition-failed (412) and changes nothing. Weak tags
// (W/"3") never match, as for every If-Match.
Status CheckIfMatch(const Request& request, const db::RouteInfo& info, std::string* type) {
  const std::string header = request.header("If-Match");
  if (header.empty()) return engine::OkStatus();
  const std::string want = ETagOf(info.current_version);
  std::size_t start = 0;
  while (start <= header.size()) {
    std::size_t end = header.find(',', start);
    if (end == std::string::npos) end = header.size();
    std::string tag = header.substr(start, end - start);
    while (!tag.empty() && (tag.front() == ' ' || tag.front() == '\t')) tag.erase(0, 1);
    while (!tag.empty() && (tag.back() == ' ' || tag.back() == '\t')) tag.pop_back();
    if (tag == "*" || tag == want) return engine::OkStatus();
    start = end + 1;
  }
  *type = problem_type::kPreconditionFailed;
  return engine::FailedPrecondition(
      "route " + std::to_string(info.id) + " is at version " +
      std::to_string(info.current_version) + " (ETag " + want + "), not the one If-Match names (" +
      header + "); someone changed it meanwhile: reload it and decide again");
}

// kFailedPrecondition while a teach or repeat uses the route; sets `type`
// to route-in-use then.
Status CheckNotInUse(LibraryService& service, int64_t id, const char* action,
                     std::string* type) {
  Status s = service.CheckNotInUse(id, action);
  if (!s) *type = problem_type::kRouteInUse;
  return s;
}

Result<json> RouteById(LibraryService& service, db::RouteLibrary& library,
                       int64_t id) {
  Result<db::RouteInfo> info = library.GetRoute(id);
  if (!info) return info.error();
  return RouteJson(*info, service.UsedBy(id));
}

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

Response CreateWorkspace(LibraryService& service, const Request& request) {
  Result<json> body = ObjectBody(request, false);
  if (!body) return ProblemResponse(body.error());
  if (Status s = RejectUnknownKeys(*body, {"name"}); !s) {
    return ProblemResponse(s.error());
  }
  Result<std::string> name = RequireName(*body);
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

// The library's page query for an API page request.
db::PageQuery PageQueryOf(const PageRequest& page) {
  return db::PageQuery{.after_id = page.after_id, .limit = page.limit};
}

// An API page of `count` items read by the library, with its cursor.
Page PageOf(size_t count, const std::optional<int64_t>& next_after_id) {
  return Page{.begin = 0, .end = count, .next_after_id = next_after_id};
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
  return PageResponse(request, *page, PageOf(listed->items.size(), listed->next_after_id),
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
  Result<json> body = ObjectBody(request, false);
  if (!body) return ProblemResponse(body.error());
  if (Status s = RejectUnknownKeys(*body, {"name"}); !s) {
    return ProblemResponse(s.error());
  }
  Result<std::string> name = RequireName(*body);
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

Response DeleteRoute(LibraryService& service, int64_t id, const Request& request) {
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

// ?version= (positive), or the current version.
Result<LtMap> LoadRequestedVersion(db::RouteLibrary& l, int64_t id,
                                   const Request& request) {
  Result<std::optional<int64_t>> version = QueryId(request, "version", false);
  if (!version) return version.error();
  if (*version) {
    if (**version > std::numeric_limits<int>::max()) {
      return engine::NotFound("route " + std::to_string(id) +
                              " has no version " + std::to_string(**version));
    }
    return l.LoadVersion(id, static_cast<int>(**version));
  }
  return l.LoadRoute(id);
}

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
    if (v.has_position) {
      vf["position_m"] = {v.position_in_route.x(), v.position_in_route.y(),
                        v.position_in_route.z()};
    }
    viewframes.push_back(std::move(vf));
  }
  return {{"height", map.height()},
          {"complete", map.complete()},
          {"levels", levels},
          {"nodes", nodes},
          {"viewframes", viewframes}};
}

Response GetTree(LibraryService& service, int64_t id, const Request& request) {
  Result<LtMap> map = service.Run([&](db::RouteLibrary& l) {
    return LoadRequestedVersion(l, id, request);
  });
  if (!map) return ProblemResponse(map.error());
  json body = TreeJson(*map);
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
Response GetVersion(LibraryService& service, int64_t id, const PathParams& params) {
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
  return ProblemResponse(engine::NotFound("route " + std::to_string(id) + " has no version " +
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
    if (Status s = CheckNotInUse(service, id, "restore", &type); !s) return s.error();
    if (Status s = l.RestoreVersion(id, static_cast<int>(*version)); !s) {
      return s.error();
    }
    return RouteById(service, l, id);
  });
  if (!route) return Problem(route.error(), type);
  return WithETag(JsonResponse(200, *route), *route);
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
  Result<db::PageOf<db::RunLog>> listed = service.Run(
      [&](db::RouteLibrary& l) { return l.ListRunLogPage(id, PageQueryOf(*page)); });
  if (!listed) return ProblemResponse(listed.error());
  json out = json::array();
  for (const db::RunLog& run : listed->items) out.push_back(RunJson(run));
  return PageResponse(request, *page, PageOf(listed->items.size(), listed->next_after_id),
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

// What the followability prediction says of a pruned map (one whose
// predicted success is under this is flagged).
constexpr double kFollowableSuccess = 0.9;

json PreviewRowJson(const LtMap::PrunePreviewRow& row,
                    int64_t viewframes_before, int homing_min,
                    const LtMap& pruned) {
  const double predicted = engine::PredictFollowability(pruned).success;
  return {{"trim", row.trim},
          {"height", row.height},
          {"viewframes", row.viewframe_count},
          {"landmarks", row.landmark_count},
          {"bytes", row.bytes},
          {"memory_pct", row.memory_percent},
          {"min_viewframe_landmarks", row.min_viewframe_landmarks},
          {"merged_viewframes", viewframes_before - row.viewframe_count},
          {"homing_ok", row.min_viewframe_landmarks >= homing_min},
          {"predicted_success", predicted},
          {"followable", predicted >= kFollowableSuccess}};
}

// The row of a pruned copy, against the untrimmed `original`.
LtMap::PrunePreviewRow RowOf(const LtMap& original, const LtMap& pruned) {
  LtMap::PrunePreviewRow row;
  row.trim = original.height() - pruned.height();
  row.height = pruned.height();
  const engine::MemoryUsage usage = pruned.Memory();
  row.viewframe_count = usage.viewframe_count;
  row.landmark_count = usage.landmark_count;
  row.bytes = usage.total_bytes();
  const int64_t before = original.Memory().total_bytes();
  row.memory_percent = before > 0 ? 100.0 * static_cast<double>(row.bytes) /
                                        static_cast<double>(before)
                                  : 0.0;
  row.min_viewframe_landmarks =
      pruned.viewframe_count() > 0 ? std::numeric_limits<int64_t>::max() : 0;
  for (int k = 0; k < pruned.viewframe_count(); ++k) {
    row.min_viewframe_landmarks =
        std::min(row.min_viewframe_landmarks, pruned.ViewframeLandmarkCount(k));
  }
  return row;
}

// Pruning errors name the request field they came from.
Error WithPointer(Error error, const std::string& pointer) {
  if (error.code == engine::ErrorCode::kInvalidArgument &&
      error.pointer.empty()) {
    error.pointer = pointer;
  }
  return error;
}

Response Prune(LibraryService& service, int64_t id, const Request& request) {
  Result<json> body = ObjectBody(request, /*empty_ok=*/true);
  if (!body) return ProblemResponse(body.error());
  if (Status s =
          RejectUnknownKeys(*body, {"levels", "budget_bytes", "dry_run"});
      !s) {
    return ProblemResponse(s.error());
  }
  Result<std::optional<int64_t>> levels =
      OptionalInteger(*body, "levels", 0, kMaxLevels);
  if (!levels) return ProblemResponse(levels.error());
  Result<std::optional<int64_t>> budget =
      OptionalInteger(*body, "budget_bytes", 1, kMaxBudgetBytes);
  if (!budget) return ProblemResponse(budget.error());
  Result<bool> dry_run = OptionalBool(*body, "dry_run", false);
  if (!dry_run) return ProblemResponse(dry_run.error());
  if (*levels && *budget) {
    return ProblemResponse(engine::InvalidArgument(
        "give levels or budget_bytes, not both", "/budget_bytes"));
  }
  if (!*dry_run && *levels && **levels == 0) {
    return ProblemResponse(engine::InvalidArgument(
        "must be >= 1 for a real prune (0 would store an identical version)",
        "/levels"));
  }
  if (!*dry_run && !*levels && !*budget) {
    return ProblemResponse(engine::InvalidArgument(
        "levels or budget_bytes is required unless dry_run is true",
        "/levels"));
  }

  std::string type;
  if (*dry_run) {
    Result<json> preview = service.Run([&](db::RouteLibrary& l)
                                           -> Result<json> {
      Result<db::RouteInfo> info = l.GetRoute(id);
      if (!info) return info.error();
      if (Status s = CheckIfMatch(request, *info, &type); !s) return s.error();
      Result<LtMap> map = l.LoadRoute(id);
      if (!map) return map.error();
      const int homing_min = map->options().min_homing_landmarks;
      const int64_t before = map->viewframe_count();
      json rows = json::array();
      if (!*levels && !*budget) {
        LtMap trimmed = *map;
        for (const LtMap::PrunePreviewRow& row : map->PreviewPrune()) {
          if (row.trim > 0) {
            if (Status s = trimmed.PruneLevels(1); !s) return s.error();
          }
          rows.push_back(PreviewRowJson(row, before, homing_min, trimmed));
        }
      } else {
        LtMap pruned = *map;
        const Status s = *levels
                             ? pruned.PruneLevels(static_cast<int>(**levels))
                             : pruned.PruneToBudget(**budget);
        if (!s) {
          return WithPointer(s.error(), *levels ? "/levels" : "/budget_bytes");
        }
        rows.push_back(
            PreviewRowJson(RowOf(*map, pruned), before, homing_min, pruned));
      }
      return json{{"route_id", id},
                  {"version", info->current_version},
                  {"dry_run", true},
                  {"homing_min_landmarks", homing_min},
                  {"rows", rows}};
    });
    if (!preview) return Problem(preview.error(), type);
    return JsonResponse(200, *preview);
  }

  Result<json> pruned = service.Run([&](db::RouteLibrary& l) -> Result<json> {
    Result<db::RouteInfo> info = l.GetRoute(id);
    if (!info) return info.error();
    if (Status s = CheckIfMatch(request, *info, &type); !s) return s.error();
    if (Status s = CheckNotInUse(service, id, "prune", &type); !s) return s.error();
    Result<int> version = *levels
                              ? l.PruneLevels(id, static_cast<int>(**levels))
                              : l.PruneToBudget(id, **budget);
    if (!version) {
      return WithPointer(version.error(),
                         *levels ? "/levels" : "/budget_bytes");
    }
    Result<json> route = RouteById(service, l, id);
    if (!route) return route.error();
    return json{{"version", *version}, {"route", *route}};
  });
  if (!pruned) return Problem(pruned.error(), type);
  // Stored: a new version, created. Location names it; ETag is the route's.
  Response r = WithETag(JsonResponse(201, *pruned), (*pruned)["route"]);
  r.headers.emplace_back("Location", "/api/v1/routes/" + std::to_string(id) + "/versions/" +
                                         std::to_string((*pruned)["version"].get<int64_t>()));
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
  // Wraps a handler of one route: the {id} segment parsed first (404 when
  // it is not an id).
  auto with_id = [service](auto handler) -> Handler {
    return [service, handler](const Request& request,
                              const PathParams& params) -> Response {
      Result<int64_t> id = params.Id("id");
      if (!id) return ProblemResponse(id.error());
      return handler(*service, *id, request, params);
    };
  };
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
  routes.Add("POST", "/api/v1/routes/import",
             [service](const Request& r, const PathParams&) {
               return ImportRoute(*service, r);
             },
             BodyType::kOctetStream);
  routes.Add("GET", "/api/v1/routes/{id}",
             with_id([](LibraryService& s, int64_t id, const Request&,
                        const PathParams&) { return GetRoute(s, id); }));
  routes.Add("PATCH", "/api/v1/routes/{id}",
             with_id([](LibraryService& s, int64_t id, const Request& r,
                        const PathParams&) { return RenameRoute(s, id, r); }));
  routes.Add("DELETE", "/api/v1/routes/{id}",
             with_id([](LibraryService& s, int64_t id, const Request& r,
                        const PathParams&) { return DeleteRoute(s, id, r); }));
  routes.Add("GET", "/api/v1/routes/{id}/tree",
             with_id([](LibraryService& s, int64_t id, const Request& r,
                        const PathParams&) { return GetTree(s, id, r); }));
  routes.Add("GET", "/api/v1/routes/{id}/versions",
             with_id([](LibraryService& s, int64_t id, const Request&,
                        const PathParams&) { return ListVersions(s, id); }));
  routes.Add("GET", "/api/v1/routes/{id}/versions/{version}",
             with_id([](LibraryService& s, int64_t id, const Request&,
                        const PathParams& p) { return GetVersion(s, id, p); }));
  routes.Add(
      "POST", "/api/v1/routes/{id}/versions/{version}/restore",
      with_id([](LibraryService& s, int64_t id, const Request& r,
                 const PathParams& p) { return RestoreVersion(s, id, r, p); }));
  routes.Add("GET", "/api/v1/routes/{id}/runs",
             with_id([](LibraryService& s, int64_t id, const Request& r,
                        const PathParams&) { return ListRuns(s, id, r); }));
  routes.Add("GET", "/api/v1/routes/{id}/export",
             with_id([](LibraryService& s, int64_t id, const Request&,
                        const PathParams&) { return ExportRoute(s, id); }));
  routes.Add("POST", "/api/v1/routes/{id}/prune",
             with_id([](LibraryService& s, int64_t id, const Request& r,
                        const PathParams&) { return Prune(s, id, r); }));
  routes.Add("GET", "/api/v1/plan",
             [service](const Request& r, const PathParams&) {
               return Plan(*service, r);
             });
}

}  // namespace ltnav::server::api
