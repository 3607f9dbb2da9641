#include "db/route_library.h"

#include <SQLiteCpp/SQLiteCpp.h>
#include <fcntl.h>
#include <sqlite3.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <iterator>
#include <limits>
#include <utility>

#include "db/internal/map_codec.h"
#include "db/route_file.h"
#include "engine/common/validate.h"
#include "engine/ltmap/lt_map_value.h"

namespace ltnav::db {
namespace {

using engine::Error;
using engine::ErrorCode;
using engine::LtMap;
using engine::LtMapSnapshot;
using engine::Result;
using engine::Status;

// SQLiteCpp throws; every public method catches here and says what it was
// doing (db/README.md). Busy/locked: another writer, retry may help. Full,
// read-only, I/O and damage: the disk or file must be fixed first.
Error FromSqlite(const SQLite::Exception& e, const std::string& doing) {
  const int code = e.getErrorCode() & 0xff;
  std::string message = "cannot " + doing + ": ";
  switch (code) {
    case SQLITE_BUSY:
    case SQLITE_LOCKED:
      return engine::Unavailable(message + "the database is busy (" +
                                 e.what() + "); retry later");
    case SQLITE_FULL:
      return engine::FailedPrecondition(
          message + "the disk or database is full (" + e.what() +
          "); nothing was changed");
    case SQLITE_READONLY:
      return engine::FailedPrecondition(message + "the database is read-only (" +
                                        e.what() + "); nothing was changed");
    case SQLITE_IOERR:
    case SQLITE_CORRUPT:
    case SQLITE_NOTADB:
    case SQLITE_CANTOPEN:
      return engine::FailedPrecondition(message + e.what());
    default:
      return engine::Internal(message + e.what());
  }
}

std::string RouteNotFound(int64_t route_id) {
  return "route " + std::to_string(route_id) + " not found";
}

// The columns ListRoutes and GetRoute read, in this order.
constexpr const char* kRouteSelect = R"sql(
SELECT r.id, r.name, r.from_workspace_id, r.to_workspace_id,
       r.created_unix_ms, r.length_m, r.current_version,
       v.complete, v.alive_fraction, v.alive_needs_alive_parent,
       v.rehome_tracked, v.min_homing_landmarks, v.budget_bytes,
       v.viewframe_count, v.landmark_count, v.node_count, v.map_bytes,
       v.height
FROM routes r
JOIN route_versions v ON v.route_id = r.id AND v.number = r.current_version
)sql";

std::optional<int64_t> OptionalInt(const SQLite::Column& c) {
  if (c.isNull()) return std::nullopt;
  return c.getInt64();
}

MapStatistics ReadStatistics(SQLite::Statement& q, int first) {
  MapStatistics s;
  s.viewframe_count = q.getColumn(first).getInt64();
  s.landmark_count = q.getColumn(first + 1).getInt64();
  s.node_count = q.getColumn(first + 2).getInt64();
  s.map_bytes = q.getColumn(first + 3).getInt64();
  s.height = q.getColumn(first + 4).getInt();
  return s;
}

RouteInfo ReadRouteRow(SQLite::Statement& q) {
  RouteInfo r;
  r.id = q.getColumn(0).getInt64();
  r.name = q.getColumn(1).getString();
  r.from_workspace_id = OptionalInt(q.getColumn(2));
  r.to_workspace_id = OptionalInt(q.getColumn(3));
  r.created_unix_ms = q.getColumn(4).getInt64();
  if (!q.getColumn(5).isNull()) r.length_m = q.getColumn(5).getDouble();
  r.current_version = q.getColumn(6).getInt();
  r.complete = q.getColumn(7).getInt() != 0;
  r.parameters.alive_fraction = q.getColumn(8).getDouble();
  r.parameters.alive_needs_alive_parent = q.getColumn(9).getInt() != 0;
  r.parameters.rehome_tracked = q.getColumn(10).getInt() != 0;
  r.parameters.min_homing_landmarks = q.getColumn(11).getInt();
  r.parameters.budget_bytes = q.getColumn(12).getInt64();
  r.statistics = ReadStatistics(q, 13);
  return r;
}

std::optional<double> PolylineLength(const LtMap& map) {
  if (map.viewframe_count() == 0) return std::nullopt;
  double length_m = 0.0;
  for (int k = 0; k < map.viewframe_count(); ++k) {
    if (!map.viewframe(k).has_position) return std::nullopt;
    if (k == 0) continue;
    length_m += (map.viewframe(k).position_in_route -
                 map.viewframe(k - 1).position_in_route)
                    .norm();
  }
  return length_m;
}

bool RouteExists(SQLite::Database& c, int64_t route_id) {
  SQLite::Statement q(c, "SELECT 1 FROM routes WHERE id = ?");
  q.bind(1, route_id);
  return q.executeStep();
}

// The row id of version `number` of the route, or the kNotFound to return.
Result<int64_t> FindVersion(SQLite::Database& c, int64_t route_id,
                            std::optional<int> number) {
  SQLite::Statement q(
      c, number.has_value()
             ? "SELECT id FROM route_versions WHERE route_id = ? AND number = ?"
             : "SELECT v.id FROM routes r JOIN route_versions v ON "
               "v.route_id = r.id AND v.number = r.current_version "
               "WHERE r.id = ?");
  q.bind(1, route_id);
  if (number.has_value()) q.bind(2, *number);
  if (q.executeStep()) return q.getColumn(0).getInt64();
  if (!RouteExists(c, route_id)) return engine::NotFound(RouteNotFound(route_id));
  return engine::NotFound("route " + std::to_string(route_id) +
                          " has no version " +
                          std::to_string(number.value_or(0)));
}

// Writes `map` as version `number` of the route; returns the version's row
// id. Runs inside the caller's transaction.
int64_t InsertVersion(SQLite::Database& c, int64_t route_id, int number,
                      int64_t created_unix_ms, const std::string& origin,
                      const LtMap& map) {
  const LtMapSnapshot snapshot = map.Snapshot();
  const engine::MemoryUsage usage = map.Memory();
  SQLite::Statement v(c, R"sql(
INSERT INTO route_versions (route_id, number, created_unix_ms, origin,
  alive_fraction, alive_needs_alive_parent, rehome_tracked,
  min_homing_landmarks, budget_bytes, complete, viewframe_count,
  landmark_count, node_count, map_bytes, height)
VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?))sql");
  v.bind(1, route_id);
  v.bind(2, number);
  v.bind(3, created_unix_ms);
  v.bind(4, origin);
  v.bind(5, snapshot.options.alive_fraction);
  v.bind(6, snapshot.options.alive_needs_alive_parent ? 1 : 0);
  v.bind(7, snapshot.options.rehome_tracked ? 1 : 0);
  v.bind(8, snapshot.options.min_homing_landmarks);
  v.bind(9, static_cast<int64_t>(snapshot.options.budget_bytes));
  v.bind(10, snapshot.complete ? 1 : 0);
  v.bind(11, usage.viewframe_count);
  v.bind(12, usage.landmark_count);
  v.bind(13, usage.node_count);
  v.bind(14, usage.total_bytes());
  v.bind(15, map.height());
  v.exec();
  const int64_t version_id = c.getLastInsertRowid();

