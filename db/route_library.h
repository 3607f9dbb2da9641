#pragma once

// The route library (db/README.md): taught LT-maps stored in the
// SQLite file of db/database.h, between workspaces, with versions. Every
// write is one `BEGIN IMMEDIATE` transaction, so a crash or power cut leaves
// either the whole change or none of it (WAL, synchronous=FULL).
//
// Errors: kNotFound names the missing id; kInvalidArgument names the field;
// kUnavailable when another connection holds the write lock past the busy
// timeout (retry may help); kFailedPrecondition when the disk is full or
// read-only, or stored data is damaged. On any error nothing was changed.

#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "db/database.h"
#include "engine/common/result.h"
#include "engine/ltmap/lt_map.h"

namespace ltnav::db {

struct Workspace {
  int64_t id = 0;
  std::string name;
  int64_t created_unix_ms = 0;
};

// Figures of one stored map version, read without touching landmarks.
struct MapStatistics {
  int64_t viewframe_count = 0;
  int64_t landmark_count = 0;
  int64_t node_count = 0;
  int64_t map_bytes = 0;  // LtMap::Memory().total_bytes()
  int height = 0;
};

struct RouteVersion {
  int version = 0;  // 1 for the map as saved; pruning adds the next
  int64_t created_unix_ms = 0;
  std::string origin;  // "saved", "prune levels=2", "prune budget_bytes=..."
  bool current = false;
  MapStatistics statistics;
};

struct RouteInfo {
  int64_t id = 0;
  std::string name;
  std::optional<int64_t> from_workspace_id;
  std::optional<int64_t> to_workspace_id;
  int64_t created_unix_ms = 0;
  std::optional<double> length_m;  // path length when it was known
  int current_version = 0;
  bool complete = false;  // the teach was finished (LtMap::complete())
  engine::LtMap::Options parameters;
  MapStatistics statistics;  // of the current version
};

// The outcome of a run log while its repeat is under way.
inline constexpr char kRunningOutcome[] = "running";

// One repeat of a route.
struct RunLog {
  int64_t id = 0;  // set by AddRunLog
  int64_t route_id = 0;
  int version = 0;  // the version driven; 0 once that version is deleted
  bool reverse = false;
  int trim_levels = 0;
  int64_t started_unix_ms = 0;
  std::optional<int64_t> ended_unix_ms = std::nullopt;
  // "running" from StartRunLog until FinishRunLog; then e.g. "reached",
  // "lost", "blocked", "aborted", "refused". Non-empty.
  std::string outcome = {};
  std::string metrics_json = {};    // the caller's JSON text, stored as is
  std::vector<uint8_t> trace = {};  // decimated telemetry, caller's encoding
  // The stored trace's size: set by every read, also by ListRunLogPage,
  // which leaves `trace` itself empty.
  int64_t trace_bytes = 0;
};

// One page of a list ordered by id: at most `limit` items with ids above
// `after_id` (all when unset). The read asks SQLite for limit + 1 rows by
// primary key, so a page costs its own size, never the list's.
struct PageQuery {
  std::optional<int64_t> after_id = std::nullopt;
  int64_t limit = 100;  // >= 1
};
template <typename T>
struct PageOf {
  std::vector<T> items;
  // The last id of this page when more items follow (the next page's
  // after_id); unset on the last page.
  std::optional<int64_t> next_after_id;
};

// What the caller says about a route it saves.
struct NewRoute {
  std::string name;  // non-empty
  std::optional<int64_t> from_workspace_id = std::nullopt;
  std::optional<int64_t> to_workspace_id = std::nullopt;
  // When unset and every viewframe has a position, the length of the
  // polyline through them.
  std::optional<double> length_m = std::nullopt;
};

// A teach the library holds a checkpoint of (BeginTeach until FinishTeach or
// DiscardTeach). After a crash these are the interrupted teaches.
struct TeachCheckpoint {
  int64_t id = 0;
  NewRoute route;
  engine::LtMap::Options parameters;
  int64_t started_unix_ms = 0;
  int64_t updated_unix_ms = 0;  // of the last checkpoint (BeginTeach's time
                                // before the first)
  MapStatistics statistics;     // of the last checkpoint; zero before it
};

// Reads and writes routes through a Database it does not own (which must
// outlive it). Thread-compatible, like the connection: one thread at a time
// (the server serialises every use under LibraryService's mutex). Other
// processes or connections may read and write the same file.
class RouteLibrary {
 public:
  // `now_unix_ms` stamps created_unix_ms (db/ reads no clock; db/README.md).
  RouteLibrary(Database& database, std::function<int64_t()> now_unix_ms);
  RouteLibrary(const RouteLibrary&) = delete;
  RouteLibrary& operator=(const RouteLibrary&) = delete;

