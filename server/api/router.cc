#include "server/api/router.h"

#include <nlohmann/json.hpp>

#include "engine/version.h"
#include "server/api/problem.h"
#include "server/api/robot_handlers.h"

namespace ltnav::server::api {
namespace {

constexpr char kApiPrefix[] = "/api/";

Response NotFoundPath(const Request& request) {
  return ProblemResponse(404, "not-found", "Not found",
                         "no resource at " + request.path());
}

}  // namespace

Router::Router(const drivers::Clock& clock, std::string web_dir,
               runtime::RobotLoop* loop, RobotInfo robot)
    : clock_(clock),
      started_(clock.Now()),
      robot_loop_(loop != nullptr),
      static_files_(std::move(web_dir)) {
  routes_.Add("GET", "/api/v1/health",
              [this](const Request&, const PathParams&) { return Health(); });
  AddRobotRoutes(routes_, loop, robot);
}

Response Router::Handle(const Request& request) const {
  if (auth_ != nullptr) {
    if (std::optional<Response> refused = auth_->CheckRequest(request)) return *refused;
  }
  if (std::optional<Response> response = routes_.Dispatch(request)) {
    return *std::move(response);
  }
  const std::string path = request.path();
  if (path.rfind(kApiPrefix, 0) == 0) return NotFoundPath(request);

  std::optional<Response> file = static_files_.Serve(path);
  if (!file) return NotFoundPath(request);
  if (request.method != "GET" && request.method != "HEAD") {
    Response r = ProblemResponse(405, "method-not-allowed", "Method not allowed",
                                 request.method + " is not allowed on " + path +
                                     "; allowed: GET, HEAD");
    r.headers.emplace_back("Allow", "GET, HEAD");
    return r;
  }
  return *std::move(file);
}

Response Router::Health() const {
  const nlohmann::json body = {
      {"status", "ok"},
      {"version", kVersion},
      {"uptime_s", engine::ToSeconds(clock_.Now() - started_)},
      {"robot_loop", robot_loop_}};
  Response response;
  response.body = body.dump();
  response.headers.emplace_back("Cache-Control", "no-store");
  return response;
}

}  // namespace ltnav::server::api
