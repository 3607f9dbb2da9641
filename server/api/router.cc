#include "server/api/router.h"

#include <nlohmann/json.hpp>

#include "engine/version.h"
#include "server/api/problem.h"
#include "server/api/robot_handlers.h"

namespace ltnav::server::api {
namespace {

constexpr char kApiPrefix[] = "/api/";

Response MethodNotAllowed(const Request& request, const std::string& allow) {
  Response r = ProblemResponse(
      405, "method-not-allowed", "Method not allowed",
      request.method + " is not allowed on " + request.path() +
          "; allowed: " + allow);
  r.headers.emplace_back("Allow", allow);
  return r;
}

Response NotFoundPath(const Request& request) {
  return ProblemResponse(404, "not-found", "Not found",
                         "no resource at " + request.path());
}

}  // namespace

Router::Router(const drivers::Clock& clock, std::string web_dir,
               runtime::RobotLoop* loop)
    : clock_(clock), started_(clock.Now()), static_files_(std::move(web_dir)),
      loop_(loop) {}

Response Router::Handle(const Request& request) const {
  const std::string path = request.path();
  const bool read = request.method == "GET" || request.method == "HEAD";
  if (path == "/api/v1/health") {
    if (!read) return MethodNotAllowed(request, "GET, HEAD");
    return Health();
  }
  const bool post = request.method == "POST";
  if (path == "/api/v1/status" || path == "/api/v1/teleop" ||
      path == "/api/v1/estop" || path == "/api/v1/estop/release") {
    if (loop_ == nullptr) {
      return ProblemResponse(engine::Unavailable("no robot loop is running"));
    }
    if (path == "/api/v1/status") {
      return read ? GetStatus(*loop_) : MethodNotAllowed(request, "GET, HEAD");
    }
    if (!post) return MethodNotAllowed(request, "POST");
    if (path == "/api/v1/teleop") return PostTeleop(*loop_, request);
    if (path == "/api/v1/estop") return PostEmergencyStop(*loop_);
    return PostRelease(*loop_);
  }
  if (path.rfind(kApiPrefix, 0) == 0) return NotFoundPath(request);

  std::optional<Response> file = static_files_.Serve(path);
  if (!file) return NotFoundPath(request);
  if (!read) return MethodNotAllowed(request, "GET, HEAD");
  return *std::move(file);
}

Response Router::Health() const {
  const nlohmann::json body = {
      {"status", "ok"},
      {"version", kVersion},
      {"uptime_s", engine::ToSeconds(clock_.Now() - started_)}};
  Response response;
  response.body = body.dump();
  response.headers.emplace_back("Cache-Control", "no-store");
  return response;
}

}  // namespace ltnav::server::api
