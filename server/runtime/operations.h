#pragma once

// Long work of the API: teach, repeat and missions as operations
// that the API answers 202 for and clients poll or cancel. One operation is
// active at a time (the robot does one thing); the registry keeps a bounded
// history of finished ones.
//
// Threads: the API calls Start*/Stop*/Get/List from io threads; the robot
// loop reports through OnLoopEvent (queues and returns); one worker thread
// does every library job (load and trim the map to repeat, save a taught
// route, write run logs, plan the next mission leg), so neither the loop nor
// the API waits on SQLite beyond a short status read. Invalid transitions
// (repeat while teaching, teach while repeating, resume while e-stopped...)
// are kFailedPrecondition (409). Thread-safe.

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "db/route_graph.h"
#include "engine/common/result.h"
#include "engine/common/thread_annotations.h"
#include "server/runtime/library_service.h"
#include "server/runtime/navigation.h"
#include "server/runtime/operation.h"
#include "server/runtime/robot_loop.h"
#include "server/runtime/telemetry_hub.h"

namespace ltnav::server::runtime {

struct TeachParams {
  std::string name;
  std::optional<int64_t> from_workspace_id;
  std::optional<int64_t> to_workspace_id;
  std::optional<int64_t> budget_bytes;
  std::optional<double> delta_t_threshold;
};

struct RepeatParams {
  int64_t route_id = 0;
  bool reverse = false;
  int trim_levels = 0;
};

class Operations {
 public:
  struct Options {
    size_t history = 100;  // finished operations kept
    uint64_t seed = 1;
    // How long stop/cancel wait for the loop and the worker to finish.
    std::chrono::milliseconds finish_timeout{10000};
  };

  // `loop`, `library` and `hub` must outlive this; call loop.SetEventSink
  // with OnLoopEvent before the loop starts (AttachTo does).
  Operations(RobotLoop& loop, LibraryService& library, TelemetryHub& hub,
             std::function<int64_t()> now_unix_ms, const Options& options);
  ~Operations();  // Shutdown()
  Operations(const Operations&) = delete;
  Operations& operator=(const Operations&) = delete;

  // Sets this as `loop`'s event sink (before loop.Start()).
  void AttachTo(RobotLoop& loop);
  // After the loop stopped: finishes the queued work (run logs) and joins.
  void Shutdown();
  void OnLoopEvent(LoopEvent event);

  // kFailedPrecondition when something else runs or the e-stop is latched;
  // kInvalidArgument naming the field for bad parameters; kUnavailable when
  // the loop's queue is full.
  engine::Result<Operation> StartTeach(const TeachParams& params);
  // Finish and save (waits for the save); the teach operation afterwards.
  engine::Result<Operation> StopTeach();
  engine::Result<Operation> CancelTeach();
  // Interrupted teaches: checkpoints of a teach the server did not finish
  // (it stopped or crashed). The running teach's own checkpoint is not one.
  engine::Result<std::vector<db::TeachCheckpoint>> ListInterrupted() const;
  // Saves the checkpoint as a complete route; returns its id.
  engine::Result<int64_t> FinishInterrupted(int64_t teach_id);
  engine::Status DiscardInterrupted(int64_t teach_id);
  // Continues an interrupted teach (Teacher::Resume): a teach operation.
  engine::Result<Operation> ResumeTeach(int64_t teach_id);

  // kNotFound for an unknown route; kInvalidArgument for trim_levels beyond
  // the map's height.
  engine::Result<Operation> StartRepeat(const RepeatParams& params);
  engine::Result<Operation> PauseRepeat();
  engine::Result<Operation> ResumeRepeat();
  engine::Result<Operation> StopRepeat();  // waits for the run log

  // Plans with db/route_graph (kNotFound when no chain connects them).
  // With budget_pct (in (0, 100]; kInvalidArgument otherwise), each leg
  // repeats its route pruned in memory by value (engine
  // PruneByValueMerging) to that percent of its bytes (Memory()); a leg
  // whose route cannot be pruned that far fails the mission.
  engine::Result<Operation> StartMission(
      int64_t from_workspace_id, int64_t to_workspace_id, db::RouteCost cost,
      std::optional<double> budget_pct = std::nullopt);