  SQLite::Statement n(c,
                      "INSERT INTO nodes (version_id, node_index, "
                      "parent_index, landmark_count, has_track_ids) "
                      "VALUES (?, ?, ?, ?, ?)");
  for (std::size_t i = 0; i < snapshot.nodes.size(); ++i) {
    const LtMapSnapshot::NodeData& node = snapshot.nodes[i];
    n.bind(1, version_id);
    n.bind(2, static_cast<int64_t>(i));
    n.bind(3, node.parent);
    n.bind(4, static_cast<int64_t>(node.landmarks.size()));
    n.bind(5, node.track_ids.empty() ? 0 : 1);
    n.exec();
    n.reset();
  }

  const internal::PackedMap packed = internal::PackLandmarks(snapshot);
  SQLite::Statement b(c,
                      "INSERT INTO landmark_blobs (version_id, landmarks, "
                      "track_ids) VALUES (?, ?, ?)");
  // An empty vector's data() may be null, which SQLite stores as NULL.
  static constexpr uint8_t kEmpty = 0;
  auto bind_bytes = [&b](int index, const std::vector<uint8_t>& bytes) {
    b.bindNoCopy(index, bytes.empty() ? &kEmpty : bytes.data(),
                 static_cast<int>(bytes.size()));
  };
  b.bind(1, version_id);
  bind_bytes(2, packed.landmarks);
  bind_bytes(3, packed.track_ids);
  b.exec();

  SQLite::Statement f(c,
                      "INSERT INTO viewframes (version_id, viewframe_index, "
                      "end_node, merged_count, has_position, x_m, y_m, z_m) "
                      "VALUES (?, ?, ?, ?, ?, ?, ?, ?)");
  for (std::size_t k = 0; k < snapshot.viewframes.size(); ++k) {
    const engine::Viewframe& vf = snapshot.viewframes[k];
    f.bind(1, version_id);
    f.bind(2, static_cast<int64_t>(k));
    f.bind(3, vf.end_node);
    f.bind(4, vf.merged_count);
    f.bind(5, vf.has_position ? 1 : 0);
    f.bind(6, vf.position_in_route.x());
    f.bind(7, vf.position_in_route.y());
    f.bind(8, vf.position_in_route.z());
    f.exec();
    f.reset();
  }
  return version_id;
}

// Reads the version with row id `version_id` back into a map.
Result<LtMap> ReadVersion(SQLite::Database& c, int64_t version_id,
                          const std::string& label) {
  LtMapSnapshot s;
  {
    SQLite::Statement v(c,
                        "SELECT alive_fraction, alive_needs_alive_parent, "
                        "rehome_tracked, min_homing_landmarks, budget_bytes, "
                        "complete FROM route_versions WHERE id = ?");
    v.bind(1, version_id);
    if (!v.executeStep()) return engine::NotFound(label + " not found");
    s.options.alive_fraction = v.getColumn(0).getDouble();
    s.options.alive_needs_alive_parent = v.getColumn(1).getInt() != 0;
    s.options.rehome_tracked = v.getColumn(2).getInt() != 0;
    s.options.min_homing_landmarks = v.getColumn(3).getInt();
    s.options.budget_bytes = v.getColumn(4).getInt64();
    s.complete = v.getColumn(5).getInt() != 0;
  }
  std::vector<internal::NodeLayout> layout;
  {
    SQLite::Statement n(c,
                        "SELECT parent_index, landmark_count, has_track_ids "
                        "FROM nodes WHERE version_id = ? ORDER BY node_index");
    n.bind(1, version_id);
    while (n.executeStep()) {
      layout.push_back({n.getColumn(0).getInt(), n.getColumn(1).getInt64(),
                        n.getColumn(2).getInt() != 0});
    }
  }
  {
    SQLite::Statement b(c,
                        "SELECT landmarks, track_ids FROM landmark_blobs "
                        "WHERE version_id = ?");
    b.bind(1, version_id);
    if (!b.executeStep()) {
      return engine::FailedPrecondition(label +
                                        " is damaged: its landmarks are missing");
    }
    const SQLite::Column landmarks = b.getColumn(0);
    const SQLite::Column track_ids = b.getColumn(1);
    Status unpacked = internal::UnpackLandmarks(
        layout,
        {static_cast<const uint8_t*>(landmarks.getBlob()),
         static_cast<std::size_t>(landmarks.getBytes())},
        {static_cast<const uint8_t*>(track_ids.getBlob()),
         static_cast<std::size_t>(track_ids.getBytes())},
        &s);
    if (!unpacked) {
      return engine::FailedPrecondition(label + " is damaged: " +
                                        unpacked.error().message);
    }
  }
  {
    SQLite::Statement f(c,
                        "SELECT end_node, merged_count, has_position, x_m, "
                        "y_m, z_m FROM viewframes WHERE version_id = ? "
                        "ORDER BY viewframe_index");
    f.bind(1, version_id);
    while (f.executeStep()) {
      engine::Viewframe vf;
      vf.end_node = f.getColumn(0).getInt();
      vf.merged_count = f.getColumn(1).getInt();
      vf.has_position = f.getColumn(2).getInt() != 0;
      vf.position_in_route = {f.getColumn(3).getDouble(),
                              f.getColumn(4).getDouble(),
                              f.getColumn(5).getDouble()};
      s.viewframes.push_back(vf);
    }
  }
  Result<LtMap> map = LtMap::FromSnapshot(s);
  if (!map) {
    return engine::FailedPrecondition(label + " is damaged: " +
                                      map.error().message);
  }
  return map;
}

