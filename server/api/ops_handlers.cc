#include "server/api/ops_handlers.h"

#include <limits>
#include <optional>
#include <string>

#include "server/api/json_body.h"
#include "server/api/problem.h"

namespace ltnav::server::api {
namespace {

using engine::Result;
using nlohmann::json;
using runtime::Operation;
using runtime::Operations;

constexpr int64_t kMaxId = std::numeric_limits<int64_t>::max();

Response OperationResponse(int status, const Result<Operation>& op) {
  if (!op) return ProblemResponse(op.error());
  Response r = JsonResponse(status, OperationJson(*op));
  if (status == 202) {
    r.headers.emplace_back("Location", "/api/v1/operations/" + std::to_string(op->id));
  }
  return r;
}

// An integer in [min, max] at `key`; nullopt when absent (or null).
Result<std::optional<int64_t>> OptionalInteger(const json& object, const std::string& key,
                                               int64_t min, int64_t max) {
  const std::string pointer = "/" + key;
  if (!object.contains(key) || object[key].is_null()) return std::optional<int64_t>();
  const json& v = object[key];
  if (!v.is_number_integer()) {
    return engine::InvalidArgument("must be an integer, got " + v.dump(), pointer);
  }
  if (v.is_number_unsigned() && v.get<uint64_t>() > static_cast<uint64_t>(max)) {
    return engine::InvalidArgument("must be in [" + std::to_string(min) + ", " +
                                       std::to_string(max) + "], got " + v.dump(),
                                   pointer);
  }
  const int64_t x = v.get<int64_t>();
  if (x < min || x > max) {
    return engine::InvalidArgument("must be in [" + std::to_string(min) + ", " +
                                       std::to_string(max) + "], got " + v.dump(),
                                   pointer);
  }
  return std::optional<int64_t>(x);
}

Result<int64_t> RequireInteger(const json& object, const std::string& key, int64_t min,
                               int64_t max) {
  Result<std::optional<int64_t>> v = OptionalInteger(object, key, min, max);
  if (!v) return v.error();
  if (!*v) return engine::InvalidArgument("is required", "/" + key);
  return **v;
}

// One of `choices` at `key`, or `fallback` when absent.
Result<std::string> OptionalChoice(const json& object, const std::string& key,
                                   std::initializer_list<const char*> choices,
                                   const std::string& fallback) {
  if (!object.contains(key)) return fallback;
  const json& v = object[key];
  std::string list;
  for (const char* c : choices) {
    if (v.is_string() && v.get<std::string>() == c) return std::string(c);
    list += (list.empty() ? "" : ", ") + std::string(c);
  }
  return engine::InvalidArgument("must be one of " + list + ", got " + v.dump(), "/" + key);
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

Response PostTeach(Operations& ops, const Request& request) {
  Result<json> body = ParseJsonObject(request);
  if (!body) return ProblemResponse(body.error());
  if (engine::Status s = RejectUnknownKeys(*body, {"name", "from_workspace_id", "to_workspace_id",
                                                   "budget_bytes", "delta_t_threshold"});
      !s) {
    return ProblemResponse(s.error());
  }
  runtime::TeachParams params;
  if (!body->contains("name")) return ProblemResponse(engine::InvalidArgument("is required", "/name"));
  if (!(*body)["name"].is_string()) {
    return ProblemResponse(
        engine::InvalidArgument("must be a string, got " + (*body)["name"].dump(), "/name"));
  }
  params.name = (*body)["name"].get<std::string>();
  Result<std::optional<int64_t>> from = OptionalInteger(*body, "from_workspace_id", 1, kMaxId);
  if (!from) return ProblemResponse(from.error());
  Result<std::optional<int64_t>> to = OptionalInteger(*body, "to_workspace_id", 1, kMaxId);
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
  return OperationResponse(202, ops.StartTeach(params));
}

Response PostRepeat(Operations& ops, const Request& request) {
  Result<json> body = ParseJsonObject(request);
  if (!body) return ProblemResponse(body.error());
  if (engine::Status s = RejectUnknownKeys(*body, {"route_id", "direction", "trim_levels"}); !s) {
    return ProblemResponse(s.error());
  }
  Result<int64_t> route = RequireInteger(*body, "route_id", 1, kMaxId);
  if (!route) return ProblemResponse(route.error());
  Result<std::string> direction =
      OptionalChoice(*body, "direction", {"forward", "reverse"}, "forward");
  if (!direction) return ProblemResponse(direction.error());
  Result<std::optional<int64_t>> trim = OptionalInteger(*body, "trim_levels", 0, 64);
  if (!trim) return ProblemResponse(trim.error());
  runtime::RepeatParams params;
  params.route_id = *route;
  params.reverse = *direction == "reverse";
  params.trim_levels = static_cast<int>(trim->value_or(0));
  return OperationResponse(202, ops.StartRepeat(params));
}

Response PostMission(Operations& ops, const Request& request) {
  Result<json> body = ParseJsonObject(request);
  if (!body) return ProblemResponse(body.error());
  if (engine::Status s = RejectUnknownKeys(*body, {"from_workspace_id", "to_workspace_id", "by"});
      !s) {
    return ProblemResponse(s.error());
  }
  Result<int64_t> from = RequireInteger(*body, "from_workspace_id", 1, kMaxId);
  if (!from) return ProblemResponse(from.error());
  Result<int64_t> to = RequireInteger(*body, "to_workspace_id", 1, kMaxId);
  if (!to) return ProblemResponse(to.error());
  Result<std::string> by = OptionalChoice(*body, "by", {"length", "viewframes"}, "length");
  if (!by) return ProblemResponse(by.error());
  if (*from == *to) {
    return ProblemResponse(engine::InvalidArgument(
        "must differ from from_workspace_id, got " + std::to_string(*to), "/to_workspace_id"));
  }
  return OperationResponse(202, ops.StartMission(*from, *to,
                                                 *by == "length" ? db::RouteCost::kLength
                                                                 : db::RouteCost::kViewframes));
}

}  // namespace

json OperationJson(const Operation& op) {
  json j = {{"id", op.id},
            {"kind", op.kind},
            {"state", op.state},
            {"created_unix_ms", op.created_unix_ms},
            {"updated_unix_ms", op.updated_unix_ms},
            {"progress", op.progress},
            {"message", op.message},
            {"route_id", op.route_id ? json(*op.route_id) : json()},
            {"result", op.result},
            {"error", json()}};
  if (op.error) {
    const Response problem = ProblemResponse(*op.error);
    j["error"] = json::parse(problem.body, nullptr, false);
  }
  if (op.kind == "mission") {
    json legs = json::array();
    for (const runtime::OperationLeg& leg : op.legs) {
      legs.push_back({{"route_id", leg.route_id}, {"reverse", leg.reverse}, {"state", leg.state}});
    }
    j["legs"] = std::move(legs);
    j["leg"] = op.leg >= 0 ? json(op.leg) : json();
  }
  return j;
}

void AddOpsRoutes(RouteTable& routes, Operations* operations) {
  // Wraps a handler that needs the operations: 503 while there are none
  // (no robot loop runs).
  auto with_ops = [operations](auto handler) -> Handler {
    return [operations, handler](const Request& request, const PathParams& params) -> Response {
      if (operations == nullptr) {
        return ProblemResponse(engine::Unavailable("no robot loop is running"));
      }
      return handler(*operations, request, params);
    };
  };
  // An action without a body: stop, pause, resume, cancel.
  auto action = [&](const char* path, Result<Operation> (Operations::*method)()) {
    routes.Add("POST", path,
               with_ops([method](Operations& ops, const Request& request, const PathParams&) {
                 if (Result<json> b = OptionalBody(request); !b) return ProblemResponse(b.error());
                 return OperationResponse(200, (ops.*method)());
               }));
  };

  routes.Add("POST", "/api/v1/teach",
             with_ops([](Operations& ops, const Request& r, const PathParams&) {
               return PostTeach(ops, r);
             }));
  action("/api/v1/teach/stop", &Operations::StopTeach);
  action("/api/v1/teach/cancel", &Operations::CancelTeach);
  routes.Add("POST", "/api/v1/repeat",
             with_ops([](Operations& ops, const Request& r, const PathParams&) {
               return PostRepeat(ops, r);
             }));
  action("/api/v1/repeat/pause", &Operations::PauseRepeat);
  action("/api/v1/repeat/resume", &Operations::ResumeRepeat);
  action("/api/v1/repeat/stop", &Operations::StopRepeat);
  routes.Add("POST", "/api/v1/missions",
             with_ops([](Operations& ops, const Request& r, const PathParams&) {
               return PostMission(ops, r);
             }));

  // Interrupted teaches (checkpoints the server did not finish).
  routes.Add("GET", "/api/v1/teach/interrupted",
             with_ops([](Operations& ops, const Request&, const PathParams&) {
               Result<std::vector<db::TeachCheckpoint>> teaches = ops.ListInterrupted();
               if (!teaches) return ProblemResponse(teaches.error());
               json list = json::array();
               for (const db::TeachCheckpoint& t : *teaches) {
                 list.push_back({{"id", t.id},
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
  routes.Add("POST", "/api/v1/teach/interrupted/{id}/finish",
             with_ops([](Operations& ops, const Request& request, const PathParams& p) {
               Result<int64_t> id = p.Id("id");
               if (!id) return ProblemResponse(id.error());
               if (Result<json> b = OptionalBody(request); !b) return ProblemResponse(b.error());
               Result<int64_t> route = ops.FinishInterrupted(*id);
               if (!route) return ProblemResponse(route.error());
               Response r = JsonResponse(201, {{"route_id", *route}});
               r.headers.emplace_back("Location", "/api/v1/routes/" + std::to_string(*route));
               return r;
             }));
  routes.Add("POST", "/api/v1/teach/interrupted/{id}/resume",
             with_ops([](Operations& ops, const Request& request, const PathParams& p) {
               Result<int64_t> id = p.Id("id");
               if (!id) return ProblemResponse(id.error());
               if (Result<json> b = OptionalBody(request); !b) return ProblemResponse(b.error());
               return OperationResponse(202, ops.ResumeTeach(*id));
             }));
  routes.Add("DELETE", "/api/v1/teach/interrupted/{id}",
             with_ops([](Operations& ops, const Request&, const PathParams& p) {
               Result<int64_t> id = p.Id("id");
               if (!id) return ProblemResponse(id.error());
               if (engine::Status s = ops.DiscardInterrupted(*id); !s) {
                 return ProblemResponse(s.error());
               }
               Response r;
               r.status = 204;
               return r;
             }));

  routes.Add("GET", "/api/v1/operations",
             with_ops([](Operations& ops, const Request&, const PathParams&) {
               json list = json::array();
               for (const Operation& op : ops.List()) list.push_back(OperationJson(op));
               return JsonResponse(200, {{"operations", std::move(list)}});
             }));
  routes.Add("GET", "/api/v1/operations/{id}",
             with_ops([](Operations& ops, const Request&, const PathParams& p) {
               Result<int64_t> id = p.Id("id");
               if (!id) return ProblemResponse(id.error());
               return OperationResponse(200, ops.Get(*id));
             }));
  routes.Add("DELETE", "/api/v1/operations/{id}",
             with_ops([](Operations& ops, const Request&, const PathParams& p) {
               Result<int64_t> id = p.Id("id");
               if (!id) return ProblemResponse(id.error());
               return OperationResponse(200, ops.Cancel(*id));
             }));
}

}  // namespace ltnav::server::api
