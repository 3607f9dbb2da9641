#pragma once

// The simulator: one world, one robot, one camera (and optionally a compass)
// on deterministic fixed-step simulated time. The same world, options and
// seed give the same run bit for bit. Ground truth (the true pose, which
// landmark each detection is) lives here and in FrameTruth, never in the
// engine::Observation the navigation engine consumes.

#include <chrono>
#include <cstdint>
#include <string>

#include "drivers/base.h"
#include "drivers/compass.h"
#include "drivers/sim/omni_camera.h"
#include "drivers/sim/people.h"
#include "drivers/sim/random.h"
#include "drivers/sim/robot.h"
#include "drivers/sim/world.h"
#include "engine/common/observation.h"
#include "engine/common/result.h"
#include "engine/common/time.h"

namespace ltnav::drivers::sim {

// A compass/IMU yaw with a constant bias, a random-walk drift and noise.
struct CompassOptions {
  bool enabled = false;
  double bias_stddev_rad = engine::DegToRad(2.0);
  double drift_rad_per_sqrt_s = engine::DegToRad(0.05);
  double noise_stddev_rad = engine::DegToRad(0.5);
};

struct SimulatorOptions {
  RobotOptions robot;
  OmniCameraOptions camera;
  CompassOptions compass;
  // How the world's people (moving objects) meet the robot.
  PeopleOptions people;
  engine::Duration physics_step = std::chrono::milliseconds(10);

  // Errors name the field ("/robot/...", "/camera/...", "/physics_step_s",
  // "/compass/noise_stddev_rad").
  engine::Status Validate() const;
};

// Robot-loop only (DiffDriveRobot::SetEmergencyStop is the one exception).
// Holds `world` by reference: the world must outlive the simulator.
class Simulator {
 public:
  Simulator(const World& world, const SimulatorOptions& options, uint64_t seed);
  Simulator(const Simulator&) = delete;
  Simulator& operator=(const Simulator&) = delete;

  // Simulated time, from 0 at construction.
  engine::Timestamp now() const { return now_; }
  // When the camera takes its next frame.
  engine::Timestamp next_frame_time() const { return next_frame_; }

  // Runs physics steps while the next step ends at or before `until`. Each
  // step moves the people first (they give way to the robot where it stands
  // at the step's start, PeopleOptions), then the robot, which stops at the
  // world's solids and at the people where they are at the end of the step
  // (DiffDriveRobot::Step).
  void AdvanceTo(engine::Timestamp until);

  // Advances to the next frame time and takes the frame: the observation
  // for the engine, the truth for tests, the dashboard and scoring.
  void CaptureFrame(engine::Observation& observation, FrameTruth& truth);

  // A compass reading at the current time; kUnavailable when disabled.
  engine::Result<CompassReading> ReadCompass();

  DiffDriveRobot& robot() { return robot_; }
  const DiffDriveRobot& robot() const { return robot_; }
  const OmniCameraModel& camera() const { return camera_; }
  // Where the world's moving objects are now.
  const People& people() const { return people_; }
  const World& world() const { return world_; }
  const SimulatorOptions& options() const { return options_; }
  uint64_t seed() const { return seed_; }
  engine::Duration frame_period() const { return frame_period_; }

 private:
  const World& world_;
  SimulatorOptions options_;
  uint64_t seed_;
  DiffDriveRobot robot_;
  OmniCameraModel camera_;
  People people_;
  Random camera_random_;
  Random compass_random_;
  engine::Duration frame_period_;
  engine::Timestamp now_{};
  engine::Timestamp next_frame_{};
  double compass_bias_rad_ = 0.0;
  engine::Timestamp compass_time_{};
};

}  // namespace ltnav::drivers::sim