  engine::Result<Operation> Get(int64_t id) const;
  std::vector<Operation> List() const;  // newest first
  // Cancels a running or paused operation; terminal ones answer 409.
  engine::Result<Operation> Cancel(int64_t id);
  std::optional<int64_t> active_id() const;

 private:
  struct Active;  // the running operation's working state

  Operation& NewOperation(OperationKind kind) LTNAV_REQUIRES(mu_);
  Operation* Find(int64_t id) LTNAV_REQUIRES(mu_);
  const Operation* Find(int64_t id) const LTNAV_REQUIRES(mu_);
  // A copy with live progress.
  Operation Snapshot(const Operation& op) const LTNAV_REQUIRES(mu_);
  void Touch(Operation& op, OperationState state) LTNAV_REQUIRES(mu_);
  // Touch, and ends the active operation when it is `op`.
  void Finish(Operation& op, OperationState state) LTNAV_REQUIRES(mu_);
  void PublishOperation(const Operation& op);
  // An "events" message on the operations' (Unix) clock.
  void PublishEvent(const char* event, nlohmann::json details);
  engine::Result<Operation> WaitTerminal(int64_t id);
  engine::Status BusyStatus(const char* what) const LTNAV_REQUIRES(mu_);
  // Registers `request` with the loop as the active teach.
  engine::Result<Operation> BeginTeachOperation(
      const TeachParams& params, int64_t teach_id,
      std::shared_ptr<TeachRequest> request);
  engine::Status CheckNotActiveTeach(int64_t teach_id) const;
  void PostJob(std::function<void()> job);
  void WorkerLoop();
  // Worker: load, trim and hand a map to the loop for `op_id`.
  void LoadAndRepeat(int64_t op_id, int64_t route_id, bool reverse,
                     int trim_levels,
                     std::optional<double> budget_pct = std::nullopt);
  // Worker: what a loop event does, one handler per payload type
  // (operations_events.cc); `id` is the event's operation.
  void HandleEvent(const LoopEvent& event);
  void On(int64_t id, const loop_event::TeachCheckpoint& e);
  void On(int64_t id, const loop_event::TeachFinished& e);
  void On(int64_t id, const loop_event::TeachFailed& e);
  void On(int64_t id, const loop_event::TeachCancelled& e);
  void On(int64_t id, const loop_event::RepeatStarted& e);
  void On(int64_t id, const loop_event::RepeatPaused& e);
  void On(int64_t id, const loop_event::RepeatEnded& e);
  // RepeatEnded, kRefused: the robot would not start it.
  void EndRefusedRepeat(const loop_event::RepeatEnded& e, Operation& op)
      LTNAV_REQUIRES(mu_);
  // RepeatEnded: the leg's run log ended (or written whole); its id.
  engine::Result<int64_t> LogRun(const loop_event::RepeatEnded& e,
                                 db::RunLog run);
  // RepeatEnded: the operation's result and state after the leg; true when
  // a mission's next leg starts.
  bool EndLeg(const loop_event::RepeatEnded& e, Operation& op, int64_t route_id,
              const engine::Result<int64_t>& run_id) LTNAV_REQUIRES(mu_);
  void StartNextLeg(int64_t op_id);  // worker

  RobotLoop& loop_;
  LibraryService& library_;
  TelemetryHub& hub_;
  std::function<int64_t()> now_unix_ms_;
  const Options options_;

  mutable Mutex mu_;
  std::condition_variable changed_;
  int64_t next_id_ LTNAV_GUARDED_BY(mu_) = 1;
  std::deque<Operation> operations_ LTNAV_GUARDED_BY(mu_);  // newest first
  std::unique_ptr<Active> active_ LTNAV_GUARDED_BY(mu_)
      LTNAV_PT_GUARDED_BY(mu_);

  Mutex jobs_mu_;
  std::condition_variable jobs_cv_;
  std::deque<std::function<void()>> jobs_ LTNAV_GUARDED_BY(jobs_mu_);
  bool stopping_ LTNAV_GUARDED_BY(jobs_mu_) = false;
  std::thread worker_;
};

}  // namespace ltnav::server::runtime
