#pragma once

// Dispatches API requests through a RouteTable and falls back to the
// dashboard's static files. Handler modules register their routes on
// routes() at start-up (serve_command.cc); after that the router is only
// read. Thread-safe: Handle() may run on any io thread.

#include <string>

#include "drivers/clock.h"
#include "server/api/auth.h"
#include "server/api/http_types.h"
#include "server/api/robot_handlers.h"
#include "server/api/route_table.h"
#include "server/api/static_files.h"
#include "server/runtime/robot_loop.h"

namespace ltnav::server::api {

class Router {
 public:
  // `clock` (and `loop`, when given) must outlive the router; uptime counts
  // from construction. Registers health and the robot endpoints (`robot`:
  // what status reports the robot has); without a loop the robot endpoints
  // answer 503.
  Router(const drivers::Clock& clock, std::string web_dir,
         runtime::RobotLoop* loop = nullptr, RobotInfo robot = {});

  Response Handle(const Request& request) const;

  // For handler modules to add their routes before the server starts.
  RouteTable& routes() { return routes_; }

  // From now on every request passes `auth` (which must outlive the router)
  // before dispatch, and the HTTP layer checks stream handshakes with it.
  // Call before the server starts.
  void set_authenticator(Authenticator* auth) { auth_ = auth; }
  Authenticator* authenticator() const { return auth_; }

 private:
  Response Health() const;

  const drivers::Clock& clock_;
  engine::Timestamp started_;
  bool robot_loop_ = false;  // health reports whether the robot loop runs
  StaticFiles static_files_;
  RouteTable routes_;
  Authenticator* auth_ = nullptr;
};

}  // namespace ltnav::server::api