std::string VersionLabel(int64_t route_id, std::optional<int> version) {
  return "route " + std::to_string(route_id) +
         (version ? " version " + std::to_string(*version) : std::string());
}

Status ValidateNewRoute(const NewRoute& route) {
  if (route.name.empty()) {
    return engine::InvalidArgument("route name must not be empty", "/name");
  }
  if (!route.length_m.has_value()) return engine::OkStatus();
  return engine::RequireNonNegative("length_m", *route.length_m);
}

// kInvalidArgument naming the field when a workspace id names no workspace.
Status CheckWorkspaces(SQLite::Database& c, const NewRoute& route) {
  const std::pair<const char*, std::optional<int64_t>> ends[] = {
      {"from_workspace_id", route.from_workspace_id},
      {"to_workspace_id", route.to_workspace_id}};
  for (const auto& [field, id] : ends) {
    if (!id.has_value()) continue;
    SQLite::Statement q(c, "SELECT 1 FROM workspaces WHERE id = ?");
    q.bind(1, *id);
    if (!q.executeStep()) {
      return engine::InvalidArgument(
          std::string(field) + " " + std::to_string(*id) +
              " names no workspace",
          std::string("/") + field);
    }
  }
  return engine::OkStatus();
}

// Writes a new route with `map` as version 1; returns its id. Runs inside
// the caller's write transaction; `route` is already validated.
Result<int64_t> InsertRoute(SQLite::Database& c, const NewRoute& route,
                            const LtMap& map, int64_t now) {
  if (Status ok = CheckWorkspaces(c, route); !ok) return ok.error();
  // Ids are never reused (SQLite would hand out a deleted newest id again):
  // a client holding the id of a deleted route must get a 404, not another
  // route. The highest id ever given is kept in meta.
  const int64_t route_id =
      c.execAndGet(
           "SELECT max(coalesce((SELECT max(id) FROM routes), 0), "
           "coalesce((SELECT CAST(value AS INTEGER) FROM meta "
           "WHERE key = 'route_id_high_water'), 0)) + 1")
          .getInt64();
  SQLite::Statement h(c,
                      "INSERT INTO meta (key, value) VALUES "
                      "('route_id_high_water', ?) ON CONFLICT (key) DO "
                      "UPDATE SET value = excluded.value");
  h.bind(1, std::to_string(route_id));
  h.exec();
  SQLite::Statement r(c, R"sql(
INSERT INTO routes (id, name, from_workspace_id, to_workspace_id,
                    created_unix_ms, length_m, current_version)
VALUES (?, ?, ?, ?, ?, ?, 1))sql");
  r.bind(1, route_id);
  r.bind(2, route.name);
  if (route.from_workspace_id) r.bind(3, *route.from_workspace_id);
  if (route.to_workspace_id) r.bind(4, *route.to_workspace_id);
  r.bind(5, now);
  const std::optional<double> length_m =
      route.length_m.has_value() ? route.length_m : PolylineLength(map);
  if (length_m) r.bind(6, *length_m);
  r.exec();
  InsertVersion(c, route_id, /*number=*/1, now, "saved", map);
  return route_id;
}

std::string TeachLabel(int64_t teach_id) {
  return "teach " + std::to_string(teach_id);
}

constexpr const char* kTeachSelect = R"sql(
SELECT id, name, from_workspace_id, to_workspace_id, length_m,
       alive_fraction, alive_needs_alive_parent, rehome_tracked,
       min_homing_landmarks, budget_bytes, started_unix_ms, updated_unix_ms,
       viewframe_count, landmark_count, node_count, map_bytes, height
FROM teach_checkpoints
)sql";

TeachCheckpoint ReadTeachRow(SQLite::Statement& q) {
  TeachCheckpoint t;
  t.id = q.getColumn(0).getInt64();
  t.route.name = q.getColumn(1).getString();
  t.route.from_workspace_id = OptionalInt(q.getColumn(2));
  t.route.to_workspace_id = OptionalInt(q.getColumn(3));
  if (!q.getColumn(4).isNull()) t.route.length_m = q.getColumn(4).getDouble();
  t.parameters.alive_fraction = q.getColumn(5).getDouble();
  t.parameters.alive_needs_alive_parent = q.getColumn(6).getInt() != 0;
  t.parameters.rehome_tracked = q.getColumn(7).getInt() != 0;
  t.parameters.min_homing_landmarks = q.getColumn(8).getInt();
  t.parameters.budget_bytes = q.getColumn(9).getInt64();
  t.started_unix_ms = q.getColumn(10).getInt64();
  t.updated_unix_ms = q.getColumn(11).getInt64();
  t.statistics = ReadStatistics(q, 12);
  return t;
}

// The teach's row, or kNotFound naming it.
Result<TeachCheckpoint> FindTeach(SQLite::Database& c, int64_t teach_id) {
  SQLite::Statement q(c, std::string(kTeachSelect) + "WHERE id = ?");
  q.bind(1, teach_id);
  if (!q.executeStep()) {
    return engine::NotFound(TeachLabel(teach_id) + " not found");
  }
  return ReadTeachRow(q);
}

