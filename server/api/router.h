#pragma once

// Dispatches API requests through a RouteTable and falls back to the
// dashboard's static files. Handler modules register their routes on
// routes() at start-up (serve_command.cc); after that the router is only
// read. Thread-safe: Handle() may run on any io thread.

#include <cstdint>
#include <string>
#include <vector>

#include "drivers/base.h"
#include "drivers/clock.h"
#include "server/api/auth.h"
#include "server/api/http_types.h"
#include "server/api/robot_handlers.h"
#include "server/api/route_table.h"
#include "server/api/static_files.h"
#include "server/runtime/library_service.h"
#include "server/runtime/robot_loop.h"

namespace ltnav::server::api {

// What GET /api/v1/health looks at. Everything optional; the pointers must
// outlive the router. The loop (given to the router) must stamp its status
// with the router's clock (serve gives both the same one).
struct HealthOptions {
  // Names this robot in health, /metrics and Foxglove's serverInfo.
  std::string robot_name = "ltnav";
  // The robot base, with or without a loop (camera none keeps a base).
  const drivers::RobotBase* base = nullptr;
  runtime::LibraryService* library = nullptr;
  std::string data_dir =
      {};  // its file system is checked (read-only, free space)
  // No camera frame (or no loop iteration) for this long: failing.
  engine::Duration camera_stall = std::chrono::seconds(2);
  // Less free space than this on data_dir's file system: library_full.
  uint64_t min_free_bytes = 64ull << 20;
  // Overrunning iterations in the loop's window above this share: degraded.
  double overrun_share = 0.1;
  // A write the library refused (full, read-only) stays a reason this long.
  int64_t storage_failure_ms = 5 * 60 * 1000;
};

// One reason health is not "ok". `code` is stable (README lists them).
struct HealthReason {
  std::string code;
  std::string level;  // "degraded" or "failing"
  std::string detail;
};

class Router {
 public:
  // `clock` (and `loop`, when given) must outlive the router; uptime counts
  // from construction. Registers health and the robot endpoints (`robot`:
  // what status reports the robot has); without a loop the robot endpoints
  // answer 503.
  Router(const drivers::Clock& clock, std::string web_dir,
         runtime::RobotLoop* loop = nullptr, RobotInfo robot = {});

  Response Handle(const Request& request) const;

  // Before the server starts.
  void set_health(HealthOptions options) { health_ = std::move(options); }
  const std::string& robot_name() const { return health_.robot_name; }
  // Why health is not ok now (empty: ok). Thread-safe.
  std::vector<HealthReason> HealthReasons() const;

  // For handler modules to add their routes before the server starts.
  RouteTable& routes() { return routes_; }
  const RouteTable& routes() const { return routes_; }

  // From now on every request passes `auth` (which must outlive the router)
  // before dispatch, and the HTTP layer checks stream handshakes with it.
  // Call before the server starts.
  void set_authenticator(Authenticator* auth) { auth_ = auth; }
  Authenticator* authenticator() const { return auth_; }

 private:
  Response Health() const;

  const drivers::Clock& clock_;
  engine::Timestamp started_;
  const runtime::RobotLoop* loop_ = nullptr;
  HealthOptions health_;
  StaticFiles static_files_;
  RouteTable routes_;
  Authenticator* auth_ = nullptr;
};

}  // namespace ltnav::server::api
