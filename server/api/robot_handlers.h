#pragma once

// REST handlers that talk to the robot loop: status, teleop, e-stop.

#include "server/api/http_types.h"
#include "server/api/route_table.h"
#include "server/runtime/robot_loop.h"

namespace ltnav::server::api {

// What this robot has, fixed at start-up, reported by GET /api/v1/status.
struct RobotInfo {
  // GET /api/v1/camera/panorama can answer an image ("camera": {"panorama"}):
  // the simulator's snapshot or a vision camera's last panorama.
  bool camera_panorama = false;
};

// Registers status, teleop, e-stop and release; without a loop (`loop`
// null) they answer 503.
void AddRobotRoutes(RouteTable& routes, runtime::RobotLoop* loop,
                    RobotInfo info = {});

// GET /api/v1/status
Response GetStatus(const runtime::RobotLoop& loop, const RobotInfo& info = {});
// POST /api/v1/teleop {"linear_mps": v, "angular_radps": w}: a velocity that
// expires after 0.5 s unless renewed. 409 while e-stopped, 503 when the loop's
// queue is full.
Response PostTeleop(runtime::RobotLoop& loop, const Request& request);
// POST /api/v1/estop and /api/v1/estop/release
Response PostEmergencyStop(runtime::RobotLoop& loop);
Response PostRelease(runtime::RobotLoop& loop);

// Limits that teleop requests are checked against (the Pioneer's).
inline constexpr double kTeleopMaxSpeedMps = 0.75;
inline constexpr double kTeleopMaxTurnRadps = 1.7453292519943295;  // 100 °/s

}  // namespace ltnav::server::api
