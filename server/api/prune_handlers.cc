// The library's prune endpoint, part of AddLibraryRoutes: a dry-run preview
// (every trim, or one by levels or by a byte budget, reached by whole levels
// or by value) and a stored prune as a new version.

#include <algorithm>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "db/route_library.h"
#include "engine/ltmap/lt_map.h"
#include "engine/ltmap/lt_map_value.h"
#include "server/api/json_body.h"
#include "server/api/library_common.h"
#include "server/api/problem.h"
#include "server/api/request_fields.h"

namespace ltnav::server::api::library {
namespace {

using engine::LtMap;
using engine::Result;
using engine::Status;
using nlohmann::json;
using runtime::LibraryService;

// Largest trim or budget a client may ask for (far above any real map).
constexpr int64_t kMaxLevels = 1000;
constexpr int64_t kMaxBudgetBytes = int64_t{1} << 40;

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

Response Prune(LibraryService& service, int64_t id, const Request& request) {
  Result<json> body = ObjectBody(request, /*empty_ok=*/true);
  if (!body) return ProblemResponse(body.error());
  if (Status s = RejectUnknownKeys(
          *body, {"levels", "budget_bytes", "dry_run", "method"});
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
  // How a budget is reached: whole levels, or by value.
  Result<std::string> method =
      OptionalChoice(*body, "method", {"levels", "value"}, "levels");
  if (!method) return ProblemResponse(method.error());
  const bool by_value = *method == "value";
  if (by_value && !*budget) {
    return ProblemResponse(engine::InvalidArgument(
        "method value needs budget_bytes (levels are cut by method levels)",
        "/method"));
  }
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
    Result<json> preview =
        service.Run([&](db::RouteLibrary& l) -> Result<json> {
          Result<db::RouteInfo> info = l.GetRoute(id);
          if (!info) return info.error();
          if (Status s = CheckIfMatch(request, *info, &type); !s)
            return s.error();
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
            Status s = engine::OkStatus();
            if (*levels) {
              s = pruned.PruneLevels(static_cast<int>(**levels));
            } else if (by_value) {
              Result<int> cuts = engine::PruneByValueMerging(pruned, **budget);
              if (!cuts) s = cuts.error();
            } else {
              s = pruned.PruneToBudget(**budget);
            }
            if (!s) {
              return WithPointer(s.error(),
                                 *levels ? "/levels" : "/budget_bytes");
            }
            rows.push_back(PreviewRowJson(RowOf(*map, pruned), before,
                                          homing_min, pruned));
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
    if (Status s = CheckNotInUse(service, id, "prune", &type); !s)
      return s.error();
    Result<int> version = *levels
                              ? l.PruneLevels(id, static_cast<int>(**levels))
                          : by_value ? l.PruneByValue(id, **budget)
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
  r.headers.emplace_back(
      "Location", "/api/v1/routes/" + std::to_string(id) + "/versions/" +
                      std::to_string((*pruned)["version"].get<int64_t>()));
  return r;
}

}  // namespace

void AddPruneRoutes(RouteTable& routes, LibraryService& service) {
  routes.Add(
      "POST", "/api/v1/routes/{id}/prune",
      WithRouteId(service, [](LibraryService& s, int64_t id, const Request& r,
                              const PathParams&) { return Prune(s, id, r); }));
}

}  // namespace ltnav::server::api::library
