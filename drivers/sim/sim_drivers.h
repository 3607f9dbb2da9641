#pragma once

// The simulator behind the driver interfaces: a camera source, a robot base
// and a compass over one Simulator, so that the server cannot tell it from
// hardware. Time is simulated; a Pacer ties it to a wall clock for the
// server, and without one experiments run as fast as the CPU allows.

#include <functional>

#include "drivers/base.h"
#include "drivers/camera.h"
#include "drivers/clock.h"
#include "drivers/compass.h"
#include "drivers/sim/simulator.h"

namespace ltnav::drivers::sim {

// Holds simulated time back to `real_time_factor` simulated seconds per wall
// second. The first WaitUntil() anchors the two clocks. Thread-compatible;
// holds `wall` by reference (it must outlive the pacer).
class Pacer {
 public:
  using SleepFor = std::function<void(engine::Duration)>;

  // `sleep` defaults to std::this_thread::sleep_for; tests inject a fake
  // that advances a ManualClock.
  Pacer(const Clock& wall, double real_time_factor, SleepFor sleep = {});

  // Returns once the wall clock has reached the moment of `sim_time`.
  void WaitUntil(engine::Timestamp sim_time);

 private:
  const Clock& wall_;
  double real_time_factor_;
  SleepFor sleep_;
  bool anchored_ = false;
  engine::Timestamp wall_origin_{};
  engine::Timestamp sim_origin_{};
};

// The deadline of a camera that takes the simulator's frames (SimCamera,
// RenderedCamera), the first step of its Next(timeout): OK when the next
// frame is at most `timeout` away (the caller then takes it with
// Simulator::CaptureFrame and paces to its stamp once it is ready);
// otherwise advances the simulation by `timeout`, holds it to `pacer` (may
// be null) and returns kDeadlineExceeded, as a real camera that waited
// that long for nothing would.
engine::Status AwaitFrame(Simulator& simulator, Pacer* pacer,
                          engine::Duration timeout);

// Robot-loop only. Holds `simulator` (and `pacer`, may be null) by
// reference; both must outlive it.
class SimCamera final : public CameraSource {
 public:
  explicit SimCamera(Simulator& simulator, Pacer* pacer = nullptr)
      : simulator_(simulator), pacer_(pacer) {}

  // Advances the simulation to the next frame and takes it. When that frame
  // is more than `timeout` away, advances by `timeout` and returns
  // kDeadlineExceeded.
  engine::Result<engine::Observation> Next(engine::Duration timeout) override;
  double rate_hz() const override {
    return simulator_.options().camera.rate_hz;
  }

  // Ground truth of the last frame returned: for tests and the dashboard.
  const FrameTruth& last_truth() const { return truth_; }

 private:
  Simulator& simulator_;
  Pacer* pacer_;
  FrameTruth truth_;
};

// Robot-loop only, except EmergencyStop(), which is thread-safe. Holds
// `simulator` by reference.
class SimBase final : public RobotBase {
 public:
  explicit SimBase(Simulator& simulator) : simulator_(simulator) {}

  engine::Status Send(const VelocityCommand& command) override;
  engine::Result<Odometry> ReadOdometry() override;
  void EmergencyStop() override { simulator_.robot().SetEmergencyStop(true); }
  void ReleaseEmergencyStop() override {
    simulator_.robot().SetEmergencyStop(false);
  }

 private:
  Simulator& simulator_;
};

// Robot-loop only. Holds `simulator` by reference.
class SimCompass final : public Compass {
 public:
  explicit SimCompass(Simulator& simulator) : simulator_(simulator) {}
  engine::Result<CompassReading> Read() override {
    return simulator_.ReadCompass();
  }

 private:
  Simulator& simulator_;
};

}  // namespace ltnav::drivers::sim
