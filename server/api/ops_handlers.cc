#include "server/api/ops_handlers.h"

#include <limits>
#include <optional>
#include <string>
#include <utility>
#include <variant>

#include "server/api/json_body.h"
#include "server/api/problem.h"
#include "server/api/request_fields.h"
#include "server/runtime/run_trace.h"

namespace ltnav::server::api {
namespace {

using engine::Result;
using nlohmann::json;
using runtime::Operation;
using runtime::Operations;

constexpr int64_t kMaxId = std::numeric_limits<int64_t>::max();

// What a refused request was about, to name its 409's problem type.
enum class Action {
  kStart,        // teach, mission, resume of an interrupted teach
  kStartRepeat,  // repeat (also: the route may be incomplete)
  kStopOrPause,  // teach stop/cancel, repeat pause/stop
  kResume,       // repeat resume
  kCancel,       // DELETE /operations/{id}
  kInterrupted,  // finish or discard an interrupted teach
};

// The problem for an error of Operations. A 409's type is read from the
// state the refusal was about, in the order Operations checks it: another
// operation running, then the e-stop, then a fault.
Response OpsProblem(const Operations& ops, const runtime::RobotLoop* loop,
                    Action action, const engine::Error& error) {
  namespace t = problem_type;
  if (error.code != engine::ErrorCode::kFailedPrecondition)
    return ProblemResponse(error);
  const bool estop = loop != nullptr && loop->estop_latched();
  const char* type = nullptr;
  switch (action) {
    case Action::kStart:
      type = ops.active_id() ? t::kModeConflict
             : estop         ? t::kEstopLatched
                             : nullptr;
      break;
    case Action::kStartRepeat:
      type = ops.active_id() ? t::kModeConflict
             : estop         ? t::kEstopLatched
                             : t::kRouteIncomplete;
      break;
    case Action::kStopOrPause:
      type = t::kModeConflict;
      break;
    case Action::kResume:
      type = !ops.active_id() ? t::kModeConflict
             : estop          ? t::kEstopLatched
             : loop != nullptr && !loop->status().fault.empty()
                 ? t::kRobotFault
                 : t::kModeConflict;
      break;
    case Action::kCancel:
      type = t::kOperationEnded;
      break;
    case Action::kInterrupted:
      type = ops.active_id() ? t::kModeConflict : nullptr;
      break;
  }
  return type != nullptr ? ProblemResponse(error, type)
                         : ProblemResponse(error);
}

Response OperationResponse(int status, const Result<Operation>& op,
                           const Operations& ops,
                           const runtime::RobotLoop* loop, Action action) {
  if (!op) return OpsProblem(ops, loop, action, op.error());
  Response r = JsonResponse(status, OperationJson(*op));
  if (status == 202) {
    r.headers.emplace_back("Location",
                           "/api/v1/operations/" + std::to_string(op->id));
  }
  return r;
}

// A body is optional on the action endpoints (stop, pause, ...); when one
// is sent it must be a JSON object without fields.
Result<json> OptionalBody(const Request& request) {
  if (request.body.empty()) return json::object();
  Result<json> body = ParseJsonObject(request);
  if (!body) return body.error();
  if (engine::Status s = RejectUnknownKeys(*body, {}); !s) return s.error();
  return body;
}

// The body of an action endpoint (stop, pause, ...): optional; when sent, a
// JSON object with at most "operation_id".
Result<json> ActionBody(const Request& request) {
  if (request.body.empty()) return json::object();
  Result<json> body = ParseJsonObject(request);
  if (!body) return body.error();
  if (engine::Status s = RejectUnknownKeys(*body, {"operation_id"}); !s)
    return s.error();
  return body;
}

// 409 operation-mismatch unless `id` is the running operation and a teach
// (`teach`) or a repeat or mission (not `teach`).
std::optional<Response> CheckNamedOperation(const Operations& ops, int64_t id,
                                            bool teach) {
  const std::optional<int64_t> active = ops.active_id();
  std::string why;
  if (!active) {
    why = "no operation is running";
  } else if (*active != id) {
    why = "operation " + std::to_string(*active) + " is the one running";
  } else if (Result<Operation> op = ops.Get(id);
             op && (op->kind == runtime::OperationKind::kTeach) != teach) {
    why = "it is a " + std::string(runtime::OperationKindName(op->kind)) +
          ", and this endpoint acts on " +
          (teach ? "a teach" : "a repeat or mission");
  }
  if (why.empty()) return std::nullopt;
  return ProblemResponse(
      engine::FailedPrecondition("operation_id " + std::to_string(id) +
                                 " is not what this request would act on: " +
                                 why + "; nothing was changed"),
      problem_type::kOperationMismatch);
}

Response PostTeach(Operations& ops, const runtime::RobotLoop* loop,
                   const Request& request) {
  Result<json> body = ParseJsonObject(request);
  if (!body) return ProblemResponse(body.error());
  if (engine::Status s = RejectUnknownKeys(
          *body, {"name", "from_workspace_id", "to_workspace_id",
                  "budget_bytes", "delta_t_threshold"});
      !s) {
    return ProblemResponse(s.error());
  }
  runtime::TeachParams params;
  Result<std::string> name = RequireString(*body, "name");
  if (!name) return ProblemResponse(name.error());
  params.name = *name;
  Result<std::optional<int64_t>> from =
      OptionalInteger(*body, "from_workspace_id", 1, kMaxId);
  if (!from) return ProblemResponse(from.error());
  Result<std::optional<int64_t>> to =
      OptionalInteger(*body, "to_workspace_id", 1, kMaxId);
  if (!to) return ProblemResponse(to.error());
  Result<std::optional<int64_t>> budget =
      OptionalInteger(*body, "budget_bytes", 0, int64_t{1} << 40);
  if (!budget) return ProblemResponse(budget.error());
  params.from_workspace_id = *from;
  params.to_workspace_id = *to;
  params.budget_bytes = *budget;
  if (body->contains("delta_t_threshold")) {
    Result<double> d = RequireNumber(*body, "delta_t_threshold", 1e-12, 1.0);
    if (!d) return ProblemResponse(d.error());
    params.delta_t_threshold = *d;
  }
  return OperationResponse(202, ops.StartTeach(params), ops, loop,
                           Action::kStart);
}

Response PostRepeat(Operations& ops, const runtime::RobotLoop* loop,
                    const Request& request) {
  Result<json> body = ParseJsonObject(request);
  if (!body) return ProblemResponse(body.error());
  if (engine::Status s =
          RejectUnknownKeys(*body, {"route_id", "direction", "trim_levels"});
      !s) {
    return ProblemResponse(s.error());
  }
  Result<int64_t> route = RequireInteger(*body, "route_id", 1, kMaxId);
  if (!route) return ProblemResponse(route.error());
  Result<std::string> direction =
      OptionalChoice(*body, "direction", {"forward", "reverse"}, "forward");
  if (!direction) return ProblemResponse(direction.error());
  Result<std::optional<int64_t>> trim =
      OptionalInteger(*body, "trim_levels", 0, 64);
  if (!trim) return ProblemResponse(trim.error());
  runtime::RepeatParams params;
  params.route_id = *route;
  params.reverse = *direction == "reverse";
  params.trim_levels = static_cast<int>(trim->value_or(0));
  return OperationResponse(202, ops.StartRepeat(params), ops, loop,
                           Action::kStartRepeat);
}

Response PostMission(Operations& ops, const runtime::RobotLoop* loop,
                     const Request& request) {
  Result<json> body = ParseJsonObject(request);
  if (!body) return ProblemResponse(body.error());
  if (engine::Status s = RejectUnknownKeys(
          *body, {"from_workspace_id", "to_workspace_id", "by", "budget_pct"});
      !s) {
    return ProblemResponse(s.error());
  }
  // Each leg's route pruned by value in memory to this percent of its bytes.
  std::optional<double> budget_pct;
  if (body->contains("budget_pct")) {
    Result<double> pct =
        RequireNumber(*body, "budget_pct", 0.0, 100.0);  // 0: StartMission
    if (!pct) return ProblemResponse(pct.error());
    budget_pct = *pct;
  }
  Result<int64_t> from = RequireInteger(*body, "from_workspace_id", 1, kMaxId);
  if (!from) return ProblemResponse(from.error());
  Result<int64_t> to = RequireInteger(*body, "to_workspace_id", 1, kMaxId);
  if (!to) return ProblemResponse(to.error());
  Result<std::string> by =
      OptionalChoice(*body, "by", {"length", "viewframes"}, "length");
  if (!by) return ProblemResponse(by.error());
  if (*from == *to) {
    return ProblemResponse(engine::InvalidArgument(
        "must differ from from_workspace_id, got " + std::to_string(*to),
        "/to_workspace_id"));
  }
  return OperationResponse(
      202,
      ops.StartMission(
          *from, *to,
          *by == "length" ? db::RouteCost::kLength : db::RouteCost::kViewframes,
          budget_pct),
      ops, loop, Action::kStart);
}

// One visitor from lambdas, one per alternative.
template <class... F>
struct Overloaded : F... {
  using F::operator()...;
};
template <class... F>
Overloaded(F...) -> Overloaded<F...>;

// An operation's `result` (proto/schemas/operation.json): null until there
// is one; a repeat's metrics as its run log stores them.
json RepeatResultJson(const runtime::RepeatResult& r) {
  return {{"outcome", runtime::RepeatOutcomeName(r.outcome)},
          {"route_id", r.route_id},
          {"run_id", r.run_id ? json(*r.run_id) : json()},
          {"viewframes_reached", r.viewframes_reached},
          {"viewframe_count", r.viewframe_count},
          {"metrics", runtime::RepeatMetricsJson(r.metrics)}};
}

json ResultJson(const runtime::OperationResult& result) {
  return std::visit(Overloaded{[](const std::monostate&) { return json(); },
                               [](const runtime::TeachResult& t) {
                                 return json{{"route_id", t.route_id},
                                             {"viewframes", t.viewframes},
                                             {"landmarks", t.landmarks},
                                             {"bytes", t.bytes}};
                               },
                               [](const runtime::RepeatResult& r) {
                                 return RepeatResultJson(r);
                               },
                               [](const runtime::MissionResult& m) {
                                 json legs = json::array();
                                 for (const runtime::RepeatResult& r : m.legs)
                                   legs.push_back(RepeatResultJson(r));
                                 return json{{"legs", std::move(legs)}};
                               }},
                    result);
}

}  // namespace

json OperationJson(const Operation& op) {
  json j = {{"id", op.id},
            {"kind", runtime::OperationKindName(op.kind)},
            {"state", runtime::OperationStateName(op.state)},
            {"created_unix_ms", op.created_unix_ms},
            {"updated_unix_ms", op.updated_unix_ms},
            {"progress", op.progress},
            {"message", op.message},
            {"route_id", op.route_id ? json(*op.route_id) : json()},
            {"result", ResultJson(op.result)},
            {"error", json()}};
  if (op.error) {
    const Response problem = ProblemResponse(*op.error);
    j["error"] = json::parse(problem.body, nullptr, false);
  }
  if (op.kind == runtime::OperationKind::kMission) {
    json legs = json::array();
    for (const runtime::OperationLeg& leg : op.legs) {
      json j_leg = {{"route_id", leg.route_id},
                    {"reverse", leg.reverse},
                    {"state", runtime::OperationStateName(leg.state)}};
      if (leg.budget_pct) {
        j_leg["budget_pct"] = *leg.budget_pct;
        j_leg["map_bytes"] = leg.map_bytes > 0 ? json(leg.map_bytes) : json();
        j_leg["predicted_success"] =
            leg.predicted_success ? json(*leg.predicted_success) : json();
      }
      legs.push_back(std::move(j_leg));
    }
    j["legs"] = std::move(legs);
    j["leg"] = op.leg >= 0 ? json(op.leg) : json();
  }
  return j;
}

void AddOpsRoutes(RouteTable& routes, Operations* operations,
                  const runtime::RobotLoop* loop) {
  // Wraps a handler that needs the operations: 503 while there are none
  // (no robot loop runs).
  auto with_ops = [operations](auto handler) -> Handler {
    return [operations, handler](const Request& request,
                                 const PathParams& params) -> Response {
      if (operations == nullptr) {
        return ProblemResponse(engine::Unavailable("no robot loop is running"));
      }
      return handler(*operations, request, params);
    };
  };
  // An action without a body: stop, pause, resume, cancel.
  // Its optional body is {"operation_id": N}: act only if N is the running
  // operation and of the kind the endpoint acts on (`teach`: a teach; else a
  // repeat or mission), so a planner stops its own work, not someone
  // else's. Checked when the request arrives.
  auto action = [&](const char* path, Result<Operation> (Operations::*method)(),
                    Action kind, bool teach) {
    routes.Add("POST", path,
               with_ops([method, loop, kind, teach](Operations& ops,
                                                    const Request& request,
                                                    const PathParams&) {
                 Result<json> body = ActionBody(request);
                 if (!body) return ProblemResponse(body.error());
                 Result<std::optional<int64_t>> named =
                     OptionalInteger(*body, "operation_id", 1, kMaxId);
                 if (!named) return ProblemResponse(named.error());
                 if (*named) {
                   if (std::optional<Response> refused =
                           CheckNamedOperation(ops, **named, teach)) {
                     return *refused;
                   }
                 }
                 return OperationResponse(200, (ops.*method)(), ops, loop,
                                          kind);
               }));
  };

  routes.Add(
      "POST", "/api/v1/teach",
      with_ops([loop](Operations& ops, const Request& r, const PathParams&) {
        return PostTeach(ops, loop, r);
      }));
  action("/api/v1/teach/stop", &Operations::StopTeach, Action::kStopOrPause,
         true);
  action("/api/v1/teach/cancel", &Operations::CancelTeach, Action::kStopOrPause,
         true);
  routes.Add(
      "POST", "/api/v1/repeat",
      with_ops([loop](Operations& ops, const Request& r, const PathParams&) {
        return PostRepeat(ops, loop, r);
      }));
  action("/api/v1/repeat/pause", &Operations::PauseRepeat, Action::kStopOrPause,
         false);
  action("/api/v1/repeat/resume", &Operations::ResumeRepeat, Action::kResume,
         false);
  action("/api/v1/repeat/stop", &Operations::StopRepeat, Action::kStopOrPause,
         false);
  routes.Add(
      "POST", "/api/v1/missions",
      with_ops([loop](Operations& ops, const Request& r, const PathParams&) {
        return PostMission(ops, loop, r);
      }));

  // Interrupted teaches (checkpoints the server did not finish).
  routes.Add(
      "GET", "/api/v1/teach/interrupted",
      with_ops([](Operations& ops, const Request&, const PathParams&) {
        Result<std::vector<db::TeachCheckpoint>> teaches =
            ops.ListInterrupted();
        if (!teaches) return ProblemResponse(teaches.error());
        json list = json::array();
        for (const db::TeachCheckpoint& t : *teaches) {
          list.push_back(
              {{"id", t.id},
               {"name", t.route.name},
               {"from_workspace_id", t.route.from_workspace_id
                                         ? json(*t.route.from_workspace_id)
                                         : json()},
               {"to_workspace_id", t.route.to_workspace_id
                                       ? json(*t.route.to_workspace_id)
                                       : json()},
               {"viewframes", t.statistics.viewframe_count},
               {"landmarks", t.statistics.landmark_count},
               {"bytes", t.statistics.map_bytes},
               {"started_unix_ms", t.started_unix_ms},
               {"updated_unix_ms", t.updated_unix_ms}});
        }
        return JsonResponse(200, {{"teaches", std::move(list)}});
      }));
  routes.Add(
      "POST", "/api/v1/teach/interrupted/{id}/finish",
      with_ops(
          [loop](Operations& ops, const Request& request, const PathParams& p) {
            Result<int64_t> id = p.Id("id");
            if (!id) return ProblemResponse(id.error());
            if (Result<json> b = OptionalBody(request); !b)
              return ProblemResponse(b.error());
            Result<int64_t> route = ops.FinishInterrupted(*id);
            if (!route)
              return OpsProblem(ops, loop, Action::kInterrupted, route.error());
            Response r = JsonResponse(201, {{"route_id", *route}});
            r.headers.emplace_back("Location",
                                   "/api/v1/routes/" + std::to_string(*route));
            return r;
          }));
  routes.Add("POST", "/api/v1/teach/interrupted/{id}/resume",
             with_ops([loop](Operations& ops, const Request& request,
                             const PathParams& p) {
               Result<int64_t> id = p.Id("id");
               if (!id) return ProblemResponse(id.error());
               if (Result<json> b = OptionalBody(request); !b)
                 return ProblemResponse(b.error());
               return OperationResponse(202, ops.ResumeTeach(*id), ops, loop,
                                        Action::kStart);
             }));
  routes.Add(
      "DELETE", "/api/v1/teach/interrupted/{id}",
      with_ops([loop](Operations& ops, const Request&, const PathParams& p) {
        Result<int64_t> id = p.Id("id");
        if (!id) return ProblemResponse(id.error());
        if (engine::Status s = ops.DiscardInterrupted(*id); !s) {
          return OpsProblem(ops, loop, Action::kInterrupted, s.error());
        }
        Response r;
        r.status = 204;
        return r;
      }));

  routes.Add(
      "GET", "/api/v1/operations",
      with_ops([](Operations& ops, const Request& request, const PathParams&) {
        Result<PageRequest> page = ParsePageRequest(request);
        if (!page) return ProblemResponse(page.error());
        const std::vector<Operation> all = ops.List();  // newest first
        std::vector<int64_t> ids;
        for (const Operation& op : all) ids.push_back(op.id);
        const Page selected = SelectPage(ids, /*descending=*/true, *page);
        json list = json::array();
        for (size_t i = selected.begin; i < selected.end; ++i) {
          list.push_back(OperationJson(all[i]));
        }
        return PageResponse(request, *page, selected,
                            {{"operations", std::move(list)}});
      }));
  routes.Add(
      "GET", "/api/v1/operations/{id}",
      with_ops([loop](Operations& ops, const Request&, const PathParams& p) {
        Result<int64_t> id = p.Id("id");
        if (!id) return ProblemResponse(id.error());
        return OperationResponse(200, ops.Get(*id), ops, loop, Action::kCancel);
      }));
  routes.Add(
      "DELETE", "/api/v1/operations/{id}",
      with_ops([loop](Operations& ops, const Request&, const PathParams& p) {
        Result<int64_t> id = p.Id("id");
        if (!id) return ProblemResponse(id.error());
        return OperationResponse(200, ops.Cancel(*id), ops, loop,
                                 Action::kCancel);
      }));
}

}  // namespace ltnav::server::api
