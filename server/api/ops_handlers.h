#pragma once

// Teach, repeat, missions and the operations registry (the API
// contract): long work answers 202 with `Location: /api/v1/operations/{id}`
// and the operation as body; stop/pause/resume answer 200 with it. Errors
// are problem+json: invalid transitions 409, unknown ids 404, bad fields 400
// naming the field, a full loop queue 503.

#include <nlohmann/json.hpp>

#include "server/api/route_table.h"
#include "server/runtime/operations.h"

namespace ltnav::server::api {

// The operation as the contract's JSON object.
nlohmann::json OperationJson(const runtime::Operation& op);

// `operations` (may be null: the routes answer 503) must outlive the table.
void AddOpsRoutes(RouteTable& routes, runtime::Operations* operations);

}  // namespace ltnav::server::api
