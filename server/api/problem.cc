#include "server/api/problem.h"

#include <nlohmann/json.hpp>

namespace ltnav::server::api {
namespace {

// A detail may quote what the client sent (a path, a key); bytes that are
// not UTF-8 become U+FFFD instead of making dump() throw.
std::string DumpLenient(const nlohmann::json& body) {
  return body.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

using engine::ErrorCode;

const char* TitleFor(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument:
      return "Invalid argument";
    case ErrorCode::kNotFound:
      return "Not found";
    case ErrorCode::kFailedPrecondition:
      return "Conflict with the current state";
    case ErrorCode::kUnavailable:
      return "Unavailable";
    case ErrorCode::kDeadlineExceeded:
      return "Deadline exceeded";
    case ErrorCode::kInternal:
      return "Internal error";
  }
  return "Internal error";
}

const char* TitleForType(const std::string& type) {
  namespace t = problem_type;
  if (type == t::kEstopLatched) return "Emergency stop latched";
  if (type == t::kModeConflict) return "The robot is doing something else";
  if (type == t::kRobotFault) return "A fault holds the robot";
  if (type == t::kRouteInUse) return "Route in use";
  if (type == t::kRouteIncomplete) return "Route not complete";
  if (type == t::kNameTaken) return "Name already taken";
  if (type == t::kOperationMismatch) return "Not the running operation";
  if (type == t::kOperationEnded) return "Operation already ended";
  if (type == t::kNoGeometry) return "No route geometry";
  if (type == t::kPreconditionFailed) return "Precondition failed";
  if (type == t::kUnsupportedMediaType) return "Unsupported media type";
  return nullptr;
}

}  // namespace

int HttpStatusFor(ErrorCode code) {
  switch (code) {
    case ErrorCode::kInvalidArgument:
      return 400;
    case ErrorCode::kNotFound:
      return 404;
    case ErrorCode::kFailedPrecondition:
      return 409;
    case ErrorCode::kUnavailable:
      return 503;
    case ErrorCode::kDeadlineExceeded:
      return 504;
    case ErrorCode::kInternal:
      return 500;
  }
  return 500;
}

Response ProblemResponse(const engine::Error& error) {
  Response response = ProblemResponse(
      HttpStatusFor(error.code), std::string(engine::ErrorCodeName(error.code)),
      TitleFor(error.code), error.message);
  if (!error.pointer.empty()) {
    nlohmann::json body = nlohmann::json::parse(response.body);
    body["detail"] = "request has 1 invalid field";
    body["errors"] = nlohmann::json::array(
        {{{"pointer", "#" + error.pointer}, {"detail", error.message}}});
    response.body = DumpLenient(body);
  }
  return response;
}

Response ProblemResponse(const engine::Error& error, const std::string& type) {
  Response response = ProblemResponse(error);
  // These types are statuses of their own, whatever the error's code.
  if (type == problem_type::kPreconditionFailed) response.status = 412;
  if (type == problem_type::kUnsupportedMediaType) response.status = 415;
  nlohmann::json body = nlohmann::json::parse(response.body);
  body["status"] = response.status;
  body["type"] = "/problems/" + type;
  if (const char* title = TitleForType(type)) body["title"] = title;
  response.body = DumpLenient(body);
  return response;
}

Response ProblemResponse(int status, const std::string& type,
                         const std::string& title, const std::string& detail) {
  const nlohmann::json body = {{"type", "/problems/" + type},
                               {"title", title},
                               {"status", status},
                               {"detail", detail}};
  Response response;
  response.status = status;
  response.content_type = kProblemContentType;
  response.body = DumpLenient(body);
  return response;
}

}  // namespace ltnav::server::api
