#pragma once

// RFC 9457 problem details: the one place that maps an ErrorCode to an HTTP
// status and renders application/problem+json (server/README.md).

#include <string>
#include <vector>

#include "engine/common/result.h"
#include "server/api/http_types.h"

namespace ltnav::server::api {

inline constexpr char kProblemContentType[] = "application/problem+json";

// Problem types that say more than the status: a client branches on the
// type, never on the detail text. proto/openapi.yaml lists them all
// (components/responses) with when each is answered.
namespace problem_type {
// 409: the emergency stop is latched; release it first.
inline constexpr char kEstopLatched[] = "estop-latched";
// 409: the robot is doing something else (an operation runs, a repeat
// drives, or what the request would stop/pause/resume is not running).
inline constexpr char kModeConflict[] = "mode-conflict";
// 409: a fault (no camera frame, a base that cannot drive) holds the robot.
inline constexpr char kRobotFault[] = "robot-fault";
// 409: the route is being taught or repeated; it cannot change now.
inline constexpr char kRouteInUse[] = "route-in-use";
// 409: the route's teach was never finished, so it cannot be repeated.
inline constexpr char kRouteIncomplete[] = "route-incomplete";
// 409: the name is already used by another workspace.
inline constexpr char kNameTaken[] = "name-taken";
// 409: the request named an operation_id that is not the running one.
inline constexpr char kOperationMismatch[] = "operation-mismatch";
// 409: the operation already ended (succeeded, failed or cancelled).
inline constexpr char kOperationEnded[] = "operation-ended";
// 409: the route has no viewframe positions to draw (taught without
// odometry, or resumed after a restart).
inline constexpr char kNoGeometry[] = "no-geometry";
// 412: If-Match named a version that is no longer the route's current one.
inline constexpr char kPreconditionFailed[] = "precondition-failed";
// 415: the body's Content-Type is not the one the endpoint reads.
inline constexpr char kUnsupportedMediaType[] = "unsupported-media-type";
}  // namespace problem_type

// 400, 404, 409, 503, 504 or 500.
int HttpStatusFor(engine::ErrorCode code);

// A problem response for an engine error. When the error names a field its
// pointer appears in "errors": [{"pointer": "#/field", "detail": ...}].
Response ProblemResponse(const engine::Error& error);

// The same problem with a type of its own (problem_type::k*) instead of the
// code's generic one ("failed-precondition"); the detail unchanged, the
// status the code's except for precondition-failed (412) and
// unsupported-media-type (415).
Response ProblemResponse(const engine::Error& error, const std::string& type);

// A problem that is about HTTP itself (404 unknown path, 405 method, 413).
// `type` is the last part of "/problems/<type>".
Response ProblemResponse(int status, const std::string& type,
                         const std::string& title, const std::string& detail);

}  // namespace ltnav::server::api
