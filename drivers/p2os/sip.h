#pragma once

// ARCOS standard server information packets (SIPs): odometry, wheel speeds,
// battery, stall and motor state, sent by the robot every cycle (~100 ms).
// Pure parsing; no I/O.

#include <cstdint>
#include <optional>
#include <span>

namespace ltnav::drivers::p2os {

// Per-model conversion factors (p2os robot_params; these are the P3-DX's).
struct RobotParams {
  double angle_conv_rad = 0.001534;  // SIP th units -> rad (4096 per turn)
  double dist_conv_mm = 1.0;         // SIP x/y units -> mm
  double vel_conv_mmps = 1.0;        // SIP wheel velocity units -> mm/s
  // Wheel speed difference (mm/s) -> turn rate: ω = (r − l) · diff_conv / 2
  // (p2os's P3-DX value; 0.0056 ≈ 2 / a 357 mm wheel base).
  double diff_conv = 0.0056;
  double max_speed_mps = 0.75;                     // |VEL| clamp
  double max_yaw_rate_radps = 1.7453292519943295;  // 100 °/s, |RVEL| clamp
};

struct StandardSip {
  bool moving = false;   // type 0x33 (moving) vs 0x32 (stopped)
  uint16_t x_raw = 0;    // 15 bits, wraps
  uint16_t y_raw = 0;    // 15 bits, wraps
  double yaw_rad = 0.0;  // robot heading from its own odometry
  double left_wheel_mps = 0.0;
  double right_wheel_mps = 0.0;
  double battery_v = 0.0;
  bool left_stall = false;
  bool right_stall = false;
  bool motors_enabled = false;
};

// True for the payload type bytes of a standard SIP (0x30..0x34).
bool IsStandardSip(std::span<const uint8_t> payload);

// Parses a standard SIP payload (type byte first, checksum already removed).
// nullopt when it is not one or is too short for its own sonar count.
std::optional<StandardSip> ParseStandardSip(std::span<const uint8_t> payload,
                                            const RobotParams& params);

// Integrates the wrapping 15-bit SIP positions into a pose in the odometry
// frame (the robot's pose at connection). Thread-compatible.
class OdometryTracker {
 public:
  struct Pose {
    double x_m = 0.0;
    double y_m = 0.0;
    double yaw_rad = 0.0;
  };

  void Reset() {
    started_ = false;
    pose_ = {};
  }
  const Pose& Update(const StandardSip& sip, const RobotParams& params);
  const Pose& pose() const { return pose_; }

 private:
  bool started_ = false;
  uint16_t last_x_ = 0;
  uint16_t last_y_ = 0;
  double yaw0_rad_ = 0.0;
  Pose pose_;
};

}  // namespace ltnav::drivers::p2os
