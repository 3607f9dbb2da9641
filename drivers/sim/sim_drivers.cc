#include "drivers/sim/sim_drivers.h"

#include <cmath>
#include <thread>

namespace ltnav::drivers::sim {

Pacer::Pacer(const Clock& wall, double real_time_factor, SleepFor sleep)
    : wall_(wall),
      real_time_factor_(real_time_factor),
      sleep_(std::move(sleep)) {
  LTNAV_CHECK(real_time_factor_ > 0.0)
      << "real_time_factor " << real_time_factor_;
  if (!sleep_)
    sleep_ = [](engine::Duration d) { std::this_thread::sleep_for(d); };
}

void Pacer::WaitUntil(engine::Timestamp sim_time) {
  if (!anchored_) {
    anchored_ = true;
    wall_origin_ = wall_.Now();
    sim_origin_ = sim_time;
    return;
  }
  const engine::Timestamp due =
      wall_origin_ +
      engine::FromSeconds(engine::ToSeconds(sim_time - sim_origin_) /
                          real_time_factor_);
  const engine::Timestamp wall_now = wall_.Now();
  if (due > wall_now) sleep_(due - wall_now);
}

engine::Status AwaitFrame(Simulator& simulator, Pacer* pacer,
                          engine::Duration timeout) {
  if (simulator.next_frame_time() - simulator.now() <= timeout) {
    return engine::OkStatus();
  }
  simulator.AdvanceTo(simulator.now() + timeout);
  if (pacer != nullptr) pacer->WaitUntil(simulator.now());
  return engine::Error{engine::ErrorCode::kDeadlineExceeded,
                       "no simulated frame within the timeout", ""};
}

engine::Result<engine::Observation> SimCamera::Next(engine::Duration timeout) {
  if (engine::Status due = AwaitFrame(simulator_, pacer_, timeout); !due) {
    return due.error();
  }
  engine::Observation observation;
  simulator_.CaptureFrame(observation, truth_);
  if (pacer_ != nullptr) pacer_->WaitUntil(observation.stamp);
  return observation;
}

engine::Status SimBase::Send(const VelocityCommand& command) {
  if (!std::isfinite(command.linear_mps)) {
    return engine::InvalidArgument("linear_mps must be finite", "/linear_mps");
  }
  if (!std::isfinite(command.angular_radps)) {
    return engine::InvalidArgument("angular_radps must be finite",
                                   "/angular_radps");
  }
  if (simulator_.robot().emergency_stopped()) {
    return engine::FailedPrecondition("emergency stop is latched");
  }
  simulator_.robot().Command(command, simulator_.now());
  return engine::OkStatus();
}

engine::Result<Odometry> SimBase::ReadOdometry() {
  const DiffDriveRobot& robot = simulator_.robot();
  Odometry odometry;
  odometry.stamp = simulator_.now();
  odometry.odom_from_body = robot.odom_from_body();
  odometry.linear_mps = robot.odom_linear_mps();
  odometry.angular_radps = robot.odom_angular_radps();
  odometry.stalled_since = robot.stalled_since();
  return odometry;
}

}  // namespace ltnav::drivers::sim
