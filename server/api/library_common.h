#pragma once

// What the route library's handler files share (library_handlers.cc,
// version_handlers.cc, prune_handlers.cc, data_handlers.cc): the JSON of a
// route and of a viewframe position, the readers of a name, a query id and
// `?version=`, and the If-Match and in-use checks of a change. Not an API of
// its own: only the handler files of the library include it.

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "db/route_library.h"
#include "engine/common/result.h"
#include "engine/ltmap/lt_map.h"
#include "server/api/http_types.h"
#include "server/api/json_body.h"
#include "server/api/problem.h"
#include "server/api/route_table.h"
#include "server/runtime/library_service.h"

namespace ltnav::server::api::library {

// --- JSON of the library's records ------------------------------------------

// The value, or null.
nlohmann::json OptionalJson(const std::optional<int64_t>& v);

// A map's statistics as route.json and route-version.json show them.
nlohmann::json StatisticsJson(const db::MapStatistics& s);

// A route as route.json shows it; `used_by` is who uses it now ("" none).
nlohmann::json RouteJson(const db::RouteInfo& r, const std::string& used_by);

// The route `id` as route.json, with who uses it; the library's error
// (404 when unknown) otherwise. Call inside LibraryService::Run.
engine::Result<nlohmann::json> RouteById(runtime::LibraryService& service,
                                         db::RouteLibrary& library, int64_t id);

// A viewframe's position in the route frame, [x, y, z] in metres; null when
// the viewframe has none (taught without odometry). The tree, the geometry
// and its GeoJSON all write positions with this.
nlohmann::json PositionJson(const engine::Viewframe& v);

// --- Reading input
// ------------------------------------------------------------

// Longest accepted workspace or route name is kMaxNameBytes
// (library_handlers.h). A required non-empty string at "name".
engine::Result<std::string> RequireName(const nlohmann::json& object);

// A JSON object body; an empty body counts as {} when `empty_ok`.
engine::Result<nlohmann::json> ObjectBody(const Request& request,
                                          bool empty_ok);

// A positive id in the query at `key`: nullopt when absent (400 "is
// required" when `required`); 400 naming the parameter when present but not
// a positive integer that fits in 64 bits.
engine::Result<std::optional<int64_t>> QueryId(const Request& request,
                                               const std::string& key,
                                               bool required);

// A route's map at `?version=`, or at its current version when the query has
// none; with the version's number.
struct RequestedVersion {
  int version = 0;
  engine::LtMap map;
};
// `?version=` must be a positive integer (else 400 naming /version); one
// that names no stored version is a 404, however large (the library numbers
// versions with `int`, so one above INT_MAX names none). An unknown route is
// a 404. Call inside LibraryService::Run.
engine::Result<RequestedVersion> LoadRequestedVersion(db::RouteLibrary& library,
                                                      int64_t id,
                                                      const Request& request);

// --- Answers
// -------------------------------------------------------------------

// 204, no body.
Response NoContent();

// `error` as a problem of `type` (problem_type::k*), or of its code's type
// when `type` is empty.
Response Problem(const engine::Error& error, const std::string& type);

// A route's entity tag: its current version, quoted ("3"). It changes with
// every prune and restore; a rename keeps it (the map is what it guards).
std::string ETagOf(int64_t version);

// The answer with the ETag of `route` (a route.json object).
Response WithETag(Response response, const nlohmann::json& route);

// If-Match against the route's current version: absent, "*" or one of its
// strong entity tags equal to the route's ETag passes; anything else sets
// `type` to precondition-failed (412) and changes nothing. Weak tags
// (W/"3") never match, as for every If-Match.
engine::Status CheckIfMatch(const Request& request, const db::RouteInfo& info,
                            std::string* type);

// kFailedPrecondition while a teach or repeat uses the route; sets `type`
// to route-in-use then.
engine::Status CheckNotInUse(runtime::LibraryService& service, int64_t id,
                             const char* action, std::string* type);

// An invalid-argument error without a field names `pointer` (the request
// field a library refusal came from); any other error unchanged.
engine::Error WithPointer(engine::Error error, const std::string& pointer);

// The library's page query for an API page request.
db::PageQuery PageQueryOf(const PageRequest& page);

// An API page of `count` items read by the library, with its cursor.
Page PageOf(size_t count, const std::optional<int64_t>& next_after_id);

// --- Registration -----------------------------------------------------------

// A handler of one route, `handler(service, id, request, params)`, with the
// {id} path segment parsed first (404 when it is not an id).
template <typename F>
Handler WithRouteId(runtime::LibraryService& service, F handler) {
  return [service = &service, handler](const Request& request,
                                       const PathParams& params) -> Response {
    engine::Result<int64_t> id = params.Id("id");
    if (!id) return ProblemResponse(id.error());
    return handler(*service, *id, request, params);
  };
}

// The parts of AddLibraryRoutes (library_handlers.h) kept in files of their
// own: a route's tree and versions (version_handlers.cc) and its prune
// (prune_handlers.cc).
void AddVersionRoutes(RouteTable& routes, runtime::LibraryService& service);
void AddPruneRoutes(RouteTable& routes, runtime::LibraryService& service);

}  // namespace ltnav::server::api::library
