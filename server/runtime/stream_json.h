#pragma once

// The JSON shapes the robot loop and the operations layer both put on the
// stream (server/README.md, proto/schemas/stream-event.json), written once.

#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "drivers/base.h"

namespace ltnav::server::runtime {

// {"x_m", "y_m", "yaw_rad"}.
inline nlohmann::json PoseJson(const drivers::PlanarPose& p) {
  return {{"x_m", p.x_m}, {"y_m", p.y_m}, {"yaw_rad", p.yaw_rad}};
}

// An "events" message: `details` with type "event", the event's name and
// "stamp" in s on the caller's clock (the loop's monotonic clock for loop
// events, Unix time for operation and mission events, as the schema keeps
// it for old clients; the hub adds stamp_unix_ms, one clock for all).
inline std::string EventJson(std::string_view event, double stamp_s,
                             nlohmann::json details) {
  details["type"] = "event";
  details["event"] = event;
  details["stamp"] = stamp_s;
  return details.dump();
}

}  // namespace ltnav::server::runtime
