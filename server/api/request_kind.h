#pragma once

// The two facts about a request that both the request guard and the
// bearer-token check rule on, written once so they cannot disagree.

#include <string>

#include "server/api/http_types.h"

namespace ltnav::server::api {

// Any method but GET, HEAD and OPTIONS may change the robot's state.
inline bool ChangesState(const std::string& method) {
  return method != "GET" && method != "HEAD" && method != "OPTIONS";
}

// Engaging the e-stop: open to whoever can reach the robot, because it only
// ever stops motion (releasing it is an ordinary state change).
inline bool EngagesEmergencyStop(const Request& request) {
  return request.method == "POST" && request.path() == "/api/v1/estop";
}

}  // namespace ltnav::server::api