// The checkpointed map of a teach row (or an empty map before the first
// checkpoint). Runs inside the caller's transaction.
Result<LtMap> ReadTeachMap(SQLite::Database& c, const TeachCheckpoint& teach) {
  SQLite::Statement q(c, "SELECT map FROM teach_checkpoints WHERE id = ?");
  q.bind(1, teach.id);
  if (!q.executeStep()) {
    return engine::NotFound(TeachLabel(teach.id) + " not found");
  }
  const SQLite::Column blob = q.getColumn(0);
  if (blob.isNull()) {
    Result<LtMap> empty = LtMap::Create(teach.parameters);
    if (!empty) {
      return engine::FailedPrecondition(TeachLabel(teach.id) +
                                        " is damaged: " +
                                        empty.error().message);
    }
    return empty;
  }
  Result<RouteFile> file = DecodeRouteFile(
      {static_cast<const uint8_t*>(blob.getBlob()),
       static_cast<std::size_t>(blob.getBytes())});
  if (!file) {
    return engine::FailedPrecondition(TeachLabel(teach.id) +
                                      " checkpoint is damaged: " +
                                      file.error().message);
  }
  Result<LtMap> map = LtMap::FromSnapshot(file->map);
  if (!map) {
    return engine::FailedPrecondition(TeachLabel(teach.id) +
                                      " checkpoint is damaged: " +
                                      map.error().message);
  }
  return map;
}

// The columns every run-log read selects, in ReadRunRow's order; `trace`
// is the blob itself or NULL (a listing reads only its length).
std::string RunSelect(bool with_trace) {
  return std::string(R"sql(
SELECT l.id, coalesce(v.number, 0), l.direction, l.trim_levels,
       l.started_unix_ms, l.ended_unix_ms, l.outcome, l.metrics_json,
       coalesce(length(l.trace), 0), )sql") +
         (with_trace ? "l.trace" : "NULL") + R"sql(
FROM run_logs l LEFT JOIN route_versions v ON v.id = l.version_id
)sql";
}

RunLog ReadRunRow(SQLite::Statement& q, int64_t route_id) {
  RunLog run;
  run.id = q.getColumn(0).getInt64();
  run.route_id = route_id;
  run.version = q.getColumn(1).getInt();
  run.reverse = q.getColumn(2).getString() == "reverse";
  run.trim_levels = q.getColumn(3).getInt();
  run.started_unix_ms = q.getColumn(4).getInt64();
  run.ended_unix_ms = OptionalInt(q.getColumn(5));
  run.outcome = q.getColumn(6).getString();
  run.metrics_json = q.getColumn(7).getString();
  run.trace_bytes = q.getColumn(8).getInt64();
  const SQLite::Column trace = q.getColumn(9);
  const auto* bytes = static_cast<const uint8_t*>(trace.getBlob());
  if (bytes != nullptr) {
    run.trace.assign(bytes, bytes + static_cast<std::size_t>(trace.getBytes()));
  }
  return run;
}

Status CheckPageLimit(const PageQuery& page) {
  if (page.limit < 1) {
    return engine::InvalidArgument("limit must be >= 1, got " + std::to_string(page.limit),
                                   "/limit");
  }
  return engine::OkStatus();
}

// Binds "id > ?" (the cursor, or every id) and "LIMIT ?" (one row more than
// the page, to know whether another follows) at `first`, `first + 1`.
void BindPage(SQLite::Statement& q, int first, const PageQuery& page) {
  q.bind(first, page.after_id.value_or(std::numeric_limits<int64_t>::min()));
  q.bind(first + 1, page.limit < std::numeric_limits<int64_t>::max() ? page.limit + 1 : page.limit);
}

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

}  // namespace

RouteLibrary::RouteLibrary(Database& database,
                           std::function<int64_t()> now_unix_ms)
    : database_(database), now_unix_ms_(std::move(now_unix_ms)) {}

Result<int64_t> RouteLibrary::CreateWorkspace(const std::string& name) {
  if (name.empty()) {
    return engine::InvalidArgument("workspace name must not be empty", "/name");
  }
  try {
    SQLite::Database& c = database_.connection();
    SQLite::Transaction t(c, SQLite::TransactionBehavior::IMMEDIATE);
    SQLite::Statement exists(c, "SELECT id FROM workspaces WHERE name = ?");
    exists.bind(1, name);
    if (exists.executeStep()) {
      return engine::InvalidArgument(
          "workspace name '" + name + "' is already used by workspace " +
              std::to_string(exists.getColumn(0).getInt64()),
          "/name");
    }
    SQLite::Statement q(
        c, "INSERT INTO workspaces (name, created_unix_ms) VALUES (?, ?)");
    q.bind(1, name);
    q.bind(2, now_unix_ms_());
    q.exec();
    const int64_t id = c.getLastInsertRowid();
    t.commit();
    return id;
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, "create workspace '" + name + "'");
  }
}

Result<std::vector<Workspace>> RouteLibrary::ListWorkspaces() {
  try {
    SQLite::Statement q(database_.connection(),
                        "SELECT id, name, created_unix_ms FROM workspaces "
                        "ORDER BY id");
    std::vector<Workspace> out;
    while (q.executeStep()) {
      out.push_back({q.getColumn(0).getInt64(), q.getColumn(1).getString(),
                     q.getColumn(2).getInt64()});
    }
    return out;
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, "list workspaces");
  }
}

Result<int64_t> RouteLibrary::SaveRoute(const NewRoute& route,
                                        const LtMap& map) {
  if (Status valid = ValidateNewRoute(route); !valid) return valid.error();
  try {
    SQLite::Database& c = database_.connection();
    SQLite::Transaction t(c, SQLite::TransactionBehavior::IMMEDIATE);
    Result<int64_t> route_id = InsertRoute(c, route, map, now_unix_ms_());
    if (!route_id) return route_id.error();
    t.commit();
    return route_id;
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, "save route '" + route.name + "'");
  }
}

