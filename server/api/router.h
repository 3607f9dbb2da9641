#pragma once

// Dispatches API requests and falls back to the dashboard's static files.
// Thread-safe: Handle() may run on any io thread.

#include <string>

#include "drivers/clock.h"
#include "server/api/http_types.h"
#include "server/api/static_files.h"

namespace ltnav::server::api {

class Router {
 public:
  // `clock` must outlive the router; uptime counts from construction.
  Router(const drivers::Clock& clock, std::string web_dir);

  Response Handle(const Request& request) const;

 private:
  Response Health() const;

  const drivers::Clock& clock_;
  engine::Timestamp started_;
  StaticFiles static_files_;
};

}  // namespace ltnav::server::api
