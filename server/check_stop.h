#pragma once

// What the server does when an LTNAV_CHECK fails (a bug, not an expected
// error): the robot must not keep driving on the last command while the
// process dies. While a CheckFailureStop is alive, a failed check engages the
// base's emergency stop, waits `grace` for the base's io thread to put the
// zero on the wire (the P2OS and UDP bases send from their own thread), then
// lets the process abort. The check's message is already on stderr by then.

#include <chrono>

#include "drivers/base.h"

namespace ltnav::server {

class CheckFailureStop {
 public:
  // One at a time per process; `base` must outlive this object.
  explicit CheckFailureStop(
      drivers::RobotBase& base,
      std::chrono::milliseconds grace = std::chrono::milliseconds(200));
  ~CheckFailureStop();
  CheckFailureStop(const CheckFailureStop&) = delete;
  CheckFailureStop& operator=(const CheckFailureStop&) = delete;
};

}  // namespace ltnav::server
