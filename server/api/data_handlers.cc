#include "server/api/data_handlers.h"

#include <cmath>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "db/route_library.h"
#include "drivers/plot/route_plot.h"
#include "engine/ltmap/lt_map.h"
#include "server/api/json_body.h"
#include "server/api/library_common.h"
#include "server/api/problem.h"
#include "server/runtime/run_trace.h"

namespace ltnav::server::api {
namespace {

using engine::LtMap;
using engine::Result;
using library::PositionJson;
using library::WithRouteId;
using nlohmann::json;
using runtime::LibraryService;

// Plot sizes a client may ask for.
constexpr int64_t kMinPlotPx = 200;
constexpr int64_t kMaxPlotPx = 4000;

// `?key=` as an integer in [min, max] (QueryInteger), `fallback` when absent.
Result<int64_t> QueryIntegerOr(const Request& request, const std::string& key,
                               int64_t min, int64_t max, int64_t fallback) {
  Result<std::optional<int64_t>> value =
      api::QueryInteger(request, key, min, max);
  if (!value) return value.error();
  return value->value_or(fallback);
}

// `?format=` among `allowed` (the first is the default).
Result<std::string> QueryFormat(const Request& request,
                                const std::vector<std::string>& allowed) {
  const std::string format =
      QueryParam(request.query(), "format").value_or(allowed.front());
  for (const std::string& a : allowed) {
    if (format == a) return format;
  }
  std::string list;
  for (const std::string& a : allowed) list += (list.empty() ? "" : ", ") + a;
  return engine::InvalidArgument(
      "must be one of " + list + ", got '" + format + "'", "/format");
}

// --- Trace ------------------------------------------------------------------

// A CSV field: numbers as JSON writes them, text quoted when it needs it,
// null empty.
std::string CsvField(const json& v) {
  if (v.is_null()) return "";
  if (!v.is_string()) return v.dump();
  const std::string s = v.get<std::string>();
  if (s.find_first_of(",\"\r\n") == std::string::npos) return s;
  std::string quoted = "\"";
  for (char c : s) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
  return quoted + "\"";
}

Response GetTrace(LibraryService& service, int64_t id, const Request& request,
                  const PathParams& params) {
  Result<int64_t> run_id = params.Id("run_id");
  if (!run_id) return ProblemResponse(run_id.error());
  Result<std::string> format = QueryFormat(request, {"json", "csv"});
  if (!format) return ProblemResponse(format.error());
  Result<db::RunLog> run = service.Run(
      [&](db::RouteLibrary& l) { return l.GetRunLog(id, *run_id); });
  if (!run) return ProblemResponse(run.error());
  Result<json> rows = runtime::DecodeTrace(run->trace);
  if (!rows) return ProblemResponse(rows.error());
  const std::vector<std::string>& columns = runtime::TraceColumns();
  if (*format == "csv") {
    Response r;
    r.content_type = "text/csv; charset=utf-8";
    for (size_t c = 0; c < columns.size(); ++c)
      r.body += (c ? "," : "") + columns[c];
    r.body += "\r\n";
    for (const json& row : *rows) {
      for (size_t c = 0; c < columns.size(); ++c)
        r.body += (c ? "," : "") + CsvField(row[c]);
      r.body += "\r\n";
    }
    r.headers.emplace_back("Content-Disposition",
                           "attachment; filename=\"route-" +
                               std::to_string(id) + "-run-" +
                               std::to_string(*run_id) + "-trace.csv\"");
    return r;
  }
  json samples = json::array();
  for (const json& row : *rows) {
    json sample = json::object();
    for (size_t c = 0; c < columns.size(); ++c) sample[columns[c]] = row[c];
    samples.push_back(std::move(sample));
  }
  return JsonResponse(200, {{"route_id", id},
                            {"run_id", run->id},
                            {"version", run->version},
                            {"reverse", run->reverse},
                            {"outcome", run->outcome},
                            {"started_unix_ms", run->started_unix_ms},
                            {"columns", columns},
                            {"samples", samples}});
}

// --- Geometry ---------------------------------------------------------------

struct Geometry {
  int64_t route_id = 0;
  int version = 0;
  std::string name;
  std::optional<double> length_m;
  bool complete = false;
  LtMap map;
};

Result<Geometry> LoadGeometry(LibraryService& service, int64_t id,
                              const Request& request) {
  return service.Run([&](db::RouteLibrary& l) -> Result<Geometry> {
    Result<db::RouteInfo> info = l.GetRoute(id);
    if (!info) return info.error();
    Result<library::RequestedVersion> loaded =
        library::LoadRequestedVersion(l, id, request);
    if (!loaded) return loaded.error();
    return Geometry{.route_id = id,
                    .version = loaded->version,
                    .name = info->name,
                    .length_m = info->length_m,
                    .complete = loaded->map.complete(),
                    .map = std::move(loaded->map)};
  });
}

// The path: the viewframes that have a position, in route order.
json PathJson(const LtMap& map) {
  json path = json::array();
  for (int k = 0; k < map.viewframe_count(); ++k) {
    const engine::Viewframe& v = map.viewframe(k);
    if (v.has_position) path.push_back(PositionJson(v));
  }
  return path;
}

Response GetGeometry(LibraryService& service, int64_t id,
                     const Request& request) {
  Result<std::string> format = QueryFormat(request, {"json", "geojson"});
  if (!format) return ProblemResponse(format.error());
  Result<Geometry> g = LoadGeometry(service, id, request);
  if (!g) return ProblemResponse(g.error());
  const LtMap& map = g->map;
  int with_position = 0;
  for (int k = 0; k < map.viewframe_count(); ++k)
    with_position += map.viewframe(k).has_position;
  const json common = {
      {"route_id", id},
      {"version", g->version},
      {"name", g->name},
      {"frame", "route"},
      {"complete", g->complete},
      {"length_m", g->length_m ? json(*g->length_m) : json(nullptr)},
      {"viewframe_count", map.viewframe_count()},
      {"positioned_viewframes", with_position}};
  if (*format == "json") {
    json viewframes = json::array();
    for (int k = 0; k < map.viewframe_count(); ++k) {
      const engine::Viewframe& v = map.viewframe(k);
      viewframes.push_back({{"index", k},
                            {"position_m", PositionJson(v)},
                            {"merged_count", v.merged_count},
                            {"landmarks", map.ViewframeLandmarkCount(k)}});
    }
    json body = common;
    body["viewframes"] = viewframes;
    body["path_m"] = PathJson(map);
    return JsonResponse(200, body);
  }
  // GeoJSON (RFC 7946) with local coordinates: metres in the route frame,
  // not longitude and latitude; the collection's properties say so.
  json features = json::array();
  const json path = PathJson(map);
  if (path.size() >= 2) {
    features.push_back(
        {{"type", "Feature"},
         {"geometry", {{"type", "LineString"}, {"coordinates", path}}},
         {"properties", {{"kind", "path"}}}});
  }
  for (int k = 0; k < map.viewframe_count(); ++k) {
    const engine::Viewframe& v = map.viewframe(k);
    if (!v.has_position) continue;
    features.push_back(
        {{"type", "Feature"},
         {"geometry", {{"type", "Point"}, {"coordinates", PositionJson(v)}}},
         {"properties",
          {{"kind", "viewframe"},
           {"index", k},
           {"merged_count", v.merged_count},
           {"landmarks", map.ViewframeLandmarkCount(k)}}}});
  }
  json properties = common;
  properties["units"] = "m";
  Response r = JsonResponse(200, {{"type", "FeatureCollection"},
                                  {"properties", properties},
                                  {"features", features}});
  r.content_type = "application/geo+json";
  return r;
}

// --- Plot -------------------------------------------------------------------

// A run's path from its trace's odometry, placed where the route begins
// (forward) or ends (reverse, facing back along the last leg): wheel
// odometry has its own origin, so this is where the run went relative to
// its start, not a surveyed track.
std::vector<Eigen::Vector2d> RunPath(
    const json& rows, bool reverse,
    const std::vector<Eigen::Vector2d>& taught) {
  const std::vector<std::string>& columns = runtime::TraceColumns();
  const auto column = [&](const char* name) {
    return static_cast<size_t>(std::find(columns.begin(), columns.end(), name) -
                               columns.begin());
  };
  const size_t cx = column("odom_x_m"), cy = column("odom_y_m"),
               cyaw = column("odom_yaw_rad");
  Eigen::Vector2d anchor = taught.front();
  double heading = 0.0;
  if (reverse) {
    anchor = taught.back();
    if (taught.size() >= 2) {
      const Eigen::Vector2d back = taught[taught.size() - 2] - taught.back();
      heading = std::atan2(back.y(), back.x());
    }
  }
  std::vector<Eigen::Vector2d> path;
  std::optional<Eigen::Vector3d> first;  // x, y, yaw of the first sample
  for (const json& row : rows) {
    if (!row[cx].is_number() || !row[cy].is_number() || !row[cyaw].is_number())
      continue;
    const Eigen::Vector3d p(row[cx].get<double>(), row[cy].get<double>(),
                            row[cyaw].get<double>());
    if (!first) first = p;
    // Into the start's body frame, then turned to the anchor's heading.
    const double dx = p.x() - first->x(), dy = p.y() - first->y();
    const double c0 = std::cos(-first->z()), s0 = std::sin(-first->z());
    const Eigen::Vector2d local(c0 * dx - s0 * dy, s0 * dx + c0 * dy);
    const double c = std::cos(heading), s = std::sin(heading);
    path.push_back(anchor + Eigen::Vector2d(c * local.x() - s * local.y(),
                                            s * local.x() + c * local.y()));
  }
  return path;
}

Response GetPlot(LibraryService& service, int64_t id, const Request& request) {
  Result<int64_t> runs =
      QueryIntegerOr(request, "runs", 0, kMaxPlotRuns, kDefaultPlotRuns);
  if (!runs) return ProblemResponse(runs.error());
  Result<int64_t> width =
      QueryIntegerOr(request, "width_px", kMinPlotPx, kMaxPlotPx, 1200);
  if (!width) return ProblemResponse(width.error());
  Result<int64_t> height =
      QueryIntegerOr(request, "height_px", kMinPlotPx, kMaxPlotPx, 900);
  if (!height) return ProblemResponse(height.error());
  Result<Geometry> g = LoadGeometry(service, id, request);
  if (!g) return ProblemResponse(g.error());
  drivers::RoutePlot plot;
  plot.title = "route " + std::to_string(id) + " \"" + g->name +
               "\", version " + std::to_string(g->version) +
               " (route frame, m)";
  plot.width_px = static_cast<int>(*width);
  plot.height_px = static_cast<int>(*height);
  for (int k = 0; k < g->map.viewframe_count(); ++k) {
    const engine::Viewframe& v = g->map.viewframe(k);
    if (!v.has_position) continue;
    const Eigen::Vector2d p = v.position_in_route.head<2>();
    plot.taught_path_m.push_back(p);
    plot.taught_viewframes_m.push_back(p);
  }
  if (plot.taught_path_m.empty()) {
    return ProblemResponse(
        engine::FailedPrecondition(
            "route " + std::to_string(id) +
            " has no viewframe positions to plot (a teach without "
            "odometry, or one resumed after a restart, records none)"),
        problem_type::kNoGeometry);
  }
  // The last runs with a trace, oldest first on the legend: the listing
  // (without traces) page by page, then only the chosen runs' traces.
  Result<std::vector<db::RunLog>> chosen =
      service.Run([&](db::RouteLibrary& l) -> Result<std::vector<db::RunLog>> {
        std::vector<int64_t> with_trace;
        db::PageQuery query{.after_id = std::nullopt, .limit = kMaxPageLimit};
        while (*runs > 0) {
          Result<db::PageOf<db::RunLog>> page = l.ListRunLogPage(id, query);
          if (!page) return page.error();
          for (const db::RunLog& run : page->items) {
            if (run.trace_bytes > 0) with_trace.push_back(run.id);
          }
          if (!page->next_after_id) break;
          query.after_id = page->next_after_id;
        }
        std::vector<db::RunLog> out;
        const size_t first =
            with_trace.size() > static_cast<size_t>(*runs)
                ? with_trace.size() - static_cast<size_t>(*runs)
                : 0;
        for (size_t i = first; i < with_trace.size(); ++i) {
          Result<db::RunLog> run = l.GetRunLog(id, with_trace[i]);
          if (!run) return run.error();
          out.push_back(std::move(*run));
        }
        return out;
      });
  if (!chosen) return ProblemResponse(chosen.error());
  for (const db::RunLog& run : *chosen) {
    Result<json> rows = runtime::DecodeTrace(run.trace);
    if (!rows) continue;  // a damaged trace is left off the plot, not fatal
    drivers::RoutePlotSeries series;
    series.label = "run " + std::to_string(run.id) +
                   (run.reverse ? " reverse" : "") + " trim " +
                   std::to_string(run.trim_levels) + " (" + run.outcome + ")";
    series.path_m = RunPath(*rows, run.reverse, plot.taught_path_m);
    if (!series.path_m.empty()) plot.series.push_back(std::move(series));
  }
  Result<std::vector<uint8_t>> png = drivers::EncodeRoutePlotPng(plot);
  if (!png) return ProblemResponse(png.error());
  Response r;
  r.content_type = "image/png";
  r.body.assign(png->begin(), png->end());
  r.headers.emplace_back("Cache-Control", "no-store");
  return r;
}

}  // namespace

void AddDataRoutes(RouteTable& routes, LibraryService& library) {
  routes.Add("GET", "/api/v1/routes/{id}/runs/{run_id}/trace",
             WithRouteId(library, [](LibraryService& s, int64_t id,
                                     const Request& r, const PathParams& p) {
               return GetTrace(s, id, r, p);
             }));
  routes.Add("GET", "/api/v1/routes/{id}/geometry",
             WithRouteId(library, [](LibraryService& s, int64_t id,
                                     const Request& r, const PathParams&) {
               return GetGeometry(s, id, r);
             }));
  routes.Add("GET", "/api/v1/routes/{id}/plot.png",
             WithRouteId(library,
                         [](LibraryService& s, int64_t id, const Request& r,
                            const PathParams&) { return GetPlot(s, id, r); }));
}

}  // namespace ltnav::server::api