Result<LtMap> RouteLibrary::LoadRoute(int64_t route_id) {
  try {
    SQLite::Database& c = database_.connection();
    // One read transaction: the pointer and the version are one snapshot.
    SQLite::Transaction t(c, SQLite::TransactionBehavior::DEFERRED);
    Result<int64_t> version_id = FindVersion(c, route_id, std::nullopt);
    if (!version_id) return version_id.error();
    return ReadVersion(c, *version_id, VersionLabel(route_id, std::nullopt));
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, "load " + VersionLabel(route_id, std::nullopt));
  }
}

Result<LtMap> RouteLibrary::LoadVersion(int64_t route_id, int version) {
  try {
    SQLite::Database& c = database_.connection();
    SQLite::Transaction t(c, SQLite::TransactionBehavior::DEFERRED);
    Result<int64_t> version_id = FindVersion(c, route_id, version);
    if (!version_id) return version_id.error();
    return ReadVersion(c, *version_id, VersionLabel(route_id, version));
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, "load " + VersionLabel(route_id, version));
  }
}

Result<RouteInfo> RouteLibrary::GetRoute(int64_t route_id) {
  try {
    SQLite::Statement q(database_.connection(),
                        std::string(kRouteSelect) + "WHERE r.id = ?");
    q.bind(1, route_id);
    if (!q.executeStep()) return engine::NotFound(RouteNotFound(route_id));
    return ReadRouteRow(q);
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, "read route " + std::to_string(route_id));
  }
}

Result<std::vector<RouteInfo>> RouteLibrary::ListRoutes() {
  try {
    SQLite::Statement q(database_.connection(),
                        std::string(kRouteSelect) + "ORDER BY r.id");
    std::vector<RouteInfo> out;
    while (q.executeStep()) out.push_back(ReadRouteRow(q));
    return out;
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, "list routes");
  }
}

Result<PageOf<RouteInfo>> RouteLibrary::ListRoutePage(const PageQuery& page) {
  if (Status s = CheckPageLimit(page); !s) return s.error();
  try {
    // By the primary key: a range scan from the cursor, no sort.
    SQLite::Statement q(database_.connection(),
                        std::string(kRouteSelect) + "WHERE r.id > ? ORDER BY r.id LIMIT ?");
    BindPage(q, 1, page);
    std::vector<RouteInfo> out;
    while (q.executeStep()) out.push_back(ReadRouteRow(q));
    return EndPage(std::move(out), page);
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, "list routes");
  }
}

Status RouteLibrary::RenameRoute(int64_t route_id, const std::string& name) {
  if (name.empty()) {
    return engine::InvalidArgument("route name must not be empty", "/name");
  }
  try {
    SQLite::Statement q(database_.connection(),
                        "UPDATE routes SET name = ? WHERE id = ?");
    q.bind(1, name);
    q.bind(2, route_id);
    if (q.exec() == 0) return engine::NotFound(RouteNotFound(route_id));
    return engine::OkStatus();
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, "rename route " + std::to_string(route_id));
  }
}

Status RouteLibrary::DeleteRoute(int64_t route_id) {
  try {
    SQLite::Statement q(database_.connection(),
                        "DELETE FROM routes WHERE id = ?");
    q.bind(1, route_id);
    if (q.exec() == 0) return engine::NotFound(RouteNotFound(route_id));
    return engine::OkStatus();
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, "delete route " + std::to_string(route_id));
  }
}

Result<int> RouteLibrary::PruneAsNewVersion(
    int64_t route_id, const std::string& origin,
    const std::function<Status(LtMap&)>& prune) {
  try {
    SQLite::Database& c = database_.connection();
    // The write lock first: no other writer can slip a version in between
    // the load and the save.
    SQLite::Transaction t(c, SQLite::TransactionBehavior::IMMEDIATE);
    Result<int64_t> version_id = FindVersion(c, route_id, std::nullopt);
    if (!version_id) return version_id.error();
    Result<LtMap> map =
        ReadVersion(c, *version_id, VersionLabel(route_id, std::nullopt));
    if (!map) return map.error();
    if (Status pruned = prune(*map); !pruned) return pruned.error();
    const int number =
        c.execAndGet("SELECT max(number) FROM route_versions WHERE route_id = " +
                     std::to_string(route_id))
            .getInt() +
        1;
    InsertVersion(c, route_id, number, now_unix_ms_(), origin, *map);
    SQLite::Statement u(c, "UPDATE routes SET current_version = ? WHERE id = ?");
    u.bind(1, number);
    u.bind(2, route_id);
    u.exec();
    t.commit();
    return number;
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, origin + " of route " + std::to_string(route_id));
  }
}

Result<int> RouteLibrary::PruneLevels(int64_t route_id, int levels) {
  return PruneAsNewVersion(
      route_id, "prune levels=" + std::to_string(levels),
      [levels](LtMap& map) { return map.PruneLevels(levels); });
}

Result<int> RouteLibrary::PruneToBudget(int64_t route_id,
                                        int64_t budget_bytes) {
  return PruneAsNewVersion(
      route_id, "prune budget_bytes=" + std::to_string(budget_bytes),
      [budget_bytes](LtMap& map) { return map.PruneToBudget(budget_bytes); });
}

Result<int> RouteLibrary::PruneByValue(int64_t route_id, int64_t budget_bytes) {
  return PruneAsNewVersion(
      route_id, "prune value budget_bytes=" + std::to_string(budget_bytes),
      [budget_bytes](LtMap& map) -> engine::Status {
        Result<int> cuts = engine::PruneByValueMerging(map, budget_bytes);
        if (!cuts) return cuts.error();
        return engine::OkStatus();
      });
}

