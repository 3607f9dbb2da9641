#include "db/route_library.h"

// RouteLibrary's workspaces, routes, versions and export/import; its teach
// checkpoints are in teach_checkpoints.cc, its run logs in run_logs.cc, the
// SQL they share in internal/library_sql.h. Every method runs its SQL
// through internal::GuardedCall (internal/guarded_call.h).

#include <SQLiteCpp/SQLiteCpp.h>
#include <fcntl.h>
#include <sqlite3.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>
#include <utility>

#include "db/internal/guarded_call.h"
#include "db/internal/library_sql.h"
#include "db/route_file.h"
#include "engine/ltmap/lt_map_value.h"

namespace ltnav::db {
namespace {

using engine::LtMap;
using engine::Result;
using engine::Status;
using internal::FindVersion;
using internal::GuardedCall;
using internal::OptionalInt;
using internal::ReadStatistics;
using internal::ReadVersion;
using internal::RouteNotFound;
using internal::Transaction;
using internal::VersionLabel;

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

}  // namespace

RouteLibrary::RouteLibrary(Database& database,
                           std::function<int64_t()> now_unix_ms)
    : database_(database), now_unix_ms_(std::move(now_unix_ms)) {}

// --- Workspaces
// ----------------------------------------------------------------

Result<int64_t> RouteLibrary::CreateWorkspace(const std::string& name) {
  if (name.empty()) {
    return engine::InvalidArgument("workspace name must not be empty", "/name");
  }
  return GuardedCall(
      database_, Transaction::kWrite, "create workspace '" + name + "'",
      [&](SQLite::Database& c) -> Result<int64_t> {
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
        return c.getLastInsertRowid();
      });
}

Result<std::vector<Workspace>> RouteLibrary::ListWorkspaces() {
  return GuardedCall(
      database_, Transaction::kNone, "list workspaces",
      [](SQLite::Database& c) -> Result<std::vector<Workspace>> {
        SQLite::Statement q(c,
                            "SELECT id, name, created_unix_ms FROM workspaces "
                            "ORDER BY id");
        std::vector<Workspace> out;
        while (q.executeStep()) {
          out.push_back({q.getColumn(0).getInt64(), q.getColumn(1).getString(),
                         q.getColumn(2).getInt64()});
        }
        return out;
      });
}

// --- Routes
// ----------------------------------------------------------------------

Result<int64_t> RouteLibrary::SaveRoute(const NewRoute& route,
                                        const LtMap& map) {
  if (Status valid = internal::ValidateNewRoute(route); !valid) {
    return valid.error();
  }
  return GuardedCall(
      database_, Transaction::kWrite, "save route '" + route.name + "'",
      [&](SQLite::Database& c) {
        return internal::InsertRoute(c, route, map, now_unix_ms_());
      });
}

Result<LtMap> RouteLibrary::LoadRoute(int64_t route_id) {
  const std::string label = VersionLabel(route_id, std::nullopt);
  // One read transaction: the pointer and the version are one snapshot.
  return GuardedCall(database_, Transaction::kRead, "load " + label,
                     [&](SQLite::Database& c) -> Result<LtMap> {
                       Result<int64_t> version_id =
                           FindVersion(c, route_id, std::nullopt);
                       if (!version_id) return version_id.error();
                       return ReadVersion(c, *version_id, label);
                     });
}

Result<LtMap> RouteLibrary::LoadVersion(int64_t route_id, int version) {
  const std::string label = VersionLabel(route_id, version);
  return GuardedCall(database_, Transaction::kRead, "load " + label,
                     [&](SQLite::Database& c) -> Result<LtMap> {
                       Result<int64_t> version_id =
                           FindVersion(c, route_id, version);
                       if (!version_id) return version_id.error();
                       return ReadVersion(c, *version_id, label);
                     });
}

Result<RouteInfo> RouteLibrary::GetRoute(int64_t route_id) {
  return GuardedCall(
      database_, Transaction::kNone, "read route " + std::to_string(route_id),
      [&](SQLite::Database& c) -> Result<RouteInfo> {
        SQLite::Statement q(c, std::string(kRouteSelect) + "WHERE r.id = ?");
        q.bind(1, route_id);
        if (!q.executeStep()) return engine::NotFound(RouteNotFound(route_id));
        return ReadRouteRow(q);
      });
}

Result<std::vector<RouteInfo>> RouteLibrary::ListRoutes() {
  return GuardedCall(database_, Transaction::kNone, "list routes",
                     [](SQLite::Database& c) -> Result<std::vector<RouteInfo>> {
                       SQLite::Statement q(
                           c, std::string(kRouteSelect) + "ORDER BY r.id");
                       std::vector<RouteInfo> out;
                       while (q.executeStep()) out.push_back(ReadRouteRow(q));
                       return out;
                     });
}

Result<PageOf<RouteInfo>> RouteLibrary::ListRoutePage(const PageQuery& page) {
  if (Status s = internal::CheckPageLimit(page); !s) return s.error();
  return GuardedCall(database_, Transaction::kNone, "list routes",
                     [&](SQLite::Database& c) -> Result<PageOf<RouteInfo>> {
                       // By the primary key: a range scan from the cursor, no
                       // sort.
                       SQLite::Statement q(
                           c, std::string(kRouteSelect) +
                                  "WHERE r.id > ? ORDER BY r.id LIMIT ?");
                       internal::BindPage(q, 1, page);
                       std::vector<RouteInfo> out;
                       while (q.executeStep()) out.push_back(ReadRouteRow(q));
                       return internal::EndPage(std::move(out), page);
                     });
}

Status RouteLibrary::RenameRoute(int64_t route_id, const std::string& name) {
  if (name.empty()) {
    return engine::InvalidArgument("route name must not be empty", "/name");
  }
  return GuardedCall(
      database_, Transaction::kNone, "rename route " + std::to_string(route_id),
      [&](SQLite::Database& c) -> Status {
        SQLite::Statement q(c, "UPDATE routes SET name = ? WHERE id = ?");
        q.bind(1, name);
        q.bind(2, route_id);
        if (q.exec() == 0) return engine::NotFound(RouteNotFound(route_id));
        return engine::OkStatus();
      });
}

Status RouteLibrary::DeleteRoute(int64_t route_id) {
  return GuardedCall(
      database_, Transaction::kNone, "delete route " + std::to_string(route_id),
      [&](SQLite::Database& c) -> Status {
        SQLite::Statement q(c, "DELETE FROM routes WHERE id = ?");
        q.bind(1, route_id);
        if (q.exec() == 0) return engine::NotFound(RouteNotFound(route_id));
        return engine::OkStatus();
      });
}

// --- Versions
// --------------------------------------------------------------------

Result<int> RouteLibrary::PruneAsNewVersion(
    int64_t route_id, const std::string& origin,
    const std::function<Status(LtMap&)>& prune) {
  // The write lock first: no other writer can slip a version in between the
  // load and the save.
  return GuardedCall(
      database_, Transaction::kWrite,
      origin + " of route " + std::to_string(route_id),
      [&](SQLite::Database& c) -> Result<int> {
        Result<int64_t> version_id = FindVersion(c, route_id, std::nullopt);
        if (!version_id) return version_id.error();
        Result<LtMap> map =
            ReadVersion(c, *version_id, VersionLabel(route_id, std::nullopt));
        if (!map) return map.error();
        if (Status pruned = prune(*map); !pruned) return pruned.error();
        const int number =
            c.execAndGet(
                 "SELECT max(number) FROM route_versions WHERE route_id = " +
                 std::to_string(route_id))
                .getInt() +
            1;
        internal::InsertVersion(c, route_id, number, now_unix_ms_(), origin,
                                *map);
        SQLite::Statement u(
            c, "UPDATE routes SET current_version = ? WHERE id = ?");
        u.bind(1, number);
        u.bind(2, route_id);
        u.exec();
        return number;
      });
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

Result<std::vector<RouteVersion>> RouteLibrary::ListVersions(int64_t route_id) {
  return GuardedCall(
      database_, Transaction::kRead,
      "list versions of route " + std::to_string(route_id),
      [&](SQLite::Database& c) -> Result<std::vector<RouteVersion>> {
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
      });
}

Status RouteLibrary::RestoreVersion(int64_t route_id, int version) {
  return GuardedCall(
      database_, Transaction::kWrite,
      "restore " + VersionLabel(route_id, version),
      [&](SQLite::Database& c) -> Status {
        Result<int64_t> version_id = FindVersion(c, route_id, version);
        if (!version_id) return version_id.error();
        SQLite::Statement u(
            c, "UPDATE routes SET current_version = ? WHERE id = ?");
        u.bind(1, version);
        u.bind(2, route_id);
        u.exec();
        return engine::OkStatus();
      });
}

Status RouteLibrary::DeleteVersion(int64_t route_id, int version) {
  return GuardedCall(
      database_, Transaction::kWrite,
      "delete " + VersionLabel(route_id, version),
      [&](SQLite::Database& c) -> Status {
        Result<int64_t> version_id = FindVersion(c, route_id, version);
        if (!version_id) return version_id.error();
        Result<int64_t> current = FindVersion(c, route_id, std::nullopt);
        if (current && *current == *version_id) {
          return engine::FailedPrecondition(
              VersionLabel(route_id, version) +
              " is the current version; restore another one before deleting "
              "it");
        }
        SQLite::Statement d(c, "DELETE FROM route_versions WHERE id = ?");
        d.bind(1, *version_id);
        d.exec();
        return engine::OkStatus();
      });
}

// --- Export / import
// -----------------------------------------------------------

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
    const ssize_t n =
        ::write(fd, bytes.data() + written, bytes.size() - written);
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
    return engine::InvalidArgument("cannot read route file " + path, "/path");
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

}  // namespace ltnav::db
