#pragma once

// The robot loop (server/README.md): one thread owns the camera and the
// robot base, runs at the camera's rate and never waits on anyone but the
// camera. Commands from the API arrive through a bounded queue; telemetry
// leaves through the hub. Safety: no camera frame within `frame_timeout`
// → zero velocity; a teleop command not renewed within `teleop_timeout`
// → zero velocity; an e-stop latches until released; Stop() sends zero last.
// A fault (no camera frame, or a base that cannot drive: never linked,
// unplugged, silent) holds zero and pauses a running repeat; after it
// clears nothing moves until the operator resumes (or sends new teleop).
// Teaching and repeating run here too: a Teacher fed by every
// frame while the operator drives by teleop, and by the base's wheel
// odometry whenever the base reports it (RobotBase::ReadOdometry: the
// simulated base's noisy odometry, a P2OS base's, a UDP base's ODOM; never
// the simulator's true pose, which is for status only); a Repeater that
// drives the base, fed the same odometry and the base's stall (held, it
// backs off, and held again it ends the repeat blocked); see navigation.h
// for what goes in and out. Thread-safe: Post() and status() from any
// thread; the rest is the loop's.

#include <atomic>
#include <deque>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <thread>
#include <variant>
#include <vector>

#include "drivers/base.h"
#include "drivers/camera.h"
#include "drivers/clock.h"
#include "engine/common/thread_annotations.h"
#include "engine/geometry/bearing.h"
#include "server/runtime/bounded_queue.h"
#include "server/runtime/navigation.h"
#include "server/runtime/telemetry_hub.h"

namespace ltnav::server::runtime {

// What the API and the operations post to the loop, one payload type per
// kind. A command for an operation names it; the loop ignores (or answers
// refused) a command for an operation it is not running.
namespace loop_command {

struct Teleop {
  drivers::VelocityCommand velocity;
};
struct EmergencyStop {};
struct Release {};
struct StartTeach {
  std::shared_ptr<const TeachRequest> request;  // names its operation
};
// Finish and hand the map out (loop_event::TeachFinished).
struct FinishTeach {
  int64_t operation_id = 0;
};
struct CancelTeach {
  int64_t operation_id = 0;
};
struct StartRepeat {
  std::shared_ptr<const RepeatRequest> request;  // names its operation
};
struct PauseRepeat {};
struct ResumeRepeat {};
// Ends with RepeatOutcome::kAborted.
struct StopRepeat {
  int64_t operation_id = 0;
};

}  // namespace loop_command

using LoopCommand =
    std::variant<loop_command::Teleop, loop_command::EmergencyStop,
                 loop_command::Release, loop_command::StartTeach,
                 loop_command::FinishTeach, loop_command::CancelTeach,
                 loop_command::StartRepeat, loop_command::PauseRepeat,
                 loop_command::ResumeRepeat, loop_command::StopRepeat>;

// e-stop overrides everything; a camera failure is a fault; then teaching,
// repeating (paused, or searching when the repeater is lost), teleop, idle.
enum class LoopMode {
  kIdle,
  kTeleop,
  kTeaching,
  kRepeating,
  kSearching,
  kPaused,
  kEStopped,
  kFault
};
const char* LoopModeName(LoopMode mode);

// The window of LoopStatus::recent_overruns.
inline constexpr engine::Duration kOverrunWindow = std::chrono::seconds(10);

// Teach or repeat state, for status and telemetry.
struct NavigationStatus {
  int64_t operation_id = 0;
  bool teaching = false;
  int64_t route_id = 0;  // repeat only; 0 while teaching
  std::string route_name;
  int viewframe = 0;  // teaching: the last added; repeat: the target
  int viewframe_count = 0;
  int step = 0;  // repeat: viewframes reached
  int64_t memory_bytes = 0;
  double delta_t = 0.0;
  int matches = 0;
  // The last repeat tick; its `used` is moved to `used` below.
  std::optional<engine::RepeatTelemetry> repeat;
  // The landmarks Z∞ used in the last frame: against the last viewframe
  // while teaching, against the target while repeating.
  std::vector<engine::UsedLandmark> used;
};

struct LoopStatus {
  LoopMode mode = LoopMode::kIdle;
  // Why the robot is held at zero by a fault ("camera: ...", "base: ..."),
  // empty while camera and base both work. A repeat running at the fault
  // is paused and stays paused until the operator resumes it; a stalled
  // base ("base: stalled: ...") holds nothing and pauses nothing: the
  // repeat's Repeater reacts to it.
  std::string fault;
  drivers::BaseHealth base;     // the base's link and battery, each iteration
  uint64_t frames = 0;          // camera frames handled
  uint64_t frame_timeouts = 0;  // no frame within frame_timeout (watchdog)
  uint64_t camera_errors = 0;   // the camera failed or ended
  uint64_t overruns = 0;        // iterations longer than a frame period
  // Overruns among the last iterations of the last kOverrunWindow (wall).
  uint64_t recent_overruns = 0;
  uint64_t recent_iterations = 0;
  // The loop's clock: when it started, last iterated and last had a frame
  // (the epoch before the first).
  engine::Timestamp started{};
  engine::Timestamp last_iteration{};
  engine::Timestamp last_frame{};
  double loop_rate_hz = 0.0;           // measured, smoothed
  int landmarks = 0;                   // in the last frame
  drivers::VelocityCommand commanded;  // last sent to the base
  std::optional<drivers::Odometry> odometry;
  std::optional<drivers::PlanarPose> truth;  // simulator only
  // The simulator's clock at the last frame, s (simulated robot only): it
  // runs sim_speed times the wall clock.
  std::optional<double> sim_time_s;
  std::string last_error;
  std::optional<NavigationStatus> navigation;  // while teaching or repeating
};

class RobotLoop {
 public:
  struct Options {
    engine::Duration frame_timeout = std::chrono::milliseconds(500);
    engine::Duration teleop_timeout = std::chrono::milliseconds(500);
    size_t command_queue = 64;
    // A repeat lost (searching) for this long gives up: outcome "lost".
    engine::Duration lost_give_up = std::chrono::seconds(60);
    // Every n-th repeat frame goes into the run log's trace, at most
    // trace_limit samples.
    int trace_every = 5;
    size_t trace_limit = 4000;
  };
  // Ground truth of the last frame, when the camera is simulated.
  using TruthFn = std::function<std::optional<drivers::PlanarPose>()>;

