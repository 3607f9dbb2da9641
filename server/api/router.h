#pragma once

// Dispatches API requests and falls back to the dashboard's static files.
// Thread-safe: Handle() may run on any io thread.

#include <string>

#include "drivers/clock.h"
#include "server/api/http_types.h"
#include "server/api/static_files.h"
#include "server/runtime/robot_loop.h"

namespace ltnav::server::api {

class Router {
 public:
  // `clock` (and `loop`, when given) must outlive the router; uptime counts
  // from construction. Without a loop the robot endpoints answer 503.
  Router(const drivers::Clock& clock, std::string web_dir,
         runtime::RobotLoop* loop = nullptr);

  Response Handle(const Request& request) const;

 private:
  Response Health() const;

  const drivers::Clock& clock_;
  engine::Timestamp started_;
  StaticFiles static_files_;
  runtime::RobotLoop* loop_;
};

}  // namespace ltnav::server::api
