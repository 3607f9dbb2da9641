// Operations: what the robot loop's events do (the worker thread), one
// handler per LoopEvent payload. The registry and the API's requests are in
// operations.cc.

#include <algorithm>
#include <optional>
#include <string>
#include <utility>
#include <variant>

#include "server/log.h"
#include "server/runtime/operations.h"
#include "server/runtime/operations_internal.h"
#include "server/runtime/run_trace.h"

namespace ltnav::server::runtime {
namespace {

using engine::Result;
using engine::Status;

}  // namespace

void Operations::HandleEvent(const LoopEvent& event) {
  std::visit([&](const auto& payload) { On(event.operation_id, payload); },
             event.payload);
}

// --- Teach ------------------------------------------------------------------

void Operations::On(int64_t id, const loop_event::TeachCheckpoint& e) {
  int64_t teach_id = 0;
  {
    MutexLock lock(mu_);
    if (!active_ || active_->id != id) return;
    teach_id = active_->teach_id;
    Operation* op = Find(id);
    op->message =
        "teaching: " + std::to_string(e.viewframe_count) + " viewframes";
    op->updated_unix_ms = now_unix_ms_();
  }
  Status saved = library_.Run([&](db::RouteLibrary& lib) {
    return lib.CheckpointTeach(teach_id, *e.map);
  });
  if (!saved) {
    LTNAV_LOG(kWarn, "ops")
        << "checkpoint of teach " << teach_id << ": " << saved.error().message;
  }
}

void Operations::On(int64_t id, const loop_event::TeachFinished& e) {
  int64_t teach_id = 0;
  {
    MutexLock lock(mu_);
    if (!active_ || active_->id != id) return;
    teach_id = active_->teach_id;
  }
  // The route replaces the checkpoint in one transaction.
  Result<int64_t> saved = library_.Run(
      [&](db::RouteLibrary& lib) { return lib.FinishTeach(teach_id, *e.map); });
  MutexLock lock(mu_);
  Operation* op = Find(id);
  if (op == nullptr) return;
  if (!saved) {
    op->error = saved.error();
    op->message = "saving the route failed: " + saved.error().message;
    Finish(*op, OperationState::kFailed);
    return;
  }
  const engine::MemoryUsage memory = e.map->Memory();
  op->route_id = *saved;
  op->result = TeachResult{.route_id = *saved,
                           .viewframes = e.map->viewframe_count(),
                           .landmarks = memory.landmark_count,
                           .bytes = memory.total_bytes()};
  op->message = "saved route " + std::to_string(*saved);
  Finish(*op, OperationState::kSucceeded);
  LTNAV_LOG(kInfo, "ops") << "teach " << op->id << " saved route " << *saved
                          << " (" << e.map->viewframe_count() << " viewframes)";
}

void Operations::On(int64_t id, const loop_event::TeachFailed& e) {
  MutexLock lock(mu_);
  Operation* op = Find(id);
  if (op == nullptr || op->terminal()) return;
  // Stopped by the server: the checkpoint stays, an interrupted teach.
  if (active_ && active_->id == op->id && !e.server_stopped) {
    const int64_t teach_id = active_->teach_id;
    (void)library_.Run(
        [&](db::RouteLibrary& lib) { return lib.DiscardTeach(teach_id); });
  }
  op->error = engine::FailedPrecondition(e.reason);
  op->message = "teach failed: " + e.reason;
  Finish(*op, OperationState::kFailed);
}

void Operations::On(int64_t, const loop_event::TeachCancelled&) {
  // CancelTeach has already ended the operation.
}

// --- Repeat -----------------------------------------------------------------

void Operations::On(int64_t id, const loop_event::RepeatStarted&) {
  MutexLock lock(mu_);
  if (Operation* op = Find(id)) op->updated_unix_ms = now_unix_ms_();
}

void Operations::On(int64_t id, const loop_event::RepeatPaused& e) {
  MutexLock lock(mu_);
  if (!active_ || active_->id != id) return;
  Operation* op = Find(id);
  active_->paused = true;
  op->message = e.estop ? "paused by e-stop; release it, then resume"
                        : "paused by a fault (" + e.fault +
                              "); resume once it is cleared";
  Touch(*op, OperationState::kPaused);
}

void Operations::On(int64_t id, const loop_event::RepeatEnded& e) {
  int64_t route_id = 0;
  db::RunLog run;
  {
    MutexLock lock(mu_);
    if (!active_ || active_->id != id) return;
    Operation* op = Find(id);
    if (e.outcome == RepeatOutcome::kRefused) return EndRefusedRepeat(e, *op);
    route_id = active_->route_id;
    run.route_id = route_id;
    run.version = active_->version;
    run.reverse = active_->reverse;
    run.trim_levels = active_->trim_levels;
    run.started_unix_ms = active_->leg_started_unix_ms;
    run.id = active_->run_id;
  }
  const Result<int64_t> run_id = LogRun(e, std::move(run));
  if (!run_id) {
    LTNAV_LOG(kWarn, "ops")
        << "run log of route " << route_id << ": " << run_id.error().message;
  }
  bool next_leg = false;
  {
    MutexLock lock(mu_);
    if (!active_ || active_->id != id) return;
    next_leg = EndLeg(e, *Find(id), route_id, run_id);
  }
  if (next_leg) StartNextLeg(id);
}

void Operations::EndRefusedRepeat(const loop_event::RepeatEnded& e,
                                  Operation& op) {
  if (const int64_t refused_run = active_->run_id; refused_run != 0) {
    db::RunLog end;
    end.ended_unix_ms = std::max(active_->leg_started_unix_ms, now_unix_ms_());
    end.outcome = RepeatOutcomeName(RepeatOutcome::kRefused);
    (void)library_.Run([&](db::RouteLibrary& lib) {
      return lib.FinishRunLog(refused_run, end);
    });
  }
  op.error = engine::FailedPrecondition(e.reason);
  op.message = "the robot refused the repeat: " + e.reason;
  Finish(op, OperationState::kFailed);
}

Result<int64_t> Operations::LogRun(const loop_event::RepeatEnded& e,
                                   db::RunLog run) {
  run.ended_unix_ms = std::max(run.started_unix_ms, now_unix_ms_());
  run.outcome = RepeatOutcomeName(e.outcome);
  run.metrics_json = RepeatMetricsJson(e.metrics).dump();
  run.trace = e.trace;
  // The row written at the start is ended; without one (it could not be
  // written) the whole run is logged now.
  if (run.id != 0) {
    return library_.Run([&](db::RouteLibrary& lib) -> Result<int64_t> {
      if (Status s = lib.FinishRunLog(run.id, run); !s) return s.error();
      return run.id;
    });
  }
  return library_.Run(
      [&](db::RouteLibrary& lib) { return lib.AddRunLog(run); });
}

bool Operations::EndLeg(const loop_event::RepeatEnded& e, Operation& op,
                        int64_t route_id, const Result<int64_t>& run_id) {
  const std::string outcome(RepeatOutcomeName(e.outcome));
  RepeatResult leg_result{
      .outcome = e.outcome,
      .route_id = route_id,
      .run_id = run_id ? std::optional<int64_t>(*run_id) : std::nullopt,
      .viewframes_reached = e.viewframes_reached,
      .viewframe_count = e.viewframe_count,
      .metrics = e.metrics};
  const bool reached = e.outcome == RepeatOutcome::kReached;
  const OperationState end_state = reached ? OperationState::kSucceeded
                                   : active_->stop_requested
                                       ? OperationState::kCancelled
                                       : OperationState::kFailed;
  if (op.kind != OperationKind::kMission) {
    op.result = std::move(leg_result);
    op.message = "repeat " + outcome;
    if (end_state == OperationState::kFailed) {
      op.error = engine::FailedPrecondition(
          "the repeat ended " + outcome + " at " +
          std::to_string(e.viewframes_reached) + " of " +
          std::to_string(e.viewframe_count) + " viewframes");
    }
    Finish(op, end_state);
    return false;
  }
  OperationLeg& leg = op.legs[active_->legs_done];
  leg.state = end_state;
  if (!std::holds_alternative<MissionResult>(op.result))
    op.result = MissionResult{};
  std::get<MissionResult>(op.result).legs.push_back(std::move(leg_result));
  PublishEvent("mission_progress", {{"operation_id", op.id},
                                    {"leg", active_->legs_done},
                                    {"legs", op.legs.size()},
                                    {"route_id", route_id},
                                    {"state", OperationStateName(end_state)}});
  if (reached && active_->legs_done + 1 < static_cast<int>(op.legs.size())) {
    ++active_->legs_done;
    op.message = "leg " + std::to_string(active_->legs_done - 1) + " reached";
    return true;
  }
  if (reached) ++active_->legs_done;
  op.message =
      reached ? "reached the goal of the last leg"
              : "leg " + std::to_string(active_->legs_done) + " " + outcome;
  if (end_state == OperationState::kFailed) {
    op.error = engine::FailedPrecondition(
        "leg " + std::to_string(active_->legs_done) + " ended " + outcome);
  }
  Finish(op, end_state);
  return false;
}

}  // namespace ltnav::server::runtime
