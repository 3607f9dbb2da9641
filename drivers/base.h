#pragma once

// The robot-base seam (drivers/README.md): velocity commands out, wheel
// odometry in. A Pioneer over P2OS or the simulator sits behind it.

#include <optional>
#include <string>

#include "engine/common/result.h"
#include "engine/common/time.h"

namespace ltnav::drivers {

// A planar pose: the body frame in some fixed frame (odometry or world),
// REP-103, x forward, y left, yaw counter-clockwise from +x.
struct PlanarPose {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;  // [-π, π)
};

// Body-frame velocity command (REP-103): forward speed and turn rate.
struct VelocityCommand {
  double linear_mps = 0.0;
  double angular_radps = 0.0;

  static VelocityCommand Stop() { return {}; }
};

// Dead reckoning from the wheel encoders. It drifts from the truth (slip,
// encoder errors); the navigation engine must not rely on it.
struct Odometry {
  engine::Timestamp stamp;
  PlanarPose odom_from_body;  // integrated since the base was started
  double linear_mps = 0.0;    // measured wheel speeds, body frame
  double angular_radps = 0.0;
  // While the base reports its wheels held, by a motor stall or a pressed
  // bumper (a Pioneer's SIP stall bits; the simulator's contact with its
  // world): when that began, on the clock of `stamp`. nullopt while they
  // turn freely, and always from a base that reports no stalls. A stalled
  // wheel turns nothing, so odometry stands still meanwhile.
  std::optional<engine::Timestamp> stalled_since;
};

// Whether the base can drive now, for status and health. A base that has
// no link to lose (the simulator) is always kConnected.
struct BaseHealth {
  enum class Link {
    kNeverConnected,  // no working link since start-up
    kConnected,       // the robot answers
    kUnresponsive,    // linked, but the robot's reports stopped (held at zero)
    kDisconnected,    // the link was lost; reconnecting with back-off
  };
  Link link = Link::kConnected;
  std::string state;  // the driver's own word ("connected", "syncing", ...)
  std::optional<double> battery_v;  // when the robot reports it
  uint64_t connects = 0;            // links made since start-up
  std::string last_error;

  // kConnected: the only state a base moves in.
  bool drivable() const { return link == Link::kConnected; }
};
inline const char* BaseLinkName(BaseHealth::Link link) {
  switch (link) {
    case BaseHealth::Link::kNeverConnected:
      return "never_connected";
    case BaseHealth::Link::kConnected:
      return "connected";
    case BaseHealth::Link::kUnresponsive:
      return "unresponsive";
    case BaseHealth::Link::kDisconnected:
      return "disconnected";
  }
  return "disconnected";
}

// Robot-loop only, except EmergencyStop() and health(), which are
// thread-safe: an io thread calls EmergencyStop() the moment the e-stop is
// posted (RobotLoop::Post), and health reads health(). Implementations stop
// the motors on their own when no command arrives for their command timeout
// (0.5 s for the simulator).
class RobotBase {
 public:
  virtual ~RobotBase() = default;

  // Sets the target velocity; the base clamps it to its limits and ramps to
  // it with its acceleration limits. kInvalidArgument for non-finite values,
  // kFailedPrecondition while an emergency stop is latched.
  virtual engine::Status Send(const VelocityCommand& command) = 0;

  // The latest odometry; kUnavailable when the base does not report.
  virtual engine::Result<Odometry> ReadOdometry() = 0;

  // Stops at once and latches until ReleaseEmergencyStop(). Thread-safe.
  virtual void EmergencyStop() = 0;
  virtual void ReleaseEmergencyStop() = 0;

  // The link to the robot now. Thread-safe and cheap (a lock and a copy).
  virtual BaseHealth health() const {
    BaseHealth h;
    h.state = "connected";
    h.connects = 1;
    return h;
  }
};

}  // namespace ltnav::drivers
