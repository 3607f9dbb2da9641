#pragma once

// A generic velocity base over UDP, for robots that are not Pioneers: a
// cmd_vel-style text datagram to the robot at 10 Hz, odometry datagrams back.
// The wire format (drivers/README.md):
//   to the robot:   "CMDVEL <seq> <linear_mps> <angular_radps>\n"
//   from the robot: "ODOM <seq> <x_m> <y_m> <yaw_rad> <linear_mps>
//   <angular_radps>\n"
// <seq> counts up from 1; numbers are decimal, '.' as separator. Safe by
// default: a velocity not renewed within `command_timeout` is sent as zero,
// an emergency stop latches zero until released, Stop() sends zero last.
// Thread-safe; owns one io thread between Start() and Stop().

#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "drivers/base.h"
#include "drivers/clock.h"
#include "engine/common/result.h"

namespace ltnav::drivers::udp {

struct UdpBaseOptions {
  std::string host = "127.0.0.1";  // IP literal of the robot
  int port = 0;
  std::chrono::milliseconds command_timeout{500};
  std::chrono::milliseconds period{100};             // one CMDVEL per period
  std::chrono::milliseconds odometry_timeout{1000};  // no ODOM -> stale
  double max_speed_mps = 0.75;
  double max_yaw_rate_radps = 1.7453292519943295;  // 100 °/s

  engine::Status Validate() const;
};

// "CMDVEL 7 0.200000 -0.100000\n"
std::string FormatCmdVel(uint64_t seq, double linear_mps, double angular_radps);

struct UdpOdometry {
  uint64_t seq = 0;
  double x_m = 0, y_m = 0, yaw_rad = 0, linear_mps = 0, angular_radps = 0;
};
// Parses one ODOM datagram; nullopt for anything else or a non-finite value.
std::optional<UdpOdometry> ParseOdom(const std::string& datagram);

struct UdpBaseStatus {
  bool estopped = false;
  double commanded_linear_mps = 0.0;  // last sent
  double commanded_angular_radps = 0.0;
  uint64_t sent = 0;
  uint64_t command_timeouts = 0;
  uint64_t bad_datagrams = 0;
  uint64_t odometry_datagrams = 0;      // ODOMs from the robot since start-up
  std::optional<UdpOdometry> odometry;  // latest, while fresh
  engine::Timestamp odometry_stamp{};
  std::string last_error;
};

class UdpBase final : public RobotBase {
 public:
  // `clock` stamps odometry and must outlive the driver.
  UdpBase(const UdpBaseOptions& options, const Clock& clock);
  ~UdpBase() override;  // Stop()
  UdpBase(const UdpBase&) = delete;
  UdpBase& operator=(const UdpBase&) = delete;

  // Opens the socket; kInvalidArgument for a bad address.
  engine::Status Start();
  void Stop();

  void SetVelocity(double linear_mps, double angular_radps);
  void EmergencyStop() override;
  void ReleaseEmergencyStop() override;

  // RobotBase: kInvalidArgument for a non-finite command,
  // kFailedPrecondition while the e-stop is latched.
  engine::Status Send(const VelocityCommand& command) override;
  // The latest ODOM; kUnavailable when none arrived within odometry_timeout.
  engine::Result<Odometry> ReadOdometry() override;

  UdpBaseStatus status() const;
  // RobotBase: connected while ODOMs arrive, never_connected before the
  // first, unresponsive once they stopped for odometry_timeout.
  BaseHealth health() const override;

  struct Impl;

 private:
  std::shared_ptr<Impl> impl_;
};

}  // namespace ltnav::drivers::udp
