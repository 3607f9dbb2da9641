#pragma once

// The robot-base seam (DESIGN §1, §4): velocity commands out, wheel odometry
// in. A Pioneer over P2OS or the simulator sits behind it.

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
};

// Robot-loop only, except EmergencyStop() which is thread-safe (the watchdog
// calls it). Implementations stop the motors on their own when no command
// arrives for their command timeout (0.5 s for the simulator).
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
};

}  // namespace ltnav::drivers