  // --- Workspaces ------------------------------------------------------------
  // kInvalidArgument on an empty or already used name.
  engine::Result<int64_t> CreateWorkspace(const std::string& name);
  engine::Result<std::vector<Workspace>> ListWorkspaces();

  // --- Routes ----------------------------------------------------------------
  // Stores `map` exactly as version 1 of a new route; returns its id.
  // kInvalidArgument on an empty name, an unknown workspace id or a
  // negative/NaN length.
  engine::Result<int64_t> SaveRoute(const NewRoute& route,
                                    const engine::LtMap& map);
  // The current version, exactly as saved (Snapshot() compares equal).
  engine::Result<engine::LtMap> LoadRoute(int64_t route_id);
  engine::Result<engine::LtMap> LoadVersion(int64_t route_id, int version);
  engine::Result<RouteInfo> GetRoute(int64_t route_id);
  // Every route by id, with its statistics; no landmark is read.
  engine::Result<std::vector<RouteInfo>> ListRoutes();
  // One page of ListRoutes. kInvalidArgument for a limit below 1.
  engine::Result<PageOf<RouteInfo>> ListRoutePage(const PageQuery& page);
  engine::Status RenameRoute(int64_t route_id, const std::string& name);
  // Deletes the route with all its versions and run logs.
  engine::Status DeleteRoute(int64_t route_id);

  // --- Versions --------------------------------------------------------------
  // Load the current version, prune it (LtMap::PruneLevels/PruneToBudget)
  // and store the result as the next version, made current, in one
  // transaction. The previous versions stay. Returns the new version number.
  // Pruning's own kInvalidArgument (levels, budget) comes back unchanged.
  engine::Result<int> PruneLevels(int64_t route_id, int levels);
  engine::Result<int> PruneToBudget(int64_t route_id, int64_t budget_bytes);
  // The same by value (engine::PruneByValueMerging, lt_map_value.h): least
  // valuable landmarks first, viewframes kept or merged where the
  // followability prediction says that follows better.
  engine::Result<int> PruneByValue(int64_t route_id, int64_t budget_bytes);
  engine::Result<std::vector<RouteVersion>> ListVersions(int64_t route_id);
  // Makes `version` the current one again (undoes a prune).
  engine::Status RestoreVersion(int64_t route_id, int version);
  // kFailedPrecondition for the current version: restore another first.
  engine::Status DeleteVersion(int64_t route_id, int version);

  // --- Run logs ------------------------------------------------------------
  // Stores one repeat; returns its id. kNotFound for an unknown route or
  // version; kInvalidArgument for an empty outcome, a negative trim or an
  // end before the start.
  engine::Result<int64_t> AddRunLog(const RunLog& run);
  // The route's runs, oldest first. kNotFound for an unknown route.
  engine::Result<std::vector<RunLog>> ListRunLogs(int64_t route_id);
  // One page of the route's runs, oldest first, without their traces (only
  // trace_bytes). kNotFound for an unknown route, kInvalidArgument for a
  // limit below 1.
  engine::Result<PageOf<RunLog>> ListRunLogPage(int64_t route_id,
                                                const PageQuery& page);
  // One run with its trace. kNotFound for an unknown route, or a run that
  // is not one of that route's.
  engine::Result<RunLog> GetRunLog(int64_t route_id, int64_t run_id);
  // A repeat that starts now: stored at once with outcome "running" and no
  // end (whatever `run` says of those), so a crash mid-repeat leaves a trace.
  // Returns its id; the checks of AddRunLog.
  engine::Result<int64_t> StartRunLog(const RunLog& run);
  // Ends a running run: its end, outcome (not "running"), metrics and trace
  // from `end` (its route, version, direction and start are kept).
  // kNotFound for an unknown run; kFailedPrecondition when it already ended.
  engine::Status FinishRunLog(int64_t run_id, const RunLog& end);
  // Every run still "running" becomes "aborted" with no end time: called
  // when the server opens the library, before any repeat can run, so these
  // are the runs a crash or kill cut short. Returns how many.
  engine::Result<int> AbortRunningRunLogs();

