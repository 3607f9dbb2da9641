#include "server/runtime/robot_loop.h"

#include <nlohmann/json.hpp>

namespace ltnav::server::runtime {
namespace {

using drivers::VelocityCommand;

// Smoothing of the measured loop rate (exponential, per iteration).
constexpr double kRateSmoothing = 0.2;

nlohmann::json PoseJson(const drivers::PlanarPose& p) {
  return {{"x_m", p.x_m}, {"y_m", p.y_m}, {"yaw_rad", p.yaw_rad}};
}

}  // namespace

const char* LoopModeName(LoopMode mode) {
  switch (mode) {
    case LoopMode::kIdle:
      return "idle";
    case LoopMode::kTeleop:
      return "teleop";
    case LoopMode::kEStopped:
      return "e-stopped";
    case LoopMode::kFault:
      return "fault";
  }
  return "fault";
}

RobotLoop::RobotLoop(drivers::CameraSource& camera, drivers::RobotBase& base,
                     TelemetryHub& hub, const drivers::Clock& wall,
                     const Options& options, TruthFn truth)
    : camera_(camera), base_(base), hub_(hub), wall_(wall), options_(options),
      truth_(std::move(truth)), commands_(options.command_queue) {}

RobotLoop::~RobotLoop() { Stop(); }

void RobotLoop::Start() {
  if (thread_.joinable()) return;
  thread_ = std::jthread([this](std::stop_token stop) { Run(stop); });
}

void RobotLoop::Stop() {
  if (!thread_.joinable()) return;
  thread_.request_stop();
  thread_.join();
}

bool RobotLoop::Post(const LoopCommand& command) {
  if (command.kind == LoopCommand::Kind::kEmergencyStop) {
    // Safety first: the latch holds even when the queue is full, and the
    // base stops at once (EmergencyStop is the base's thread-safe method).
    estop_latched_ = true;
    base_.EmergencyStop();
  }
  if (!commands_.TryPush(command)) return command.kind == LoopCommand::Kind::kEmergencyStop;
  if (command.kind == LoopCommand::Kind::kRelease) estop_latched_ = false;
  return true;
}

LoopStatus RobotLoop::status() const {
  std::lock_guard<std::mutex> lock(mu_);
  return status_;
}

void RobotLoop::Apply(const LoopCommand& command, engine::Timestamp now) {
  switch (command.kind) {
    case LoopCommand::Kind::kTeleop:
      if (estopped_) return;  // the API already answered 409
      teleop_ = command.velocity;
      teleop_stamp_ = now;
      return;
    case LoopCommand::Kind::kEmergencyStop:
      estopped_ = true;
      teleop_.reset();
      return;
    case LoopCommand::Kind::kRelease:
      estopped_ = false;
      teleop_.reset();  // motion from before the e-stop never resumes
      base_.ReleaseEmergencyStop();
      return;
  }
}

void RobotLoop::Run(std::stop_token stop) {
  const double period_s = 1.0 / camera_.rate_hz();
  while (!stop.stop_requested()) {
    engine::Result<engine::Observation> frame = camera_.Next(options_.frame_timeout);
    const engine::Timestamp now = wall_.Now();
    while (std::optional<LoopCommand> command = commands_.TryPop()) {
      Apply(*command, now);
    }
    if (teleop_ && now - teleop_stamp_ > options_.teleop_timeout) teleop_.reset();
    // An e-stop whose command did not fit the queue still holds.
    if (estop_latched_ && !estopped_) {
      estopped_ = true;
      teleop_.reset();
    }

    // No frame, no motion: the camera is the loop's heartbeat.
    const VelocityCommand motion =
        frame.has_value() && teleop_ && !estopped_ ? *teleop_ : VelocityCommand::Stop();
    const engine::Status sent = estopped_ ? engine::Status() : base_.Send(motion);
    engine::Result<drivers::Odometry> odometry = base_.ReadOdometry();

    {
      std::lock_guard<std::mutex> lock(mu_);
      if (frame.has_value()) {
        ++status_.frames;
        status_.landmarks = static_cast<int>(frame->landmarks.size());
      } else {
        if (frame.error().code == engine::ErrorCode::kDeadlineExceeded) {
          ++status_.frame_timeouts;
        } else {
          ++status_.camera_errors;
        }
        status_.last_error = "camera: " + frame.error().message;
      }
      if (!sent) status_.last_error = "base: " + sent.error().message;
      status_.mode = estopped_                           ? LoopMode::kEStopped
                     : !frame.has_value()                ? LoopMode::kFault
                     : teleop_                           ? LoopMode::kTeleop
                                                         : LoopMode::kIdle;
      status_.commanded = estopped_ ? VelocityCommand::Stop() : motion;
      status_.odometry = odometry.has_value()
                             ? std::optional<drivers::Odometry>(*odometry)
                             : std::nullopt;
      if (truth_) status_.truth = truth_();
      if (last_iteration_ != engine::Timestamp{}) {
        const double dt = engine::ToSeconds(now - last_iteration_);
        if (dt > 0.0) {
          status_.loop_rate_hz = status_.loop_rate_hz == 0.0
                                     ? 1.0 / dt
                                     : (1 - kRateSmoothing) * status_.loop_rate_hz +
                                           kRateSmoothing / dt;
        }
        if (dt > 1.5 * period_s) ++status_.overruns;
      }
    }
    last_iteration_ = now;
    PublishTelemetry(now);
    if (!frame.has_value() && frame.error().code != engine::ErrorCode::kDeadlineExceeded) {
      // A failed or ended camera answers at once: wait a frame period rather
      // than spin (the robot is already held at zero).
      std::this_thread::sleep_for(std::chrono::duration<double>(period_s));
    }
  }
  (void)base_.Send(VelocityCommand::Stop());  // the last word is "stop"
}

void RobotLoop::PublishTelemetry(engine::Timestamp now) {
  const LoopStatus s = status();
  nlohmann::json j = {
      {"type", "telemetry"},
      {"t_s", engine::ToSeconds(now.time_since_epoch())},
      {"mode", LoopModeName(s.mode)},
      {"frames", s.frames},
      {"landmarks", s.landmarks},
      {"loop_rate_hz", s.loop_rate_hz},
      {"commanded", {{"linear_mps", s.commanded.linear_mps},
                     {"angular_radps", s.commanded.angular_radps}}}};
  if (s.odometry) j["odometry"] = PoseJson(s.odometry->odom_from_body);
  hub_.Publish(std::make_shared<const StreamMessage>(
      StreamMessage{"telemetry", j.dump()}));
  if (s.truth) {
    const nlohmann::json truth = {{"type", "truth"},
                                  {"t_s", engine::ToSeconds(now.time_since_epoch())},
                                  {"world_from_body", PoseJson(*s.truth)}};
    hub_.Publish(std::make_shared<const StreamMessage>(
        StreamMessage{"truth", truth.dump()}));
  }
}

}  // namespace ltnav::server::runtime
