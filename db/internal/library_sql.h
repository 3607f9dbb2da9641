#pragma once

// SQL the route library's files share (route_library.cc: routes, versions,
// export; teach_checkpoints.cc; run_logs.cc): the rows of routes and their
// versions, and paging. Every function runs on the caller's connection,
// inside the caller's GuardedCall (guarded_call.h), and may throw
// SQLite::Exception.

#include <SQLiteCpp/SQLiteCpp.h>

#include <cstdint>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "db/route_library.h"
#include "engine/common/result.h"
#include "engine/ltmap/lt_map.h"

namespace ltnav::db::internal {

// "route 17 not found".
std::string RouteNotFound(int64_t route_id);

// "route 17 version 2", or "route 17" for the current version.
std::string VersionLabel(int64_t route_id, std::optional<int> version);

// The column's integer, nullopt when it is NULL.
std::optional<int64_t> OptionalInt(const SQLite::Column& c);

// The five statistics columns from `first` on (viewframe_count,
// landmark_count, node_count, map_bytes, height).
MapStatistics ReadStatistics(SQLite::Statement& q, int first);

bool RouteExists(SQLite::Database& c, int64_t route_id);

// The row id of version `number` of the route (its current one when
// unset), or the kNotFound to return, naming the route or the version.
engine::Result<int64_t> FindVersion(SQLite::Database& c, int64_t route_id,
                                    std::optional<int> number);

// Writes `map` as version `number` of the route; returns the version's row
// id. Runs inside the caller's write transaction.
int64_t InsertVersion(SQLite::Database& c, int64_t route_id, int number,
                      int64_t created_unix_ms, const std::string& origin,
                      const engine::LtMap& map);

// Reads the version with row id `version_id` back into a map; `label`
// names it in errors (kFailedPrecondition when it is damaged).
engine::Result<engine::LtMap> ReadVersion(SQLite::Database& c,
                                          int64_t version_id,
                                          const std::string& label);

// kInvalidArgument naming the field for an empty name or a negative/NaN
// length; no SQL.
engine::Status ValidateNewRoute(const NewRoute& route);

// kInvalidArgument naming the field when a workspace id names no workspace.
engine::Status CheckWorkspaces(SQLite::Database& c, const NewRoute& route);

// Writes a new route with `map` as version 1 (its length, when not given,
// the polyline through the viewframes' positions); returns its id. Runs
// inside the caller's write transaction; `route` is already validated.
engine::Result<int64_t> InsertRoute(SQLite::Database& c, const NewRoute& route,
                                    const engine::LtMap& map, int64_t now);

// --- Paging (db/README.md, "Paging") ---------------------------------------

// kInvalidArgument naming /limit for a limit below 1.
engine::Status CheckPageLimit(const PageQuery& page);

// Binds "id > ?" (the cursor, or every id) and "LIMIT ?" (one row more than
// the page, to know whether another follows) at `first`, `first + 1`.
void BindPage(SQLite::Statement& q, int first, const PageQuery& page);

// Drops the look-ahead row and sets the cursor when there was one.
template <typename T>
PageOf<T> EndPage(std::vector<T> items, const PageQuery& page) {
  PageOf<T> out;
  if (static_cast<int64_t>(items.size()) > page.limit) {
    items.resize(static_cast<std::size_t>(page.limit));
    out.next_after_id = items.back().id;
  }
  out.items = std::move(items);
  return out;
}

}  // namespace ltnav::db::internal
