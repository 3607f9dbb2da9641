// Operations: teaching, from the API's requests (start, stop, cancel) to
// the interrupted teaches a crash or a stop left. The registry, repeats and
// missions are in operations.cc, what the loop's events do in
// operations_events.cc.

#include <algorithm>
#include <string>

#include "server/runtime/operations.h"
#include "server/runtime/operations_internal.h"

namespace ltnav::server::runtime {
namespace {

using engine::Error;
using engine::Result;
using engine::Status;

}  // namespace

// --- Teach ------------------------------------------------------------------

Result<Operation> Operations::StartTeach(const TeachParams& params) {
  if (params.name.empty())
    return engine::InvalidArgument("name must not be empty", "/name");
  if (params.name.size() > 200) {
    return engine::InvalidArgument("name must be at most 200 characters",
                                   "/name");
  }
  engine::TeacherOptions options;
  if (params.budget_bytes) options.map.budget_bytes = *params.budget_bytes;
  if (params.delta_t_threshold)
    options.delta_t_threshold = *params.delta_t_threshold;
  if (Status s = options.Validate(); !s) {
    Error e = s.error();
    if (e.pointer.find("budget_bytes") != std::string::npos)
      e.pointer = "/budget_bytes";
    if (e.pointer.find("delta_t_threshold") != std::string::npos) {
      e.pointer = "/delta_t_threshold";
    }
    return e;
  }
  // The workspaces must exist now, not when the route is saved at the end.
  for (const std::optional<int64_t>& id :
       {params.from_workspace_id, params.to_workspace_id}) {
    if (!id) continue;
    Result<std::vector<db::Workspace>> all = library_.Run(
        [](db::RouteLibrary& lib) { return lib.ListWorkspaces(); });
    if (!all) return all.error();
    const bool known =
        std::any_of(all->begin(), all->end(),
                    [&](const db::Workspace& w) { return w.id == *id; });
    if (!known)
      return engine::NotFound("workspace " + std::to_string(*id) +
                              " not found");
  }

  db::NewRoute route;
  route.name = params.name;
  route.from_workspace_id = params.from_workspace_id;
  route.to_workspace_id = params.to_workspace_id;
  {
    MutexLock lock(mu_);
    if (Status s = BusyStatus("teach"); !s) return s.error();
  }
  Result<int64_t> teach_id = library_.Run([&](db::RouteLibrary& lib) {
    return lib.BeginTeach(route, options.map);
  });
  if (!teach_id) return teach_id.error();
  auto request = std::make_shared<TeachRequest>();
  request->name = params.name;
  request->options = options;
  Result<Operation> op = BeginTeachOperation(params, *teach_id, request);
  if (!op) {
    (void)library_.Run(
        [&](db::RouteLibrary& lib) { return lib.DiscardTeach(*teach_id); });
  }
  return op;
}

Result<Operation> Operations::BeginTeachOperation(
    const TeachParams& params, int64_t teach_id,
    std::shared_ptr<TeachRequest> request) {
  MutexLock lock(mu_);
  if (Status s = BusyStatus("teach"); !s) return s.error();
  Operation& op = NewOperation(OperationKind::kTeach);
  op.message = "teaching: drive the robot with /api/v1/teleop";
  request->operation_id = op.id;
  request->seed = options_.seed + static_cast<uint64_t>(op.id);
  if (!loop_.Post(loop_command::StartTeach{request})) {
    operations_.pop_front();
    return engine::Unavailable(
        "the robot loop's command queue is full; retry shortly");
  }
  active_ = std::make_unique<Active>();
  active_->id = op.id;
  active_->kind = OperationKind::kTeach;
  active_->teach = params;
  active_->teach_id = teach_id;
  PublishOperation(op);
  return Snapshot(op);
}

Result<Operation> Operations::StopTeach() {
  int64_t id = 0;
  {
    MutexLock lock(mu_);
    if (!active_ || active_->kind != OperationKind::kTeach) {
      return engine::FailedPrecondition("no teach is running");
    }
    id = active_->id;
    if (!loop_.Post(loop_command::FinishTeach{id})) {
      return engine::Unavailable(
          "the robot loop's command queue is full; retry shortly");
    }
    if (Operation* op = Find(id)) op->message = "finishing and saving";
  }
  return WaitTerminal(id);
}

Result<Operation> Operations::CancelTeach() {
  MutexLock lock(mu_);
  if (!active_ || active_->kind != OperationKind::kTeach) {
    return engine::FailedPrecondition("no teach is running");
  }
  if (!loop_.Post(loop_command::CancelTeach{active_->id})) {
    return engine::Unavailable(
        "the robot loop's command queue is full; retry shortly");
  }
  Operation* op = Find(active_->id);
  op->message = "cancelled; nothing saved";
  const int64_t teach_id = active_->teach_id;
  PostJob([this, teach_id] {
    (void)library_.Run(
        [&](db::RouteLibrary& lib) { return lib.DiscardTeach(teach_id); });
  });
  Finish(*op, OperationState::kCancelled);
  return Snapshot(*op);
}

Status Operations::CheckNotActiveTeach(int64_t teach_id) const {
  MutexLock lock(mu_);
  if (active_ && active_->kind == OperationKind::kTeach &&
      active_->teach_id == teach_id) {
    return engine::FailedPrecondition("teach " + std::to_string(teach_id) +
                                      " is running; stop or cancel it first");
  }
  return {};
}

Result<std::vector<db::TeachCheckpoint>> Operations::ListInterrupted() const {
  Result<std::vector<db::TeachCheckpoint>> all = library_.Run(
      [](db::RouteLibrary& lib) { return lib.ListInterruptedTeaches(); });
  if (!all) return all;
  MutexLock lock(mu_);
  if (active_ && active_->kind == OperationKind::kTeach) {
    const int64_t running = active_->teach_id;
    std::erase_if(
        *all, [&](const db::TeachCheckpoint& t) { return t.id == running; });
  }
  return all;
}

Result<int64_t> Operations::FinishInterrupted(int64_t teach_id) {
  if (Status s = CheckNotActiveTeach(teach_id); !s) return s.error();
  return library_.Run([&](db::RouteLibrary& lib) -> Result<int64_t> {
    Result<engine::LtMap> map = lib.LoadTeachCheckpoint(teach_id);
    if (!map) return map.error();
    if (map->viewframe_count() < 2) {
      return engine::FailedPrecondition(
          "teach " + std::to_string(teach_id) + " has " +
          std::to_string(map->viewframe_count()) +
          " viewframes; a route needs at least 2");
    }
    map->FinishTeach();
    return lib.FinishTeach(teach_id, *map);
  });
}

Status Operations::DiscardInterrupted(int64_t teach_id) {
  if (Status s = CheckNotActiveTeach(teach_id); !s) return s;
  return library_.Run(
      [&](db::RouteLibrary& lib) { return lib.DiscardTeach(teach_id); });
}

Result<Operation> Operations::ResumeTeach(int64_t teach_id) {
  if (Status s = CheckNotActiveTeach(teach_id); !s) return s.error();
  Result<db::TeachCheckpoint> teach = library_.Run(
      [&](db::RouteLibrary& lib) { return lib.GetTeach(teach_id); });
  if (!teach) return teach.error();
  Result<engine::LtMap> map = library_.Run(
      [&](db::RouteLibrary& lib) { return lib.LoadTeachCheckpoint(teach_id); });
  if (!map) return map.error();
  if (map->viewframe_count() < 1) {
    return engine::FailedPrecondition("teach " + std::to_string(teach_id) +
                                      " has no viewframe to resume from");
  }
  auto request = std::make_shared<TeachRequest>();
  request->name = teach->route.name;
  request->options.map = teach->parameters;
  request->resume_from =
      std::make_shared<const engine::LtMap>(std::move(map).value());
  TeachParams params;
  params.name = teach->route.name;
  params.from_workspace_id = teach->route.from_workspace_id;
  params.to_workspace_id = teach->route.to_workspace_id;
  return BeginTeachOperation(params, teach_id, request);
}

}  // namespace ltnav::server::runtime
