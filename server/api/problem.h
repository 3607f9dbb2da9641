#pragma once

// RFC 9457 problem details: the one place that maps an ErrorCode to an HTTP
// status and renders application/problem+json (server/README.md).

#include <string>
#include <vector>

#include "engine/common/result.h"
#include "server/api/http_types.h"

namespace ltnav::server::api {

inline constexpr char kProblemContentType[] = "application/problem+json";

// 400, 404, 409, 503, 504 or 500.
int HttpStatusFor(engine::ErrorCode code);

// A problem response for an engine error. When the error names a field its
// pointer appears in "errors": [{"pointer": "#/field", "detail": ...}].
Response ProblemResponse(const engine::Error& error);

// A problem that is about HTTP itself (404 unknown path, 405 method, 413).
// `type` is the last part of "/problems/<type>".
Response ProblemResponse(int status, const std::string& type,
                         const std::string& title, const std::string& detail);

}  // namespace ltnav::server::api