  // `camera`, `base`, `hub` and `wall` must outlive the loop.
  RobotLoop(drivers::CameraSource& camera, drivers::RobotBase& base,
            TelemetryHub& hub, const drivers::Clock& wall,
            const Options& options, TruthFn truth = {});
  ~RobotLoop();  // Stop()
  RobotLoop(const RobotLoop&) = delete;
  RobotLoop& operator=(const RobotLoop&) = delete;

  // Where teach and repeat results go; set before Start().
  void SetEventSink(LoopEventSink sink);
  void Start();
  // Ends the loop after its current frame and sends zero velocity. Idempotent.
  void Stop();

  // Queues a command; false when the queue is full (the caller answers 503).
  bool Post(const LoopCommand& command);
  // True from an accepted e-stop until an accepted release (the API's view,
  // ahead of the loop applying them).
  bool estop_latched() const { return estop_latched_.load(); }
  LoopStatus status() const LTNAV_EXCLUDES(mu_);
  uint64_t queue_refused() const { return commands_.refused(); }

 private:
  // What one iteration saw, filled in step by step (robot_loop.cc).
  struct Tick {
    engine::Result<engine::Observation> frame;  // or why there is none
    engine::Timestamp now;                      // the loop's clock
    drivers::BaseHealth base;
    std::optional<drivers::Odometry> odometry;
    std::string fault;  // empty without one
  };

