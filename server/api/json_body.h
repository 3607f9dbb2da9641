#pragma once

// Reading request bodies at the API edge (server/README.md): JSON is parsed without
// exceptions and every field read with its type and range checked; errors
// carry the JSON pointer of the field for the problem's "errors" list.

#include <string>

#include <nlohmann/json.hpp>

#include "engine/common/result.h"
#include "server/api/http_types.h"

namespace ltnav::server::api {

// A JSON answer that no cache keeps (every API answer describes live state).
Response JsonResponse(int status, const nlohmann::json& body);

// The body as a JSON object. kInvalidArgument when the content type is not
// application/json, the body is not JSON, or not an object.
engine::Result<nlohmann::json> ParseJsonObject(const Request& request);

// A finite number in [min, max] at `key` (required).
engine::Result<double> RequireNumber(const nlohmann::json& object, const std::string& key,
                                     double min, double max);

// Refuses keys not in `allowed` (a typo must not be silently ignored).
engine::Status RejectUnknownKeys(const nlohmann::json& object,
                                 std::initializer_list<const char*> allowed);

}  // namespace ltnav::server::api