Result<std::vector<RouteVersion>> RouteLibrary::ListVersions(
    int64_t route_id) {
  try {
    SQLite::Database& c = database_.connection();
    SQLite::Transaction t(c, SQLite::TransactionBehavior::DEFERRED);
    SQLite::Statement q(c, R"sql(
SELECT v.number, v.created_unix_ms, v.origin, v.number = r.current_version,
       v.viewframe_count, v.landmark_count, v.node_count, v.map_bytes, v.height
FROM route_versions v JOIN routes r ON r.id = v.route_id
WHERE v.route_id = ? ORDER BY v.number)sql");
    q.bind(1, route_id);
    std::vector<RouteVersion> out;
    while (q.executeStep()) {
      RouteVersion v;
      v.version = q.getColumn(0).getInt();
      v.created_unix_ms = q.getColumn(1).getInt64();
      v.origin = q.getColumn(2).getString();
      v.current = q.getColumn(3).getInt() != 0;
      v.statistics = ReadStatistics(q, 4);
      out.push_back(std::move(v));
    }
    if (out.empty()) return engine::NotFound(RouteNotFound(route_id));
    return out;
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, "list versions of route " + std::to_string(route_id));
  }
}

Status RouteLibrary::RestoreVersion(int64_t route_id, int version) {
  try {
    SQLite::Database& c = database_.connection();
    SQLite::Transaction t(c, SQLite::TransactionBehavior::IMMEDIATE);
    Result<int64_t> version_id = FindVersion(c, route_id, version);
    if (!version_id) return version_id.error();
    SQLite::Statement u(c, "UPDATE routes SET current_version = ? WHERE id = ?");
    u.bind(1, version);
    u.bind(2, route_id);
    u.exec();
    t.commit();
    return engine::OkStatus();
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, "restore " + VersionLabel(route_id, version));
  }
}

Status RouteLibrary::DeleteVersion(int64_t route_id, int version) {
  try {
    SQLite::Database& c = database_.connection();
    SQLite::Transaction t(c, SQLite::TransactionBehavior::IMMEDIATE);
    Result<int64_t> version_id = FindVersion(c, route_id, version);
    if (!version_id) return version_id.error();
    Result<int64_t> current = FindVersion(c, route_id, std::nullopt);
    if (current && *current == *version_id) {
      return engine::FailedPrecondition(
          VersionLabel(route_id, version) +
          " is the current version; restore another one before deleting it");
    }
    SQLite::Statement d(c, "DELETE FROM route_versions WHERE id = ?");
    d.bind(1, *version_id);
    d.exec();
    t.commit();
    return engine::OkStatus();
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, "delete " + VersionLabel(route_id, version));
  }
}

Result<int64_t> RouteLibrary::BeginTeach(const NewRoute& route,
                                         const LtMap::Options& parameters) {
  if (Status valid = ValidateNewRoute(route); !valid) return valid.error();
  if (Status valid = parameters.Validate(); !valid) return valid.error();
  try {
    SQLite::Database& c = database_.connection();
    SQLite::Transaction t(c, SQLite::TransactionBehavior::IMMEDIATE);
    if (Status ok = CheckWorkspaces(c, route); !ok) return ok.error();
    const int64_t now = now_unix_ms_();
    SQLite::Statement q(c, R"sql(
INSERT INTO teach_checkpoints (name, from_workspace_id, to_workspace_id,
  length_m, alive_fraction, alive_needs_alive_parent, rehome_tracked,
  min_homing_landmarks, budget_bytes, started_unix_ms, updated_unix_ms,
  viewframe_count, landmark_count, node_count, map_bytes, height, map)
VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, 0, 0, 0, 0, 0, NULL))sql");
    q.bind(1, route.name);
    if (route.from_workspace_id) q.bind(2, *route.from_workspace_id);
    if (route.to_workspace_id) q.bind(3, *route.to_workspace_id);
    if (route.length_m) q.bind(4, *route.length_m);
    q.bind(5, parameters.alive_fraction);
    q.bind(6, parameters.alive_needs_alive_parent ? 1 : 0);
    q.bind(7, parameters.rehome_tracked ? 1 : 0);
    q.bind(8, parameters.min_homing_landmarks);
    q.bind(9, static_cast<int64_t>(parameters.budget_bytes));
    q.bind(10, now);
    q.bind(11, now);
    q.exec();
    const int64_t id = c.getLastInsertRowid();
    t.commit();
    return id;
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, "begin teach of route '" + route.name + "'");
  }
}

Status RouteLibrary::CheckpointTeach(int64_t teach_id, const LtMap& partial) {
  try {
    SQLite::Database& c = database_.connection();
    SQLite::Transaction t(c, SQLite::TransactionBehavior::IMMEDIATE);
    Result<TeachCheckpoint> teach = FindTeach(c, teach_id);
    if (!teach) return teach.error();
    // One blob in the route-file format: one row update (the cheapest
    // write), and a checksum that LoadTeachCheckpoint verifies.
    const std::vector<uint8_t> blob = EncodeRouteFile(
        {teach->route.name, teach->route.length_m, teach->started_unix_ms,
         partial.Snapshot()});
    const engine::MemoryUsage usage = partial.Memory();
    SQLite::Statement q(c, R"sql(
UPDATE teach_checkpoints SET updated_unix_ms = ?, viewframe_count = ?,
  landmark_count = ?, node_count = ?, map_bytes = ?, height = ?, map = ?
WHERE id = ?)sql");
    q.bind(1, now_unix_ms_());
    q.bind(2, static_cast<int64_t>(usage.viewframe_count));
    q.bind(3, static_cast<int64_t>(usage.landmark_count));
    q.bind(4, static_cast<int64_t>(usage.node_count));
    q.bind(5, static_cast<int64_t>(usage.total_bytes()));
    q.bind(6, partial.height());
    q.bindNoCopy(7, blob.data(), static_cast<int>(blob.size()));
    q.bind(8, teach_id);
    q.exec();
    t.commit();
    return engine::OkStatus();
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, "checkpoint " + TeachLabel(teach_id));
  }
}

Result<std::vector<TeachCheckpoint>> RouteLibrary::ListInterruptedTeaches() {
  try {
    SQLite::Statement q(database_.connection(),
                        std::string(kTeachSelect) + "ORDER BY id");
    std::vector<TeachCheckpoint> out;
    while (q.executeStep()) out.push_back(ReadTeachRow(q));
    return out;
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, "list interrupted teaches");
  }
}