  // --- Teach checkpoints ------------------------------------------------
  // A teach writes its partial map after every viewframe, so a crash loses
  // at most the last one. Each call is one transaction.
  //
  // Registers a teach of `route` (validated as SaveRoute does, and
  // `parameters` by LtMap::Options::Validate) with no map yet.
  engine::Result<int64_t> BeginTeach(const NewRoute& route,
                                     const engine::LtMap::Options& parameters);
  // Replaces the teach's checkpoint with `partial` (complete or not) and
  // its statistics. kNotFound for an unknown teach. On failure the previous
  // checkpoint stays.
  engine::Status CheckpointTeach(int64_t teach_id,
                                 const engine::LtMap& partial);
  // Every teach not finished nor discarded, oldest first, without maps.
  engine::Result<std::vector<TeachCheckpoint>> ListInterruptedTeaches();
  engine::Result<TeachCheckpoint> GetTeach(int64_t teach_id);
  // The last checkpoint exactly (with its teach state, so teaching can go
  // on), or, before the first, an empty map with the teach's parameters.
  // kFailedPrecondition when the stored blob is damaged.
  engine::Result<engine::LtMap> LoadTeachCheckpoint(int64_t teach_id);
  // Saves `map` as version 1 of a new route with the teach's name and
  // workspaces and drops the checkpoint, in one transaction; returns the
  // route id. The caller finishes the map (LtMap::FinishTeach) if it wants
  // the route complete.
  engine::Result<int64_t> FinishTeach(int64_t teach_id,
                                      const engine::LtMap& map);
  // Drops the teach and its checkpoint. kNotFound for an unknown teach.
  engine::Status DiscardTeach(int64_t teach_id);

  // --- Export / import (db/route_file.h) ------------------------------------
  // Writes the current version, name and length of the route to `path` as
  // one file: written beside it, synced, then renamed over it, so a crash
  // leaves the old file or the new one. kFailedPrecondition when the file
  // cannot be written.
  engine::Status ExportRoute(int64_t route_id, const std::string& path);
  // Saves the route in a file written by ExportRoute as a new route (its
  // name and length; the workspaces given here) and returns its id. A file
  // that is missing, corrupt, truncated, foreign or of another format
  // version is refused with kInvalidArgument and nothing is stored.
  engine::Result<int64_t> ImportRoute(
      const std::string& path,
      std::optional<int64_t> from_workspace_id = std::nullopt,
      std::optional<int64_t> to_workspace_id = std::nullopt);
  // The same for the file's bytes (an upload). kInvalidArgument with the
  // decoder's reason, nothing stored, for anything ExportRoute did not write.
  engine::Result<int64_t> ImportRouteBytes(
      std::span<const uint8_t> bytes,
      std::optional<int64_t> from_workspace_id = std::nullopt,
      std::optional<int64_t> to_workspace_id = std::nullopt);
  // The export file of the route's current version, in memory.
  engine::Result<std::vector<uint8_t>> ExportRouteBytes(int64_t route_id);

 private:
  // Load the current version, apply `prune`, save as the next version.
  engine::Result<int> PruneAsNewVersion(
      int64_t route_id, const std::string& origin,
      const std::function<engine::Status(engine::LtMap&)>& prune);

  Database& database_;
  std::function<int64_t()> now_unix_ms_;
};

}  // namespace ltnav::db
