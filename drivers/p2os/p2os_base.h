#pragma once

// A Pioneer robot base (P2OS/ARCOS firmware) over a serial line, on
// Boost.Asio's serial port. Safe by default:
//  - a velocity not renewed within `command_timeout` becomes zero velocity
//    sent to the robot (never "keep the last speed");
//  - a robot whose SIPs stop for `sip_stale` is sent zero velocity at once
//    (it may still hear us); silent for `sip_timeout`, it gets a STOP and the
//    line is closed and reopened;
//  - serial loss or a silent robot stops the motors, reports the state and
//    reconnects with exponential back-off; a request made before the fault
//    never resumes on the new link (the next SetVelocity() does);
//  - an emergency stop latches (ESTOP sent, zero velocity) until released;
//  - Stop() and the destructor send STOP, then CLOSE, before closing.
// Thread-safe: every public method may be called from any thread. The
// driver owns one io thread between Start() and Stop().

#include <chrono>
#include <memory>
#include <string>

#include "drivers/base.h"
#include "drivers/clock.h"
#include "drivers/p2os/sip.h"
#include "engine/common/result.h"

namespace ltnav::drivers::p2os {

struct P2osOptions {
  std::string device = "/dev/ttyS0";
  unsigned baud = 9600;
  RobotParams params;
  std::chrono::milliseconds command_timeout{500};  // deadman on SetVelocity
  std::chrono::milliseconds cycle{100};            // driver tick
  std::chrono::milliseconds refresh{500};  // resend an unchanged command
  std::chrono::milliseconds pulse{1000};   // keep-alive when nothing else sent
  std::chrono::milliseconds sync_step{200};       // wait for each SYNC echo
  std::chrono::milliseconds sync_timeout{3000};   // whole handshake
  std::chrono::milliseconds sip_stale{250};       // no SIP -> zero velocity
  std::chrono::milliseconds sip_timeout{1000};    // robot silent -> lost
  std::chrono::milliseconds reconnect_min{250};   // first back-off
  std::chrono::milliseconds reconnect_max{4000};  // back-off ceiling

  // Names the field, value and rule.
  engine::Status Validate() const;
};

enum class P2osState {
  kDisconnected,  // no serial line (waiting to retry)
  kSyncing,       // handshake in progress
  kConnected,     // SIPs arriving, commands flowing
  kStopped,       // Stop() was called
};
const char* P2osStateName(P2osState state);

struct P2osStatus {
  P2osState state = P2osState::kDisconnected;
  bool unresponsive = false;  // connected, but no SIP for sip_stale
  bool estopped = false;
  std::string robot_name, robot_type, robot_subtype;  // from SYNC2
  OdometryTracker::Pose pose;      // odometry frame = pose at connection
  engine::Timestamp pose_stamp{};  // when the last SIP arrived
  double linear_mps = 0.0;         // measured, from the wheel speeds
  double angular_radps = 0.0;      // measured, from the wheel speeds
  double battery_v = 0.0;
  bool left_stall = false, right_stall = false, motors_enabled = false;
  // Since the SIP that first reported a stall bit of the current stall
  // (Odometry::stalled_since); nullopt while neither wheel stalls.
  std::optional<engine::Timestamp> stalled_since;
  double commanded_linear_mps = 0.0;  // what was last sent to the robot
  double commanded_angular_radps = 0.0;
  uint64_t sips = 0, bad_checksums = 0, skipped_bytes = 0;
  uint64_t connects = 0;          // successful handshakes
  uint64_t open_attempts = 0;     // times the port was opened (or tried)
  uint64_t command_timeouts = 0;  // deadman firings
  std::string last_error;
};

class P2osBase final : public RobotBase {
 public:
  // `clock` stamps odometry and must outlive the driver.
  P2osBase(const P2osOptions& options, const Clock& clock);
  ~P2osBase() override;  // Stop()
  P2osBase(const P2osBase&) = delete;
  P2osBase& operator=(const P2osBase&) = delete;

  // Starts the io thread, which opens the port and keeps it connected.
  void Start();
  // Sends STOP and CLOSE (when connected), closes the port, joins. Idempotent.
  void Stop();

  // Requests a body velocity (forward m/s, counter-clockwise rad/s), clamped
  // to the robot's limits. Must be renewed within command_timeout.
  void SetVelocity(double linear_mps, double angular_radps);
  // Latches: ESTOP now, zero velocity until ReleaseEmergencyStop().
  void EmergencyStop() override;
  void ReleaseEmergencyStop() override;

  // RobotBase: kInvalidArgument for a non-finite command,
  // kFailedPrecondition while the e-stop is latched or the robot is not
  // connected (the command is dropped: motion needs a live robot).
  engine::Status Send(const VelocityCommand& command) override;
  // kUnavailable until the first SIP of the current connection.
  engine::Result<Odometry> ReadOdometry() override;

  P2osStatus status() const;
  // RobotBase: the link, and the battery voltage of the last SIP.
  BaseHealth health() const override;

  struct Impl;  // opaque, defined in p2os_base.cc

 private:
  std::shared_ptr<Impl> impl_;
};

}  // namespace ltnav::drivers::p2os
