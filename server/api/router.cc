#include "server/api/router.h"

#include <sys/statvfs.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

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
      loop_(loop),
      static_files_(std::move(web_dir)) {
  routes_.Add("GET", "/api/v1/health",
              [this](const Request&, const PathParams&) { return Health(); });
  AddRobotRoutes(routes_, loop, robot);
}

Response Router::Handle(const Request& request) const {
  if (auth_ != nullptr) {
    if (std::optional<Response> refused = auth_->CheckRequest(request))
      return *refused;
  }
  if (std::optional<Response> response = routes_.Dispatch(request)) {
    return *std::move(response);
  }
  const std::string path = request.path();
  if (path.rfind(kApiPrefix, 0) == 0) return NotFoundPath(request);

  std::optional<Response> file = static_files_.Serve(path);
  if (!file) return NotFoundPath(request);
  if (request.method != "GET" && request.method != "HEAD") {
    Response r = ProblemResponse(
        405, "method-not-allowed", "Method not allowed",
        request.method + " is not allowed on " + path + "; allowed: GET, HEAD");
    r.headers.emplace_back("Allow", "GET, HEAD");
    return r;
  }
  return *std::move(file);
}

namespace {

std::string Seconds(engine::Duration d) {
  std::ostringstream out;
  out.precision(1);
  out << std::fixed << engine::ToSeconds(d) << " s";
  return out.str();
}

std::string MiB(uint64_t bytes) { return std::to_string(bytes >> 20) + " MiB"; }

}  // namespace

std::vector<HealthReason> Router::HealthReasons() const {
  std::vector<HealthReason> reasons;
  auto add = [&reasons](std::string code, const char* level,
                        std::string detail) {
    reasons.push_back({std::move(code), level, std::move(detail)});
  };
  const engine::Timestamp now = clock_.Now();

  // The robot base: it cannot drive, so nothing moves (failing).
  if (health_.base != nullptr) {
    const drivers::BaseHealth b = health_.base->health();
    const std::string why = b.last_error.empty() ? "" : ": " + b.last_error;
    switch (b.link) {
      case drivers::BaseHealth::Link::kConnected:
        break;
      case drivers::BaseHealth::Link::kNeverConnected:
        add("base_never_connected", "failing",
            "the robot base never connected" + why);
        break;
      case drivers::BaseHealth::Link::kDisconnected:
        add("base_disconnected", "failing",
            "the robot base is disconnected (" + b.state + ")" + why);
        break;
      case drivers::BaseHealth::Link::kUnresponsive:
        add("base_unresponsive", "failing",
            "the robot base stopped answering" + why);
        break;
    }
  }

  // The robot loop: camera frames and the loop's own rhythm.
  if (loop_ != nullptr) {
    const runtime::LoopStatus s = loop_->status();
    if (s.started != engine::Timestamp{}) {
      const engine::Timestamp since =
          s.last_frame != engine::Timestamp{} ? s.last_frame : s.started;
      if (now - since >= health_.camera_stall) {
        std::string detail =
            (s.last_frame != engine::Timestamp{} ? "no camera frame for "
                                                 : "no camera frame since "
                                                   "the start, ") +
            Seconds(now - since);
        if (s.last_error.rfind("camera", 0) == 0)
          detail += " (" + s.last_error + ")";
        add("camera_no_frame", "failing", detail);
      }
      if (s.last_iteration != engine::Timestamp{} &&
          now - s.last_iteration >= health_.camera_stall) {
        add("loop_stalled", "failing",
            "the robot loop has not run for " +
                Seconds(now - s.last_iteration));
      }
      if (s.recent_iterations >= 10 &&
          static_cast<double>(s.recent_overruns) >
              health_.overrun_share *
                  static_cast<double>(s.recent_iterations)) {
        add("loop_overruns", "degraded",
            std::to_string(s.recent_overruns) + " of the last " +
                std::to_string(s.recent_iterations) +
                " loop iterations took longer than 1.5 frame periods");
      }
    }
  }

  // The route library: reads and repeats still work, saving does not.
  bool read_only = false, full = false;
  std::string read_only_detail, full_detail;
  if (!health_.data_dir.empty()) {
    struct statvfs fs {};
    if (statvfs(health_.data_dir.c_str(), &fs) == 0) {
      if ((fs.f_flag & ST_RDONLY) != 0) {
        read_only = true;
        read_only_detail =
            "the file system of " + health_.data_dir + " is read-only";
      }
      const uint64_t free_bytes =
          static_cast<uint64_t>(fs.f_bavail) * fs.f_frsize;
      if (free_bytes < health_.min_free_bytes) {
        full = true;
        full_detail = MiB(free_bytes) + " free on the file system of " +
                      health_.data_dir + " (less than " +
                      MiB(health_.min_free_bytes) + ")";
      }
    }
  }
  if (health_.library != nullptr) {
    if (health_.library->info().read_only && !read_only) {
      read_only = true;
      read_only_detail = "the route library is opened read-only";
    }
    if (auto f = health_.library->storage_failure(health_.storage_failure_ms)) {
      if (f->kind == "read_only" && !read_only) {
        read_only = true;
        read_only_detail = "a write was refused: " + f->message;
      } else if (f->kind == "full" && !full) {
        full = true;
        full_detail = "a write was refused: " + f->message;
      }
    }
  }
  if (read_only) add("library_read_only", "degraded", read_only_detail);
  if (full) add("library_full", "degraded", full_detail);
  return reasons;
}

Response Router::Health() const {
  const std::vector<HealthReason> reasons = HealthReasons();
  const char* status = "ok";
  for (const HealthReason& r : reasons) {
    if (r.level == std::string("failing")) {
      status = "failing";
      break;
    }
    status = "degraded";
  }
  nlohmann::json listed = nlohmann::json::array();
  for (const HealthReason& r : reasons) {
    listed.push_back(
        {{"code", r.code}, {"level", r.level}, {"detail", r.detail}});
  }
  const nlohmann::json body = {
      {"status", status},
      {"reasons", std::move(listed)},
      {"robot_name", health_.robot_name},
      {"version", kVersion},
      {"uptime_s", engine::ToSeconds(clock_.Now() - started_)},
      {"robot_loop", loop_ != nullptr}};
  Response response;
  // Failing answers 503, so a probe (systemd, a load balancer) sees it;
  // degraded still serves and answers 200.
  response.status = std::string(status) == "failing" ? 503 : 200;
  response.body = body.dump();
  response.headers.emplace_back("Cache-Control", "no-store");
  return response;
}

}  // namespace ltnav::server::api