Result<TeachCheckpoint> RouteLibrary::GetTeach(int64_t teach_id) {
  try {
    return FindTeach(database_.connection(), teach_id);
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, "read " + TeachLabel(teach_id));
  }
}

Result<LtMap> RouteLibrary::LoadTeachCheckpoint(int64_t teach_id) {
  try {
    SQLite::Database& c = database_.connection();
    SQLite::Transaction t(c, SQLite::TransactionBehavior::DEFERRED);
    Result<TeachCheckpoint> teach = FindTeach(c, teach_id);
    if (!teach) return teach.error();
    return ReadTeachMap(c, *teach);
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, "load " + TeachLabel(teach_id));
  }
}

Result<int64_t> RouteLibrary::FinishTeach(int64_t teach_id, const LtMap& map) {
  try {
    SQLite::Database& c = database_.connection();
    SQLite::Transaction t(c, SQLite::TransactionBehavior::IMMEDIATE);
    Result<TeachCheckpoint> teach = FindTeach(c, teach_id);
    if (!teach) return teach.error();
    Result<int64_t> route_id =
        InsertRoute(c, teach->route, map, now_unix_ms_());
    if (!route_id) return route_id.error();
    SQLite::Statement d(c, "DELETE FROM teach_checkpoints WHERE id = ?");
    d.bind(1, teach_id);
    d.exec();
    t.commit();
    return route_id;
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, "finish " + TeachLabel(teach_id));
  }
}

Status RouteLibrary::DiscardTeach(int64_t teach_id) {
  try {
    SQLite::Statement q(database_.connection(),
                        "DELETE FROM teach_checkpoints WHERE id = ?");
    q.bind(1, teach_id);
    if (q.exec() == 0) {
      return engine::NotFound(TeachLabel(teach_id) + " not found");
    }
    return engine::OkStatus();
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, "discard " + TeachLabel(teach_id));
  }
}

Result<std::vector<uint8_t>> RouteLibrary::ExportRouteBytes(int64_t route_id) {
  Result<RouteInfo> info = GetRoute(route_id);
  if (!info) return info.error();
  Result<LtMap> map = LoadRoute(route_id);
  if (!map) return map.error();
  return EncodeRouteFile(
      {info->name, info->length_m, info->created_unix_ms, map->Snapshot()});
}

Status RouteLibrary::ExportRoute(int64_t route_id, const std::string& path) {
  Result<std::vector<uint8_t>> encoded = ExportRouteBytes(route_id);
  if (!encoded) return encoded.error();
  const std::vector<uint8_t>& bytes = *encoded;
  const std::string temp = path + ".partial";
  const int fd = ::open(temp.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd < 0) {
    return engine::FailedPrecondition("cannot write " + temp + ": " +
                                      std::strerror(errno));
  }
  std::size_t written = 0;
  while (written < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + written, bytes.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;
    written += static_cast<std::size_t>(n);
  }
  const int write_errno = errno;
  const bool synced = written == bytes.size() && ::fsync(fd) == 0;
  ::close(fd);
  if (!synced || std::rename(temp.c_str(), path.c_str()) != 0) {
    const std::string reason = std::strerror(synced ? errno : write_errno);
    ::unlink(temp.c_str());
    return engine::FailedPrecondition("cannot write " + path + ": " + reason);
  }
  return engine::OkStatus();
}

Result<int64_t> RouteLibrary::ImportRoute(
    const std::string& path, std::optional<int64_t> from_workspace_id,
    std::optional<int64_t> to_workspace_id) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return engine::InvalidArgument("cannot read route file " + path,
                                   "/path");
  }
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                   std::istreambuf_iterator<char>());
  Result<int64_t> id =
      ImportRouteBytes(bytes, from_workspace_id, to_workspace_id);
  if (!id && id.error().pointer == "/file") {
    return engine::InvalidArgument(path + ": " + id.error().message, "/path");
  }
  return id;
}

Result<int64_t> RouteLibrary::ImportRouteBytes(
    std::span<const uint8_t> bytes, std::optional<int64_t> from_workspace_id,
    std::optional<int64_t> to_workspace_id) {
  Result<RouteFile> file = DecodeRouteFile(bytes);
  if (!file) return engine::InvalidArgument(file.error().message, "/file");
  Result<LtMap> map = LtMap::FromSnapshot(file->map);
  if (!map) return engine::InvalidArgument(map.error().message, "/file");
  return SaveRoute({.name = file->name,
                    .from_workspace_id = from_workspace_id,
                    .to_workspace_id = to_workspace_id,
                    .length_m = file->length_m},
                   *map);
}

Result<int64_t> RouteLibrary::AddRunLog(const RunLog& run) {
  if (run.outcome.empty()) {
    return engine::InvalidArgument("outcome must not be empty", "/outcome");
  }
  if (Status s = engine::RequireAtLeast("trim_levels", run.trim_levels, 0); !s) {
    return s.error();
  }
  if (run.ended_unix_ms && *run.ended_unix_ms < run.started_unix_ms) {
    return engine::InvalidArgument(
        "ended_unix_ms " + std::to_string(*run.ended_unix_ms) +
            " must not be before started_unix_ms " +
            std::to_string(run.started_unix_ms),
        "/ended_unix_ms");
  }
  try {
    SQLite::Database& c = database_.connection();
    SQLite::Transaction t(c, SQLite::TransactionBehavior::IMMEDIATE);
    Result<int64_t> version_id = FindVersion(c, run.route_id, run.version);
    if (!version_id) return version_id.error();
    SQLite::Statement q(c, R"sql(
INSERT INTO run_logs (route_id, version_id, direction, trim_levels,
  started_unix_ms, ended_unix_ms, outcome, metrics_json, trace)
VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?))sql");
    q.bind(1, run.route_id);
    q.bind(2, *version_id);
    q.bind(3, run.reverse ? "reverse" : "forward");
    q.bind(4, run.trim_levels);
    q.bind(5, run.started_unix_ms);
    if (run.ended_unix_ms) q.bind(6, *run.ended_unix_ms);
    q.bind(7, run.outcome);
    q.bind(8, run.metrics_json.empty() ? std::string("{}") : run.metrics_json);
    if (!run.trace.empty()) {
      q.bindNoCopy(9, run.trace.data(), static_cast<int>(run.trace.size()));
    }
    q.exec();
    const int64_t id = c.getLastInsertRowid();
    t.commit();
    return id;
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, "log a run of route " + std::to_string(run.route_id));
  }
}