  // The loop: one iteration per frame, each step below in this order
  // (robot_loop.cc says what each guarantees), then ShutDown().
  void Run(std::stop_token stop);
  Tick AwaitFrame();
  void ApplyCommands(engine::Timestamp now);
  void ExpireTeleop(engine::Timestamp now);
  void HoldLatchedEStop(engine::Timestamp now);
  std::optional<drivers::Odometry> ReadOdometry();
  void HoldOnFault(Tick& tick);
  std::optional<drivers::VelocityCommand> StepEngine(const Tick& tick);
  drivers::VelocityCommand ChooseMotion(
      const Tick& tick,
      const std::optional<drivers::VelocityCommand>& navigated) const;
  engine::Status SendMotion(const drivers::VelocityCommand& motion);
  void Report(const Tick& tick, const drivers::VelocityCommand& motion,
              const engine::Status& sent, double period_s);
  void UpdateStatus(const Tick& tick, LoopMode mode,
                    const drivers::VelocityCommand& motion,
                    const engine::Status& sent, double period_s)
      LTNAV_REQUIRES(mu_);
  void BackOffAfterCameraFailure(const Tick& tick, double period_s);
  void ShutDown();

  // One handler per command kind.
  void Apply(const LoopCommand& command, engine::Timestamp now);
  void On(const loop_command::Teleop& c, engine::Timestamp now);
  void On(const loop_command::EmergencyStop& c, engine::Timestamp now);
  void On(const loop_command::Release& c, engine::Timestamp now);
  void On(const loop_command::StartTeach& c, engine::Timestamp now);
  void On(const loop_command::FinishTeach& c, engine::Timestamp now);
  void On(const loop_command::CancelTeach& c, engine::Timestamp now);
  void On(const loop_command::StartRepeat& c, engine::Timestamp now);
  void On(const loop_command::PauseRepeat& c, engine::Timestamp now);
  void On(const loop_command::ResumeRepeat& c, engine::Timestamp now);
  void On(const loop_command::StopRepeat& c, engine::Timestamp now);
  // The stream (robot_loop_telemetry.cc).
  void CaptureBearings(const engine::Result<engine::Observation>& frame);
  void PublishTelemetry(engine::Timestamp now);
  void PublishEvent(const std::string& json);
  void Emit(int64_t operation_id, loop_event::Payload payload);
  // Teach/repeat per frame: the motion to send (nullopt: teleop decides).
  std::optional<drivers::VelocityCommand> Navigate(
      const engine::Observation& frame,
      const std::optional<drivers::Odometry>& odometry, engine::Timestamp now);
  void EndRepeat(RepeatOutcome outcome, engine::Timestamp now);
  void EndTeach();
  LoopMode ModeNow(bool have_frame, bool base_drivable) const;
  // Pauses a running repeat (for a fault or the e-stop) and says why.
  void PauseForFault(loop_event::RepeatPaused why);
  void UpdateNavigationStatus() LTNAV_REQUIRES(mu_);

  drivers::CameraSource& camera_;
  drivers::RobotBase& base_;
  TelemetryHub& hub_;
  const drivers::Clock& wall_;
  const Options options_;
  TruthFn truth_;
  BoundedQueue<LoopCommand> commands_;
  std::atomic<bool> estop_latched_{false};
  std::jthread thread_;

  // Loop thread only.
  bool estopped_ = false;
  std::optional<drivers::VelocityCommand> teleop_;
  engine::Timestamp teleop_stamp_{};
  engine::Timestamp last_iteration_{};
  LoopEventSink sink_;
  LoopMode last_mode_ = LoopMode::kIdle;
  bool fault_ = false;
  bool stalled_ = false;  // the base reported its wheels held last iteration
  struct Teach;
  struct Repeat;
  std::unique_ptr<Teach> teach_;
  std::unique_ptr<Repeat> repeat_;

  // Loop thread only: iteration stamps and whether each overran, within
  // kOverrunWindow.
  std::deque<std::pair<engine::Timestamp, bool>> iterations_;

  // Loop thread only: the last frame's landmark bearings (body frame), at
  // most kTelemetryBearings, for the telemetry.
  std::vector<engine::AzEl> bearings_;

  // Loop thread only: the simulator's clock at the last frame (simulated
  // robot only), for the stream messages and the trace.
  std::optional<double> sim_time_s_;

  mutable Mutex mu_;
  LoopStatus status_ LTNAV_GUARDED_BY(mu_);
};

}  // namespace ltnav::server::runtime
