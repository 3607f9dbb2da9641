// RouteLibrary's run logs (route_library.h, "Run logs"): one row per
// repeat, started "running" so a crash mid-repeat leaves a trace, read by
// pages without the traces.

#include <SQLiteCpp/SQLiteCpp.h>

#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "db/internal/guarded_call.h"
#include "db/internal/library_sql.h"
#include "db/route_library.h"
#include "engine/common/validate.h"

namespace ltnav::db {
namespace {

using engine::Result;
using engine::Status;
using internal::GuardedCall;
using internal::OptionalInt;
using internal::RouteExists;
using internal::RouteNotFound;
using internal::Transaction;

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

}  // namespace

Result<int64_t> RouteLibrary::AddRunLog(const RunLog& run) {
  if (run.outcome.empty()) {
    return engine::InvalidArgument("outcome must not be empty", "/outcome");
  }
  if (Status s = engine::RequireAtLeast("trim_levels", run.trim_levels, 0);
      !s) {
    return s.error();
  }
  if (run.ended_unix_ms && *run.ended_unix_ms < run.started_unix_ms) {
    return engine::InvalidArgument("ended_unix_ms " +
                                       std::to_string(*run.ended_unix_ms) +
                                       " must not be before started_unix_ms " +
                                       std::to_string(run.started_unix_ms),
                                   "/ended_unix_ms");
  }
  return GuardedCall(
      database_, Transaction::kWrite,
      "log a run of route " + std::to_string(run.route_id),
      [&](SQLite::Database& c) -> Result<int64_t> {
        Result<int64_t> version_id =
            internal::FindVersion(c, run.route_id, run.version);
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
        q.bind(8,
               run.metrics_json.empty() ? std::string("{}") : run.metrics_json);
        if (!run.trace.empty()) {
          q.bindNoCopy(9, run.trace.data(), static_cast<int>(run.trace.size()));
        }
        q.exec();
        return c.getLastInsertRowid();
      });
}

Result<std::vector<RunLog>> RouteLibrary::ListRunLogs(int64_t route_id) {
  return GuardedCall(
      database_, Transaction::kRead,
      "list runs of route " + std::to_string(route_id),
      [&](SQLite::Database& c) -> Result<std::vector<RunLog>> {
        if (!RouteExists(c, route_id)) {
          return engine::NotFound(RouteNotFound(route_id));
        }
        SQLite::Statement q(
            c, RunSelect(true) + "WHERE l.route_id = ? ORDER BY l.id");
        q.bind(1, route_id);
        std::vector<RunLog> out;
        while (q.executeStep()) out.push_back(ReadRunRow(q, route_id));
        return out;
      });
}

Result<PageOf<RunLog>> RouteLibrary::ListRunLogPage(int64_t route_id,
                                                    const PageQuery& page) {
  if (Status s = internal::CheckPageLimit(page); !s) return s.error();
  return GuardedCall(
      database_, Transaction::kRead,
      "list runs of route " + std::to_string(route_id),
      [&](SQLite::Database& c) -> Result<PageOf<RunLog>> {
        if (!RouteExists(c, route_id)) {
          return engine::NotFound(RouteNotFound(route_id));
        }
        // run_logs_route is (route_id, id): a range scan, no sort.
        SQLite::Statement q(
            c, RunSelect(false) +
                   "WHERE l.route_id = ? AND l.id > ? ORDER BY l.id LIMIT ?");
        q.bind(1, route_id);
        internal::BindPage(q, 2, page);
        std::vector<RunLog> out;
        while (q.executeStep()) out.push_back(ReadRunRow(q, route_id));
        return internal::EndPage(std::move(out), page);
      });
}

Result<RunLog> RouteLibrary::GetRunLog(int64_t route_id, int64_t run_id) {
  return GuardedCall(
      database_, Transaction::kRead, "read run " + std::to_string(run_id),
      [&](SQLite::Database& c) -> Result<RunLog> {
        if (!RouteExists(c, route_id)) {
          return engine::NotFound(RouteNotFound(route_id));
        }
        SQLite::Statement q(
            c, RunSelect(true) + "WHERE l.route_id = ? AND l.id = ?");
        q.bind(1, route_id);
        q.bind(2, run_id);
        if (!q.executeStep()) {
          return engine::NotFound("route " + std::to_string(route_id) +
                                  " has no run " + std::to_string(run_id));
        }
        return ReadRunRow(q, route_id);
      });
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
        "outcome must be a final one (not empty, not 'running'), got '" +
            end.outcome + "'",
        "/outcome");
  }
  return GuardedCall(
      database_, Transaction::kWrite, "end run " + std::to_string(run_id),
      [&](SQLite::Database& c) -> Status {
        SQLite::Statement find(
            c, "SELECT outcome, started_unix_ms FROM run_logs WHERE id = ?");
        find.bind(1, run_id);
        if (!find.executeStep()) {
          return engine::NotFound("run " + std::to_string(run_id) +
                                  " not found");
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
                  " must not be before started_unix_ms " +
                  std::to_string(started),
              "/ended_unix_ms");
        }
        SQLite::Statement q(c, R"sql(
UPDATE run_logs SET ended_unix_ms = ?, outcome = ?, metrics_json = ?, trace = ?
WHERE id = ?)sql");
        if (end.ended_unix_ms) q.bind(1, *end.ended_unix_ms);
        q.bind(2, end.outcome);
        q.bind(3,
               end.metrics_json.empty() ? std::string("{}") : end.metrics_json);
        if (!end.trace.empty()) {
          q.bindNoCopy(4, end.trace.data(), static_cast<int>(end.trace.size()));
        }
        q.bind(5, run_id);
        q.exec();
        return engine::OkStatus();
      });
}

Result<int> RouteLibrary::AbortRunningRunLogs() {
  return GuardedCall(
      database_, Transaction::kWrite, "mark interrupted runs aborted",
      [](SQLite::Database& c) -> Result<int> {
        SQLite::Statement q(
            c, "UPDATE run_logs SET outcome = 'aborted' WHERE outcome = ?");
        q.bind(1, std::string(kRunningOutcome));
        return q.exec();
      });
}

}  // namespace ltnav::db
