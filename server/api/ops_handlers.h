#pragma once

// Teach, repeat, missions and the operations registry (the API
// contract): long work answers 202 with `Location: /api/v1/operations/{id}`
// and the operation as body; stop/pause/resume answer 200 with it. Errors
// are problem+json: invalid transitions 409, unknown ids 404, bad fields 400
// naming the field, a full loop queue 503. A 409's problem type says why
// (problem.h: estop-latched, mode-conflict, robot-fault, route-incomplete,
// operation-ended, operation-mismatch).

#include <nlohmann/json.hpp>

#include "server/api/route_table.h"
#include "server/runtime/operations.h"
#include "server/runtime/robot_loop.h"

namespace ltnav::server::api {

// The operation as the contract's JSON object.
nlohmann::json OperationJson(const runtime::Operation& op);

// `operations` (may be null: the routes answer 503) and `loop` (the one the
// operations drive; may be null) must outlive the table. The loop is read
// to tell an e-stop or a fault from another conflict.
void AddOpsRoutes(RouteTable& routes, runtime::Operations* operations,
                  const runtime::RobotLoop* loop = nullptr);

}  // namespace ltnav::server::api
