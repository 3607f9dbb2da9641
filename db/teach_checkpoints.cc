// RouteLibrary's teach checkpoints (route_library.h, "Teach checkpoints"):
// a teach's partial map rewritten after every viewframe as one blob in the
// route-file format, so a crash loses at most the last viewframe.

#include <SQLiteCpp/SQLiteCpp.h>

#include <string>
#include <vector>

#include "db/internal/guarded_call.h"
#include "db/internal/library_sql.h"
#include "db/route_file.h"
#include "db/route_library.h"

namespace ltnav::db {
namespace {

using engine::LtMap;
using engine::Result;
using engine::Status;
using internal::GuardedCall;
using internal::OptionalInt;
using internal::ReadStatistics;
using internal::Transaction;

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
      return engine::FailedPrecondition(
          TeachLabel(teach.id) + " is damaged: " + empty.error().message);
    }
    return empty;
  }
  Result<RouteFile> file =
      DecodeRouteFile({static_cast<const uint8_t*>(blob.getBlob()),
                       static_cast<std::size_t>(blob.getBytes())});
  if (!file) {
    return engine::FailedPrecondition(
        TeachLabel(teach.id) +
        " checkpoint is damaged: " + file.error().message);
  }
  Result<LtMap> map = LtMap::FromSnapshot(file->map);
  if (!map) {
    return engine::FailedPrecondition(
        TeachLabel(teach.id) +
        " checkpoint is damaged: " + map.error().message);
  }
  return map;
}

}  // namespace

Result<int64_t> RouteLibrary::BeginTeach(const NewRoute& route,
                                         const LtMap::Options& parameters) {
  if (Status valid = internal::ValidateNewRoute(route); !valid) {
    return valid.error();
  }
  if (Status valid = parameters.Validate(); !valid) return valid.error();
  return GuardedCall(database_, Transaction::kWrite,
                     "begin teach of route '" + route.name + "'",
                     [&](SQLite::Database& c) -> Result<int64_t> {
                       if (Status ok = internal::CheckWorkspaces(c, route);
                           !ok) {
                         return ok.error();
                       }
                       const int64_t now = now_unix_ms_();
                       SQLite::Statement q(c, R"sql(
INSERT INTO teach_checkpoints (name, from_workspace_id, to_workspace_id,
  length_m, alive_fraction, alive_needs_alive_parent, rehome_tracked,
  min_homing_landmarks, budget_bytes, started_unix_ms, updated_unix_ms,
  viewframe_count, landmark_count, node_count, map_bytes, height, map)
VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, 0, 0, 0, 0, 0, NULL))sql");
                       q.bind(1, route.name);
                       if (route.from_workspace_id)
                         q.bind(2, *route.from_workspace_id);
                       if (route.to_workspace_id)
                         q.bind(3, *route.to_workspace_id);
                       if (route.length_m) q.bind(4, *route.length_m);
                       q.bind(5, parameters.alive_fraction);
                       q.bind(6, parameters.alive_needs_alive_parent ? 1 : 0);
                       q.bind(7, parameters.rehome_tracked ? 1 : 0);
                       q.bind(8, parameters.min_homing_landmarks);
                       q.bind(9, static_cast<int64_t>(parameters.budget_bytes));
                       q.bind(10, now);
                       q.bind(11, now);
                       q.exec();
                       return c.getLastInsertRowid();
                     });
}

Status RouteLibrary::CheckpointTeach(int64_t teach_id, const LtMap& partial) {
  return GuardedCall(
      database_, Transaction::kWrite, "checkpoint " + TeachLabel(teach_id),
      [&](SQLite::Database& c) -> Status {
        Result<TeachCheckpoint> teach = FindTeach(c, teach_id);
        if (!teach) return teach.error();
        // One blob in the route-file format: one row update (the cheapest
        // write), and a checksum that LoadTeachCheckpoint verifies.
        const std::vector<uint8_t> blob =
            EncodeRouteFile({teach->route.name, teach->route.length_m,
                             teach->started_unix_ms, partial.Snapshot()});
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
        return engine::OkStatus();
      });
}

Result<std::vector<TeachCheckpoint>> RouteLibrary::ListInterruptedTeaches() {
  return GuardedCall(
      database_, Transaction::kNone, "list interrupted teaches",
      [](SQLite::Database& c) -> Result<std::vector<TeachCheckpoint>> {
        SQLite::Statement q(c, std::string(kTeachSelect) + "ORDER BY id");
        std::vector<TeachCheckpoint> out;
        while (q.executeStep()) out.push_back(ReadTeachRow(q));
        return out;
      });
}

Result<TeachCheckpoint> RouteLibrary::GetTeach(int64_t teach_id) {
  return GuardedCall(
      database_, Transaction::kNone, "read " + TeachLabel(teach_id),
      [&](SQLite::Database& c) { return FindTeach(c, teach_id); });
}

Result<LtMap> RouteLibrary::LoadTeachCheckpoint(int64_t teach_id) {
  return GuardedCall(database_, Transaction::kRead,
                     "load " + TeachLabel(teach_id),
                     [&](SQLite::Database& c) -> Result<LtMap> {
                       Result<TeachCheckpoint> teach = FindTeach(c, teach_id);
                       if (!teach) return teach.error();
                       return ReadTeachMap(c, *teach);
                     });
}

Result<int64_t> RouteLibrary::FinishTeach(int64_t teach_id, const LtMap& map) {
  return GuardedCall(
      database_, Transaction::kWrite, "finish " + TeachLabel(teach_id),
      [&](SQLite::Database& c) -> Result<int64_t> {
        Result<TeachCheckpoint> teach = FindTeach(c, teach_id);
        if (!teach) return teach.error();
        Result<int64_t> route_id =
            internal::InsertRoute(c, teach->route, map, now_unix_ms_());
        if (!route_id) return route_id.error();
        SQLite::Statement d(c, "DELETE FROM teach_checkpoints WHERE id = ?");
        d.bind(1, teach_id);
        d.exec();
        return route_id;
      });
}

Status RouteLibrary::DiscardTeach(int64_t teach_id) {
  return GuardedCall(
      database_, Transaction::kNone, "discard " + TeachLabel(teach_id),
      [&](SQLite::Database& c) -> Status {
        SQLite::Statement q(c, "DELETE FROM teach_checkpoints WHERE id = ?");
        q.bind(1, teach_id);
        if (q.exec() == 0) {
          return engine::NotFound(TeachLabel(teach_id) + " not found");
        }
        return engine::OkStatus();
      });
}

}  // namespace ltnav::db
