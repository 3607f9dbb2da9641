// Operations: the registry (one active operation, a bounded history), the
// worker thread, repeats and missions. Teaching is in operations_teach.cc,
// what the loop's events do in operations_events.cc.

#include "server/runtime/operations.h"

#include <algorithm>
#include <cmath>

#include "engine/common/validate.h"
#include "engine/ltmap/lt_map_value.h"
#include "server/log.h"
#include "server/runtime/operations_internal.h"
#include "server/runtime/stream_json.h"

namespace ltnav::server::runtime {
namespace {

using engine::Error;
using engine::Result;
using engine::Status;

// The server's repeat speed limit. A stored map does not say how fast the
// teach drove (a teleop teach is often slower than the Repeater's own limit),
// and a repeat must not drive faster than its teach did, so the server keeps
// the limit it always had.
constexpr double kRepeatMaxLinearMps = 0.4;

}  // namespace

Operations::Operations(RobotLoop& loop, LibraryService& library,
                       TelemetryHub& hub, std::function<int64_t()> now_unix_ms,
                       const Options& options)
    : loop_(loop),
      library_(library),
      hub_(hub),
      now_unix_ms_(std::move(now_unix_ms)),
      options_(options) {
  worker_ = std::thread([this] { WorkerLoop(); });
}

Operations::~Operations() { Shutdown(); }

void Operations::AttachTo(RobotLoop& loop) {
  loop.SetEventSink([this](LoopEvent e) { OnLoopEvent(std::move(e)); });
}

void Operations::Shutdown() {
  {
    MutexLock lock(jobs_mu_);
    if (stopping_ && !worker_.joinable()) return;
    stopping_ = true;
  }
  jobs_cv_.notify_all();
  if (worker_.joinable()) worker_.join();
  MutexLock lock(mu_);
  if (active_) {
    if (Operation* op = Find(active_->id)) {
      op->error = engine::Unavailable("the server stopped");
      op->message = "the server stopped";
      Finish(*op, OperationState::kFailed);
    }
  }
}

void Operations::PostJob(std::function<void()> job) {
  {
    MutexLock lock(jobs_mu_);
    if (stopping_ && !worker_.joinable()) return;
    jobs_.push_back(std::move(job));
  }
  jobs_cv_.notify_one();
}

void Operations::WorkerLoop() {
  for (;;) {
    std::function<void()> job;
    {
      MutexLock lock(jobs_mu_);
      lock.Wait(jobs_cv_, [this]() LTNAV_REQUIRES(jobs_mu_) {
        return stopping_ || !jobs_.empty();
      });
      if (jobs_.empty()) return;  // stopping, and the queue drained
      job = std::move(jobs_.front());
      jobs_.pop_front();
    }
    job();
  }
}

void Operations::OnLoopEvent(LoopEvent event) {
  PostJob([this, e = std::move(event)] { HandleEvent(e); });
}

// --- Registry ---------------------------------------------------------------

Operation& Operations::NewOperation(OperationKind kind) {
  Operation op;
  op.id = next_id_++;
  op.kind = kind;
  op.state = OperationState::kRunning;
  op.created_unix_ms = op.updated_unix_ms = now_unix_ms_();
  operations_.push_front(std::move(op));
  // Bounded history: drop the oldest finished ones.
  while (operations_.size() > options_.history) {
    auto oldest = std::find_if(operations_.rbegin(), operations_.rend(),
                               [](const Operation& o) { return o.terminal(); });
    if (oldest == operations_.rend()) break;
    operations_.erase(std::next(oldest).base());
  }
  return operations_.front();
}

Operation* Operations::Find(int64_t id) {
  for (Operation& op : operations_) {
    if (op.id == id) return &op;
  }
  return nullptr;
}

const Operation* Operations::Find(int64_t id) const {
  for (const Operation& op : operations_) {
    if (op.id == id) return &op;
  }
  return nullptr;
}

Operation Operations::Snapshot(const Operation& op) const {
  Operation out = op;
  if (op.terminal()) {
    if (op.state == OperationState::kSucceeded) out.progress = 1.0;
    return out;
  }
  if (!active_ || active_->id != op.id || op.kind == OperationKind::kTeach)
    return out;
  const LoopStatus s = loop_.status();
  double leg_fraction = 0.0;
  if (s.navigation && s.navigation->operation_id == op.id &&
      s.navigation->viewframe_count > 0) {
    leg_fraction =
        static_cast<double>(s.navigation->step) / s.navigation->viewframe_count;
  }
  if (op.kind == OperationKind::kRepeat) {
    out.progress = leg_fraction;
  } else if (!op.legs.empty()) {
    out.progress = (active_->legs_done + leg_fraction) /
                   static_cast<double>(op.legs.size());
  }
  return out;
}

void Operations::Touch(Operation& op, OperationState state) {
  const bool changed = op.state != state;
  op.state = state;
  op.updated_unix_ms = now_unix_ms_();
  if (changed) PublishOperation(op);
  changed_.notify_all();
}

void Operations::Finish(Operation& op, OperationState state) {
  if (active_ && active_->id == op.id) active_.reset();  // releases the routes
  Touch(op, state);
}

void Operations::PublishEvent(const char* event, nlohmann::json details) {
  const double stamp_s =
      static_cast<double>(now_unix_ms_()) / 1000.0;  // Unix time
  hub_.Publish(std::make_shared<const StreamMessage>(
      StreamMessage{"events", EventJson(event, stamp_s, std::move(details))}));
}

void Operations::PublishOperation(const Operation& op) {
  nlohmann::json details = {{"operation_id", op.id},
                            {"kind", OperationKindName(op.kind)},
                            {"state", OperationStateName(op.state)}};
  if (op.route_id) details["route_id"] = *op.route_id;
  PublishEvent("operation", std::move(details));
}

Result<Operation> Operations::Get(int64_t id) const {
  MutexLock lock(mu_);
  const Operation* op = Find(id);
  if (op == nullptr)
    return engine::NotFound("operation " + std::to_string(id) + " not found");
  return Snapshot(*op);
}

std::vector<Operation> Operations::List() const {
  MutexLock lock(mu_);
  std::vector<Operation> out;
  out.reserve(operations_.size());
  for (const Operation& op : operations_) out.push_back(Snapshot(op));
  return out;
}

std::optional<int64_t> Operations::active_id() const {
  MutexLock lock(mu_);
  if (!active_) return std::nullopt;
  return active_->id;
}

Status Operations::BusyStatus(const char* what) const {
  if (active_) {
    return engine::FailedPrecondition(
        std::string("cannot ") + what + ": " +
        std::string(OperationKindName(active_->kind)) + " operation " +
        std::to_string(active_->id) + " is running; stop or cancel it first");
  }
  if (loop_.estop_latched()) {
    return engine::FailedPrecondition(
        std::string("cannot ") + what +
        ": the emergency stop is latched; release it first");
  }
  return {};
}

Result<Operation> Operations::WaitTerminal(int64_t id) {
  MutexLock lock(mu_);
  lock.WaitFor(changed_, options_.finish_timeout, [&]() LTNAV_REQUIRES(mu_) {
    const Operation* op = Find(id);
    return op == nullptr || op->terminal();
  });
  const Operation* op = Find(id);
  if (op == nullptr)
    return engine::NotFound("operation " + std::to_string(id) + " not found");
  return Snapshot(*op);
}

// --- Repeat -----------------------------------------------------------------

Result<Operation> Operations::StartRepeat(const RepeatParams& params) {
  {
    // A conflict answers 409 before the route is even looked at.
    MutexLock lock(mu_);
    if (Status s = BusyStatus("repeat"); !s) return s.error();
  }
  Result<db::RouteInfo> info = library_.Run(
      [&](db::RouteLibrary& lib) { return lib.GetRoute(params.route_id); });
  if (!info) return info.error();
  if (!info->complete) {
    return engine::FailedPrecondition(
        "route " + std::to_string(params.route_id) +
        " is not complete (its teach was not finished)");
  }
  // A map of height h can lose up to h - 1 levels (0 for an empty map).
  if (Status s =
          engine::RequireInRange("trim_levels", params.trim_levels, 0,
                                 std::max(0, info->statistics.height - 1));
      !s) {
    return s.error();
  }
  MutexLock lock(mu_);
  if (Status s = BusyStatus("repeat"); !s) return s.error();
  Operation& op = NewOperation(OperationKind::kRepeat);
  op.route_id = params.route_id;
  op.message = "loading route " + std::to_string(params.route_id);
  active_ = std::make_unique<Active>();
  active_->id = op.id;
  active_->kind = OperationKind::kRepeat;
  active_->uses.emplace_back(library_, params.route_id,
                             "repeat operation " + std::to_string(op.id));
  active_->route_id = params.route_id;
  active_->reverse = params.reverse;
  active_->trim_levels = params.trim_levels;
  const int64_t id = op.id;
  PostJob([this, id, params] {
    LoadAndRepeat(id, params.route_id, params.reverse, params.trim_levels);
  });
  PublishOperation(op);
  return Snapshot(op);
}

void Operations::LoadAndRepeat(int64_t op_id, int64_t route_id, bool reverse,
                               int trim_levels,
                               std::optional<double> budget_pct) {
  auto still_wanted = [&]() LTNAV_REQUIRES(mu_) {
    return active_ && active_->id == op_id && !active_->stop_requested;
  };
  {
    MutexLock lock(mu_);
    if (!still_wanted()) return;
  }
  Result<engine::LtMap> map = library_.Run(
      [&](db::RouteLibrary& lib) { return lib.LoadRoute(route_id); });
  Result<db::RouteInfo> info = library_.Run(
      [&](db::RouteLibrary& lib) { return lib.GetRoute(route_id); });
  std::optional<Error> error;
  if (!map) error = map.error();
  if (!error && !info) error = info.error();
  // Trim a copy in memory; the stored route stays as it is.
  if (!error && trim_levels > 0) {
    if (Status s = map->PruneLevels(trim_levels); !s) error = s.error();
  }
  // A mission's budget: the same, by value.
  std::optional<double> predicted;
  if (!error && budget_pct) {
    const auto budget = static_cast<int64_t>(
        std::floor(static_cast<double>(map->Memory().total_bytes()) *
                   *budget_pct / 100.0));
    Result<int> pruned = engine::PruneByValueMerging(*map, budget);
    if (!pruned) {
      error = pruned.error();
      error->pointer = "/budget_pct";
    } else {
      engine::FollowabilityOptions followability;
      followability.direction = reverse ? engine::FollowDirection::kReverse
                                        : engine::FollowDirection::kForward;
      predicted = engine::PredictFollowability(*map, followability).success;
    }
  }
  // The run is logged "running" before the robot can move, so a crash or a
  // kill mid-repeat leaves it in the library (the next start logs it aborted).
  db::RunLog run;
  Result<int64_t> run_id = engine::Unavailable("not started");
  if (!error) {
    run.route_id = route_id;
    run.version = info->current_version;
    run.reverse = reverse;
    run.trim_levels = trim_levels;
    run.started_unix_ms = now_unix_ms_();
    run_id = library_.Run(
        [&](db::RouteLibrary& lib) { return lib.StartRunLog(run); });
    if (!run_id) {
      LTNAV_LOG(kWarn, "ops")
          << "run log of route " << route_id << ": " << run_id.error().message;
    }
  }
  // Ends the run row when the loop will never get the repeat.
  auto end_run = [&](RepeatOutcome outcome) {
    if (!run_id) return;
    db::RunLog end;
    end.ended_unix_ms = std::max(run.started_unix_ms, now_unix_ms_());
    end.outcome = RepeatOutcomeName(outcome);
    (void)library_.Run(
        [&](db::RouteLibrary& lib) { return lib.FinishRunLog(*run_id, end); });
  };
  MutexLock lock(mu_);
  if (!still_wanted()) {
    end_run(RepeatOutcome::kAborted);
    return;
  }
  Operation* op = Find(op_id);
  if (budget_pct && op->leg >= 0 &&
      op->leg < static_cast<int>(op->legs.size())) {
    OperationLeg& leg = op->legs[op->leg];
    if (map) leg.map_bytes = map->Memory().total_bytes();
    leg.predicted_success = predicted;
  }
  if (error) {
    op->error = *error;
    op->message = "cannot repeat route " + std::to_string(route_id) + ": " +
                  error->message;
    Finish(*op, OperationState::kFailed);
    return;
  }
  auto request = std::make_shared<RepeatRequest>();
  request->operation_id = op_id;
  request->route_id = route_id;
  request->route_name = info->name;
  request->map = std::make_shared<const engine::LtMap>(std::move(map).value());
  request->options.direction = reverse ? engine::RepeatDirection::kReverse
                                       : engine::RepeatDirection::kForward;
  request->options.max_linear_mps =
      std::min(request->options.max_linear_mps, kRepeatMaxLinearMps);
  request->seed = options_.seed + static_cast<uint64_t>(op_id);
  active_->route_id = route_id;
  active_->reverse = reverse;
  active_->trim_levels = trim_levels;
  active_->version = info->current_version;
  active_->leg_started_unix_ms = run.started_unix_ms;
  active_->run_id = run_id.value_or(0);
  if (!loop_.Post(loop_command::StartRepeat{request})) {
    end_run(RepeatOutcome::kRefused);
    op->error = engine::Unavailable("the robot loop's command queue is full");
    op->message = op->error->message;
    Finish(*op, OperationState::kFailed);
    return;
  }
  active_->loop_running = true;
  if (active_->paused) {
    (void)loop_.Post(loop_command::PauseRepeat{});
  }
  op->message = std::string("repeating route ") + std::to_string(route_id) +
                (reverse ? " in reverse" : " forward");
}

Result<Operation> Operations::PauseRepeat() {
  MutexLock lock(mu_);
  if (!active_ || active_->kind == OperationKind::kTeach) {
    return engine::FailedPrecondition("no repeat is running");
  }
  Operation* op = Find(active_->id);
  if (op->state == OperationState::kPaused) return Snapshot(*op);
  if (active_->loop_running && !loop_.Post(loop_command::PauseRepeat{})) {
    return engine::Unavailable(
        "the robot loop's command queue is full; retry shortly");
  }
  active_->paused = true;
  op->message = "paused";
  Touch(*op, OperationState::kPaused);
  return Snapshot(*op);
}

Result<Operation> Operations::ResumeRepeat() {
  MutexLock lock(mu_);
  if (!active_ || active_->kind == OperationKind::kTeach) {
    return engine::FailedPrecondition("no repeat is running");
  }
  Operation* op = Find(active_->id);
  if (op->state != OperationState::kPaused)
    return engine::FailedPrecondition("the repeat is not paused");
  if (loop_.estop_latched()) {
    return engine::FailedPrecondition(
        "the emergency stop is latched; release it first");
  }
  if (const std::string fault = loop_.status().fault; !fault.empty()) {
    return engine::FailedPrecondition(
        "cannot resume while the robot is held by a fault (" + fault + ")");
  }
  if (active_->loop_running && !loop_.Post(loop_command::ResumeRepeat{})) {
    return engine::Unavailable(
        "the robot loop's command queue is full; retry shortly");
  }
  active_->paused = false;
  op->message = "repeating";
  Touch(*op, OperationState::kRunning);
  return Snapshot(*op);
}

Result<Operation> Operations::StopRepeat() {
  int64_t id = 0;
  {
    MutexLock lock(mu_);
    if (!active_ || active_->kind == OperationKind::kTeach) {
      return engine::FailedPrecondition("no repeat is running");
    }
    id = active_->id;
    Operation* op = Find(id);
    active_->stop_requested = true;
    if (!active_->loop_running) {
      op->message = "stopped before it started";
      Finish(*op, OperationState::kCancelled);
      return Snapshot(*op);
    }
    if (!loop_.Post(loop_command::StopRepeat{id})) {
      active_->stop_requested = false;
      return engine::Unavailable(
          "the robot loop's command queue is full; retry shortly");
    }
    op->message = "stopping";
  }
  return WaitTerminal(id);
}

// --- Missions ---------------------------------------------------------------

Result<Operation> Operations::StartMission(int64_t from_workspace_id,
                                           int64_t to_workspace_id,
                                           db::RouteCost cost,
                                           std::optional<double> budget_pct) {
  if (budget_pct && !(*budget_pct > 0.0 && *budget_pct <= 100.0)) {
    return engine::InvalidArgument(
        "must be in (0, 100], got " + std::to_string(*budget_pct),
        "/budget_pct");
  }
  {
    MutexLock lock(mu_);
    if (Status s = BusyStatus("start a mission"); !s) return s.error();
  }
  Result<db::RoutePlan> plan = library_.Run([&](db::RouteLibrary& lib) {
    return db::PlanRoutes(lib, from_workspace_id, to_workspace_id, cost);
  });
  if (!plan) return plan.error();
  MutexLock lock(mu_);
  if (Status s = BusyStatus("start a mission"); !s) return s.error();
  Operation& op = NewOperation(OperationKind::kMission);
  active_ = std::make_unique<Active>();
  active_->id = op.id;
  active_->kind = OperationKind::kMission;
  for (const db::RouteLeg& leg : plan->legs) {
    op.legs.push_back({leg.route_id,
                       leg.reverse,
                       OperationState::kPending,
                       budget_pct,
                       0,
                       {}});
    active_->uses.emplace_back(library_, leg.route_id,
                               "mission operation " + std::to_string(op.id));
  }
  op.message = "planned " + std::to_string(op.legs.size()) + " legs";
  const int64_t id = op.id;
  PostJob([this, id] { StartNextLeg(id); });
  PublishOperation(op);
  return Snapshot(op);
}

void Operations::StartNextLeg(int64_t op_id) {
  int64_t route_id = 0;
  bool reverse = false;
  std::optional<double> budget_pct;
  {
    MutexLock lock(mu_);
    if (!active_ || active_->id != op_id || active_->stop_requested) return;
    Operation* op = Find(op_id);
    const int leg = active_->legs_done;
    budget_pct = op->legs[leg].budget_pct;
    op->leg = leg;
    op->legs[leg].state = OperationState::kRunning;
    op->route_id = op->legs[leg].route_id;
    route_id = op->legs[leg].route_id;
    reverse = op->legs[leg].reverse;
    active_->loop_running = false;
    PublishEvent("mission_progress",
                 {{"operation_id", op_id},
                  {"leg", leg},
                  {"legs", op->legs.size()},
                  {"route_id", route_id},
                  {"reverse", reverse},
                  {"state", OperationStateName(OperationState::kRunning)}});
    Touch(*op, op->state);
  }
  LoadAndRepeat(op_id, route_id, reverse, 0, budget_pct);
}

// --- Cancel -----------------------------------------------------------------

Result<Operation> Operations::Cancel(int64_t id) {
  OperationKind kind = OperationKind::kTeach;
  {
    MutexLock lock(mu_);
    const Operation* op = Find(id);
    if (op == nullptr)
      return engine::NotFound("operation " + std::to_string(id) + " not found");
    if (op->terminal()) {
      return engine::FailedPrecondition(
          "operation " + std::to_string(id) + " already " +
          std::string(OperationStateName(op->state)));
    }
    kind = op->kind;
  }
  Result<Operation> result =
      kind == OperationKind::kTeach ? CancelTeach() : StopRepeat();
  if (!result) return result.error();
  {
    // A repeat stopped by a cancel ends cancelled, whatever the loop said.
    MutexLock lock(mu_);
    Operation* op = Find(id);
    if (op != nullptr && op->state == OperationState::kFailed && !op->error) {
      op->state = OperationState::kCancelled;
    }
    if (op != nullptr) return Snapshot(*op);
  }
  return result;
}

}  // namespace ltnav::server::runtime
