#include "db/internal/library_sql.h"

#include <cmath>
#include <limits>

#include "db/internal/map_codec.h"
#include "engine/common/validate.h"

namespace ltnav::db::internal {

using engine::LtMap;
using engine::LtMapSnapshot;
using engine::Result;
using engine::Status;

std::string RouteNotFound(int64_t route_id) {
  return "route " + std::to_string(route_id) + " not found";
}

std::string VersionLabel(int64_t route_id, std::optional<int> version) {
  return "route " + std::to_string(route_id) +
         (version ? " version " + std::to_string(*version) : std::string());
}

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

namespace {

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

}  // namespace

bool RouteExists(SQLite::Database& c, int64_t route_id) {
  SQLite::Statement q(c, "SELECT 1 FROM routes WHERE id = ?");
  q.bind(1, route_id);
  return q.executeStep();
}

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
  if (!RouteExists(c, route_id))
    return engine::NotFound(RouteNotFound(route_id));
  return engine::NotFound("route " + std::to_string(route_id) +
                          " has no version " +
                          std::to_string(number.value_or(0)));
}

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
      return engine::FailedPrecondition(
          label + " is damaged: its landmarks are missing");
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
      return engine::FailedPrecondition(
          label + " is damaged: " + unpacked.error().message);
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
    return engine::FailedPrecondition(label +
                                      " is damaged: " + map.error().message);
  }
  return map;
}

Status ValidateNewRoute(const NewRoute& route) {
  if (route.name.empty()) {
    return engine::InvalidArgument("route name must not be empty", "/name");
  }
  if (!route.length_m.has_value()) return engine::OkStatus();
  return engine::RequireNonNegative("length_m", *route.length_m);
}

Status CheckWorkspaces(SQLite::Database& c, const NewRoute& route) {
  const std::pair<const char*, std::optional<int64_t>> ends[] = {
      {"from_workspace_id", route.from_workspace_id},
      {"to_workspace_id", route.to_workspace_id}};
  for (const auto& [field, id] : ends) {
    if (!id.has_value()) continue;
    SQLite::Statement q(c, "SELECT 1 FROM workspaces WHERE id = ?");
    q.bind(1, *id);
    if (!q.executeStep()) {
      return engine::InvalidArgument(std::string(field) + " " +
                                         std::to_string(*id) +
                                         " names no workspace",
                                     std::string("/") + field);
    }
  }
  return engine::OkStatus();
}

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

Status CheckPageLimit(const PageQuery& page) {
  if (page.limit < 1) {
    return engine::InvalidArgument(
        "limit must be >= 1, got " + std::to_string(page.limit), "/limit");
  }
  return engine::OkStatus();
}

void BindPage(SQLite::Statement& q, int first, const PageQuery& page) {
  q.bind(first, page.after_id.value_or(std::numeric_limits<int64_t>::min()));
  q.bind(first + 1, page.limit < std::numeric_limits<int64_t>::max()
                        ? page.limit + 1
                        : page.limit);
}

}  // namespace ltnav::db::internal
