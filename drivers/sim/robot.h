#pragma once

// A differential-drive base like the Pioneer-3DX (the P2OS/ARCOS
// controller's behaviour, ARIA's P3-DX parameters): speed and turn-rate limits,
// acceleration limits, a command timeout, wheel slip between the commanded and
// the true motion, wheel odometry with its own errors, and a round body that
// stops at the world's geometry and reports the stall (drivers/sim/README.md).

#include <Eigen/Core>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <optional>

#include "drivers/base.h"
#include "drivers/sim/random.h"
#include "engine/common/angles.h"
#include "engine/common/result.h"
#include "engine/common/time.h"

namespace ltnav::drivers::sim {

struct RobotOptions {
  double max_linear_mps = 0.75;                        // P3-DX top speed
  double max_angular_radps = engine::DegToRad(100.0);  // p2os max_yawspeed
  double linear_accel_mps2 = 0.3;  // ARIA P3-DX TransAccel 300 mm/s^2
  double linear_decel_mps2 = 0.3;  // TransDecel
  double angular_accel_radps2 = engine::DegToRad(100.0);  // RotAccel 100°/s^2
  double angular_decel_radps2 = engine::DegToRad(100.0);  // RotDecel
  double track_width_m = 0.33;  // distance between the wheels
  // The body, for collisions: a disc of this radius about the body origin
  // (ARIA's P3-DX RobotRadius, 250 mm: the circle the base turns in) and
  // this tall (the top of the camera mast; the mirror's centre is 0.6 m up).
  double radius_m = 0.25;
  double height_m = 0.7;
  // No command for this long: the target becomes zero and the base brakes
  // with its deceleration limits (the controller's own watchdog, as ARCOS
  // does).
  engine::Duration command_timeout = std::chrono::milliseconds(500);
  // Per-step wheel slip: the ground moves under each wheel by its travel
  // times (1 + N(0, slip_stddev)).
  double slip_stddev = 0.02;
  // Odometry errors: a per-run wheel-radius error per wheel (systematic
  // drift) and per-step encoder noise, both as fractions of wheel travel.
  double encoder_scale_stddev = 0.005;
  double encoder_noise_stddev = 0.01;

  // Errors name the field ("/robot/max_linear_mps" style pointers under
  // `prefix`), the value and the rule.
  engine::Status Validate(const std::string& prefix = "") const;
};

// The signed distance from a body origin at `point` (world frame, ground
// plan) to the nearest geometry, negative inside it, +infinity for none;
// 1-Lipschitz in `point` (Clearance in drivers/sim/world.h).
using ClearanceField = std::function<double(const Eigen::Vector2d& point)>;

// Robot-loop only, except SetEmergencyStop(), which is thread-safe.
// Identity type: not copyable.
class DiffDriveRobot {
 public:
  DiffDriveRobot(const RobotOptions& options, const PlanarPose& world_from_body,
                 uint64_t seed);
  DiffDriveRobot(const DiffDriveRobot&) = delete;
  DiffDriveRobot& operator=(const DiffDriveRobot&) = delete;

  // Sets the target velocity, clamped to the limits; received at `now`.
  // Ignored while the emergency stop is latched. Non-finite values are a
  // bug (SimBase rejects them at the edge).
  void Command(const VelocityCommand& command, engine::Timestamp now);

  // Latched: zero velocity at once (overriding deceleration, as ARCOS ESTOP)
  // and commands ignored until released.
  void SetEmergencyStop(bool stop) { emergency_stop_.store(stop); }
  bool emergency_stopped() const { return emergency_stop_.load(); }

  // Advances the motion by `dt`, ending at `now` (the timeout is judged at
  // the start of the step, `now - dt`). With `clearance`, the body (a disc
  // of radius_m) never enters the geometry, whatever `dt`: a step that would
  // stops where the disc touches it. The wheels' common travel stalls there
  // (the forward speed drops to zero and odometry counts only what the
  // wheels turned before the contact); their differential part still turns
  // the disc in place, which moves no part of its outline. Motion away from
  // the contact is free. Without `clearance`, open floor.
  void Step(engine::Duration dt, engine::Timestamp now,
            const ClearanceField& clearance = {});

  // The contact of the last step: the base pushed against the geometry
  // and stalled, or something (a person walking) pressed into it. Since
  // when (the end of the step it began in); nullopt while free. A real
  // base reports it as its motors' stall or its bumper.
  const std::optional<engine::Timestamp>& stalled_since() const {
    return stalled_since_;
  }
  // Contacts begun since construction.
  uint64_t contacts() const { return contacts_; }

  // Ground truth: never for the navigation engine.
  const PlanarPose& world_from_body() const { return world_from_body_; }
  const PlanarPose& odom_from_body() const { return odom_from_body_; }
  // The wheel velocities the motors run at now (after limits and ramps).
  double linear_mps() const { return linear_mps_; }
  double angular_radps() const { return angular_radps_; }
  // What odometry measured over the last step.
  double odom_linear_mps() const { return odom_linear_mps_; }
  double odom_angular_radps() const { return odom_angular_radps_; }
  const RobotOptions& options() const { return options_; }

 private:
  RobotOptions options_;
  Random random_;
  PlanarPose world_from_body_;
  PlanarPose odom_from_body_;
  VelocityCommand target_;
  engine::Timestamp last_command_{};
  bool has_command_ = false;
  double linear_mps_ = 0.0;
  double angular_radps_ = 0.0;
  double odom_linear_mps_ = 0.0;
  double odom_angular_radps_ = 0.0;
  double left_scale_ = 1.0;  // odometry's belief of each wheel's radius
  double right_scale_ = 1.0;
  std::optional<engine::Timestamp> stalled_since_;
  uint64_t contacts_ = 0;

  // The share in [0, 1] of the arc (`ds_m`, `dtheta_rad`) from the pose
  // that the disc drives without entering the geometry.
  double FreeShare(double ds_m, double dtheta_rad, double gap_m,
                   const ClearanceField& clearance) const;
  void SetContact(bool contact, engine::Timestamp now);
  std::atomic<bool> emergency_stop_{false};
};

// Moves `pose` along the arc of a wheel travel: forward `ds`, turning by
// `dtheta`, both in the body frame at the start (exact for constant wheel
// speeds over the step).
void IntegrateArc(double ds_m, double dtheta_rad, PlanarPose& pose);

}  // namespace ltnav::drivers::sim
