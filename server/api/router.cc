#include "server/api/router.h"

#include <nlohmann/json.hpp>

#include "engine/version.h"
#include "server/api/problem.h"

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

Router::Router(const drivers::Clock& clock, std::string web_dir)
    : clock_(clock), started_(clock.Now()), static_files_(std::move(web_dir)) {}

Response Router::Handle(const Request& request) const {
  const std::string path = request.path();
  const bool read = request.method == "GET" || request.method == "HEAD";
  if (path == "/api/v1/health") {
    if (!read) return MethodNotAllowed(request, "GET, HEAD");
    return Health();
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