Result<std::vector<RunLog>> RouteLibrary::ListRunLogs(int64_t route_id) {
  try {
    SQLite::Database& c = database_.connection();
    SQLite::Transaction t(c, SQLite::TransactionBehavior::DEFERRED);
    if (!RouteExists(c, route_id)) {
      return engine::NotFound(RouteNotFound(route_id));
    }
    SQLite::Statement q(c, RunSelect(true) + "WHERE l.route_id = ? ORDER BY l.id");
    q.bind(1, route_id);
    std::vector<RunLog> out;
    while (q.executeStep()) out.push_back(ReadRunRow(q, route_id));
    return out;
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, "list runs of route " + std::to_string(route_id));
  }
}

Result<PageOf<RunLog>> RouteLibrary::ListRunLogPage(int64_t route_id, const PageQuery& page) {
  if (Status s = CheckPageLimit(page); !s) return s.error();
  try {
    SQLite::Database& c = database_.connection();
    SQLite::Transaction t(c, SQLite::TransactionBehavior::DEFERRED);
    if (!RouteExists(c, route_id)) {
      return engine::NotFound(RouteNotFound(route_id));
    }
    // run_logs_route is (route_id, id): a range scan, no sort.
    SQLite::Statement q(c, RunSelect(false) +
                               "WHERE l.route_id = ? AND l.id > ? ORDER BY l.id LIMIT ?");
    q.bind(1, route_id);
    BindPage(q, 2, page);
    std::vector<RunLog> out;
    while (q.executeStep()) out.push_back(ReadRunRow(q, route_id));
    return EndPage(std::move(out), page);
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, "list runs of route " + std::to_string(route_id));
  }
}

Result<RunLog> RouteLibrary::GetRunLog(int64_t route_id, int64_t run_id) {
  try {
    SQLite::Database& c = database_.connection();
    SQLite::Transaction t(c, SQLite::TransactionBehavior::DEFERRED);
    if (!RouteExists(c, route_id)) {
      return engine::NotFound(RouteNotFound(route_id));
    }
    SQLite::Statement q(c, RunSelect(true) + "WHERE l.route_id = ? AND l.id = ?");
    q.bind(1, route_id);
    q.bind(2, run_id);
    if (!q.executeStep()) {
      return engine::NotFound("route " + std::to_string(route_id) + " has no run " +
                              std::to_string(run_id));
    }
    return ReadRunRow(q, route_id);
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, "read run " + std::to_string(run_id));
  }
}

Result<int64_t> RouteLibrary::StartRunLog(const RunLog& run) {
  RunLog running = run;
  running.outcome = std::string(kRunningOutcome);
  running.ended_unix_ms = std::nullopt;
  return AddRunLog(running);
}

Status RouteLibrary::FinishRunLog(int64_t run_id, const RunLog& end) {
  if (end.outcome.empty() || end.outcome == kRunningOutcome) {
    return engine::InvalidArgument(
        "outcome must be a final one (not empty, not 'running'), got '" + end.outcome + "'",
        "/outcome");
  }
  try {
    SQLite::Database& c = database_.connection();
    SQLite::Transaction t(c, SQLite::TransactionBehavior::IMMEDIATE);
    SQLite::Statement find(c, "SELECT outcome, started_unix_ms FROM run_logs WHERE id = ?");
    find.bind(1, run_id);
    if (!find.executeStep()) {
      return engine::NotFound("run " + std::to_string(run_id) + " not found");
    }
    const std::string outcome = find.getColumn(0).getString();
    const int64_t started = find.getColumn(1).getInt64();
    if (outcome != kRunningOutcome) {
      return engine::FailedPrecondition("run " + std::to_string(run_id) +
                                        " already ended: " + outcome);
    }
    if (end.ended_unix_ms && *end.ended_unix_ms < started) {
      return engine::InvalidArgument(
          "ended_unix_ms " + std::to_string(*end.ended_unix_ms) +
              " must not be before started_unix_ms " + std::to_string(started),
          "/ended_unix_ms");
    }
    SQLite::Statement q(c, R"sql(
UPDATE run_logs SET ended_unix_ms = ?, outcome = ?, metrics_json = ?, trace = ?
WHERE id = ?)sql");
    if (end.ended_unix_ms) q.bind(1, *end.ended_unix_ms);
    q.bind(2, end.outcome);
    q.bind(3, end.metrics_json.empty() ? std::string("{}") : end.metrics_json);
    if (!end.trace.empty()) {
      q.bindNoCopy(4, end.trace.data(), static_cast<int>(end.trace.size()));
    }
    q.bind(5, run_id);
    q.exec();
    t.commit();
    return {};
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, "end run " + std::to_string(run_id));
  }
}

Result<int> RouteLibrary::AbortRunningRunLogs() {
  try {
    SQLite::Database& c = database_.connection();
    SQLite::Transaction t(c, SQLite::TransactionBehavior::IMMEDIATE);
    SQLite::Statement q(c, "UPDATE run_logs SET outcome = 'aborted' WHERE outcome = ?");
    q.bind(1, std::string(kRunningOutcome));
    const int changed = q.exec();
    t.commit();
    return changed;
  } catch (const SQLite::Exception& e) {
    return FromSqlite(e, "mark interrupted runs aborted");
  }
}

}  // namespace ltnav::db
