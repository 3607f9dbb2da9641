#include "server/api/robot_handlers.h"

#include <nlohmann/json.hpp>

#include "server/api/json_body.h"
#include "server/api/problem.h"
#include "server/runtime/stream_json.h"

namespace ltnav::server::api {
namespace {

using nlohmann::json;

using runtime::PoseJson;

Response QueueFull() {
  return ProblemResponse(engine::Unavailable(
      "the robot loop's command queue is full; retry shortly"));
}

}  // namespace

Response GetStatus(const runtime::RobotLoop& loop, const RobotInfo& info) {
  const runtime::LoopStatus s = loop.status();
  json body = {
      {"mode", runtime::LoopModeName(s.mode)},
      {"estop_latched", loop.estop_latched()},
      {"frames", s.frames},
      {"frame_timeouts", s.frame_timeouts},
      {"camera_errors", s.camera_errors},
      {"loop_overruns", s.overruns},
      {"loop_rate_hz", s.loop_rate_hz},
      {"landmarks", s.landmarks},
      {"commanded",
       {{"linear_mps", s.commanded.linear_mps},
        {"angular_radps", s.commanded.angular_radps}}},
      {"odometry", s.odometry ? PoseJson(s.odometry->odom_from_body) : json()},
      {"last_error", s.last_error}};
  if (s.truth) body["truth"] = PoseJson(*s.truth);
  // Teach and repeat; null when neither runs.
  const std::optional<runtime::NavigationStatus>& n = s.navigation;
  body["route"] = n && !n->teaching
                      ? json{{"id", n->route_id}, {"name", n->route_name}}
                  : n ? json{{"id", nullptr}, {"name", n->route_name}}
                      : json();
  body["viewframe"] = n ? json(n->viewframe) : json();
  body["viewframe_count"] = n ? json(n->viewframe_count) : json();
  body["memory_bytes"] = n ? n->memory_bytes : 0;
  body["operation_id"] = n ? json(n->operation_id) : json();
  body["heading_rad"] = s.odometry ? s.odometry->odom_from_body.yaw_rad : 0.0;
  body["speed_mps"] = s.odometry ? s.odometry->linear_mps : 0.0;
  body["camera"] = {{"panorama", info.camera_panorama}};
  // Why a fault holds the robot (null when none), and the base's link and
  // battery (null when it reports none, as the simulator).
  body["fault"] = s.fault.empty() ? json() : json(s.fault);
  body["base"] = {
      {"link", drivers::BaseLinkName(s.base.link)},
      {"state", s.base.state},
      {"battery_v", s.base.battery_v ? json(*s.base.battery_v) : json()},
      {"connects", s.base.connects},
      {"last_error", s.base.last_error}};
  return JsonResponse(200, body);
}

Response PostTeleop(runtime::RobotLoop& loop, const Request& request) {
  engine::Result<json> body = ParseJsonObject(request);
  if (!body) return ProblemResponse(body.error());
  if (engine::Status s =
          RejectUnknownKeys(*body, {"linear_mps", "angular_radps"});
      !s) {
    return ProblemResponse(s.error());
  }
  engine::Result<double> v = RequireNumber(
      *body, "linear_mps", -kTeleopMaxSpeedMps, kTeleopMaxSpeedMps);
  if (!v) return ProblemResponse(v.error());
  engine::Result<double> w = RequireNumber(
      *body, "angular_radps", -kTeleopMaxTurnRadps, kTeleopMaxTurnRadps);
  if (!w) return ProblemResponse(w.error());
  if (loop.estop_latched()) {
    return ProblemResponse(engine::FailedPrecondition(
                               "emergency stop is latched; release it first"),
                           problem_type::kEstopLatched);
  }
  // The repeater drives: a teleop command would be dropped by the loop.
  const runtime::LoopMode mode = loop.status().mode;
  if (mode == runtime::LoopMode::kRepeating ||
      mode == runtime::LoopMode::kSearching) {
    return ProblemResponse(
        engine::FailedPrecondition("the robot is repeating a route; pause or "
                                   "stop the repeat before teleop"),
        problem_type::kModeConflict);
  }
  if (!loop.Post(runtime::loop_command::Teleop{
          {.linear_mps = *v, .angular_radps = *w}})) {
    return QueueFull();
  }
  return JsonResponse(
      200, {{"linear_mps", *v}, {"angular_radps", *w}, {"expires_in_s", 0.5}});
}

Response PostEmergencyStop(runtime::RobotLoop& loop) {
  loop.Post(runtime::loop_command::EmergencyStop{});  // always holds
  return JsonResponse(200, {{"estop_latched", true}});
}

Response PostRelease(runtime::RobotLoop& loop) {
  if (!loop.Post(runtime::loop_command::Release{})) return QueueFull();
  return JsonResponse(200, {{"estop_latched", false}});
}

}  // namespace ltnav::server::api

namespace ltnav::server::api {

void AddRobotRoutes(RouteTable& routes, runtime::RobotLoop* loop,
                    RobotInfo info) {
  // Wraps a handler that needs the loop: 503 while none runs.
  auto with_loop = [loop](auto handler) -> Handler {
    return [loop, handler](const Request& request,
                           const PathParams&) -> Response {
      if (loop == nullptr) {
        return ProblemResponse(engine::Unavailable("no robot loop is running"));
      }
      return handler(*loop, request);
    };
  };
  routes.Add("GET", "/api/v1/status",
             with_loop([info](runtime::RobotLoop& l, const Request&) {
               return GetStatus(l, info);
             }));
  routes.Add("POST", "/api/v1/teleop",
             with_loop([](runtime::RobotLoop& l, const Request& r) {
               return PostTeleop(l, r);
             }));
  routes.Add("POST", "/api/v1/estop",
             with_loop([](runtime::RobotLoop& l, const Request&) {
               return PostEmergencyStop(l);
             }));
  routes.Add("POST", "/api/v1/estop/release",
             with_loop([](runtime::RobotLoop& l, const Request&) {
               return PostRelease(l);
             }));
}

}  // namespace ltnav::server::api
