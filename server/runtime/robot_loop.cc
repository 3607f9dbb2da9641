#include "server/runtime/robot_loop.h"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <utility>

#include "drivers/teach_odometry.h"
#include "engine/common/check.h"
#include "server/log.h"
#include "server/runtime/run_trace.h"
#include "server/runtime/stream_json.h"

namespace ltnav::server::runtime {
namespace {

using drivers::VelocityCommand;

// Smoothing of the measured loop rate (exponential, per iteration).
constexpr double kRateSmoothing = 0.2;

}  // namespace

const char* LoopModeName(LoopMode mode) {
  switch (mode) {
    case LoopMode::kIdle:
      return "idle";
    case LoopMode::kTeleop:
      return "teleop";
    case LoopMode::kTeaching:
      return "teaching";
    case LoopMode::kRepeating:
      return "repeating";
    case LoopMode::kSearching:
      return "searching";
    case LoopMode::kPaused:
      return "paused";
    case LoopMode::kEStopped:
      return "estopped";
    case LoopMode::kFault:
      return "fault";
  }
  return "fault";
}

// Loop thread only.
struct RobotLoop::Teach {
  std::shared_ptr<const TeachRequest> request;
  engine::Teacher teacher;
  std::optional<drivers::PlanarPose> odom_from_route;  // odometry at frame 1
  engine::TeachStep last;
};

// Loop thread only. The repeater holds *request->map by reference; the
// request (and so the map) lives as long as this.
struct RobotLoop::Repeat {
  Repeat(std::shared_ptr<const RepeatRequest> r, engine::Repeater rep)
      : request(std::move(r)), repeater(std::move(rep)) {}
  std::shared_ptr<const RepeatRequest> request;
  engine::Repeater repeater;
  bool paused = false;
  bool lost = false;
  bool searching = false;
  engine::Timestamp started{};
  engine::Timestamp lost_since{};
  std::optional<engine::RepeatTelemetry> last;
  int frames = 0;
  int switches = 0;
  int lost_frames = 0;
  int64_t matches_sum = 0;
  double distance_m = 0.0;  // by odometry
  std::optional<drivers::PlanarPose> last_odom;
  std::vector<TraceSample> trace;
};

RobotLoop::RobotLoop(drivers::CameraSource& camera, drivers::RobotBase& base,
                     TelemetryHub& hub, const drivers::Clock& wall,
                     const Options& options, TruthFn truth)
    : camera_(camera),
      base_(base),
      hub_(hub),
      wall_(wall),
      options_(options),
      truth_(std::move(truth)),
      commands_(options.command_queue) {}

RobotLoop::~RobotLoop() { Stop(); }

void RobotLoop::SetEventSink(LoopEventSink sink) {
  LTNAV_CHECK(!thread_.joinable()) << "SetEventSink after Start";
  sink_ = std::move(sink);
}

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
  const bool estop =
      std::holds_alternative<loop_command::EmergencyStop>(command);
  if (estop) {
    // Safety first: the latch holds even when the queue is full, and the
    // base stops at once (EmergencyStop is the base's thread-safe method).
    estop_latched_ = true;
    base_.EmergencyStop();
  }
  if (!commands_.TryPush(command)) return estop;
  if (std::holds_alternative<loop_command::Release>(command))
    estop_latched_ = false;
  return true;
}

LoopStatus RobotLoop::status() const {
  MutexLock lock(mu_);
  return status_;
}

void RobotLoop::Emit(int64_t operation_id, loop_event::Payload payload) {
  if (sink_) sink_(LoopEvent{operation_id, std::move(payload)});
}

namespace {

// A teach that ended without a map to save, for `reason`.
loop_event::TeachFailed TeachFailure(std::string reason) {
  return loop_event::TeachFailed{std::move(reason), /*server_stopped=*/false};
}

// The end of a repeat the robot would not start.
loop_event::RepeatEnded Refused(std::string reason) {
  loop_event::RepeatEnded e;
  e.outcome = RepeatOutcome::kRefused;
  e.reason = std::move(reason);
  return e;
}

// A loop event on the loop's clock.
std::string EventJson(const char* event, engine::Timestamp now,
                      nlohmann::json details) {
  return runtime::EventJson(event, engine::ToSeconds(now.time_since_epoch()),
                            std::move(details));
}

}  // namespace

void RobotLoop::Apply(const LoopCommand& command, engine::Timestamp now) {
  std::visit([&](const auto& c) { On(c, now); }, command);
}

void RobotLoop::On(const loop_command::Teleop& c, engine::Timestamp now) {
  if (estopped_) return;                    // the API already answered 409
  if (repeat_ && !repeat_->paused) return;  // the repeater drives
  teleop_ = c.velocity;
  teleop_stamp_ = now;
}

void RobotLoop::On(const loop_command::EmergencyStop&, engine::Timestamp) {
  estopped_ = true;
  teleop_.reset();
  PauseForFault(
      {.estop = true, .fault = {}});  // release never resumes motion by itself
}

void RobotLoop::On(const loop_command::Release&, engine::Timestamp) {
  estopped_ = false;
  teleop_.reset();  // motion from before the e-stop never resumes
  base_.ReleaseEmergencyStop();
}

void RobotLoop::On(const loop_command::StartTeach& c, engine::Timestamp) {
  const TeachRequest& request = *c.request;
  if (estopped_ || teach_ || repeat_) {
    Emit(request.operation_id,
         TeachFailure(estopped_ ? "emergency stop is latched"
                                : "the robot is busy"));
    return;
  }
  engine::Result<engine::Teacher> teacher =
      request.resume_from
          ? engine::Teacher::Resume(request.options, *request.resume_from,
                                    request.seed)
          : engine::Teacher::Create(request.options, request.seed);
  if (!teacher) {
    Emit(request.operation_id, TeachFailure(teacher.error().message));
    return;
  }
  teach_.reset(
      new Teach{c.request, std::move(teacher).value(), std::nullopt, {}});
}

void RobotLoop::On(const loop_command::FinishTeach& c, engine::Timestamp) {
  if (!teach_ || teach_->request->operation_id != c.operation_id) {
    Emit(c.operation_id, TeachFailure("no teach is running"));
    return;
  }
  EndTeach();
}

void RobotLoop::On(const loop_command::CancelTeach& c, engine::Timestamp) {
  if (teach_ && teach_->request->operation_id == c.operation_id) teach_.reset();
  Emit(c.operation_id, loop_event::TeachCancelled{});
}

void RobotLoop::On(const loop_command::StartRepeat& c, engine::Timestamp now) {
  const RepeatRequest& request = *c.request;
  const auto refuse = [&](std::string reason) {
    Emit(request.operation_id, Refused(std::move(reason)));
  };
  if (estopped_ || teach_ || repeat_) {
    refuse(estopped_ ? "emergency stop is latched" : "the robot is busy");
    return;
  }
  engine::Result<engine::Repeater> repeater =
      engine::Repeater::Create(*request.map, request.options, request.seed);
  if (!repeater) {
    refuse(repeater.error().message);
    return;
  }
  repeat_ = std::make_unique<Repeat>(c.request, std::move(repeater).value());
  repeat_->started = now;
  teleop_.reset();
  Emit(request.operation_id, loop_event::RepeatStarted{});
}

void RobotLoop::On(const loop_command::PauseRepeat&, engine::Timestamp) {
  if (repeat_) repeat_->paused = true;
}

void RobotLoop::On(const loop_command::ResumeRepeat&, engine::Timestamp) {
  if (repeat_ && !estopped_) {
    repeat_->paused = false;
    teleop_.reset();
  }
}

void RobotLoop::On(const loop_command::StopRepeat& c, engine::Timestamp now) {
  if (repeat_ && repeat_->request->operation_id == c.operation_id) {
    EndRepeat(RepeatOutcome::kAborted, now);
    return;
  }
  Emit(c.operation_id, Refused("no repeat is running"));
}

void RobotLoop::PauseForFault(loop_event::RepeatPaused why) {
  if (!repeat_ || repeat_->paused) return;
  repeat_->paused = true;
  Emit(repeat_->request->operation_id, std::move(why));
}

void RobotLoop::EndTeach() {
  const int64_t id = teach_->request->operation_id;
  engine::Result<engine::LtMap> map = teach_->teacher.Finish();
  teach_.reset();
  if (!map) {
    Emit(id, TeachFailure(map.error().message));
    return;
  }
  Emit(id, loop_event::TeachFinished{
               std::make_shared<engine::LtMap>(std::move(map).value())});
}

void RobotLoop::EndRepeat(RepeatOutcome outcome, engine::Timestamp now) {
  Repeat& r = *repeat_;
  const int64_t id = r.request->operation_id;
  loop_event::RepeatEnded e;
  e.outcome = outcome;
  e.viewframes_reached = r.last ? r.last->step : 0;
  e.viewframe_count = r.request->map->viewframe_count();
  e.metrics = {
      .duration_s = engine::ToSeconds(now - r.started),
      .frames = r.frames,
      .switches = r.switches,
      .lost_frames = r.lost_frames,
      .mean_matches =
          r.frames > 0 ? static_cast<double>(r.matches_sum) / r.frames : 0.0,
      .viewframes_reached = e.viewframes_reached,
      .viewframe_count = e.viewframe_count,
      .distance_m = r.distance_m};
  const std::string trace = EncodeTrace(r.trace);
  e.trace.assign(trace.begin(), trace.end());
  repeat_.reset();
  if (outcome == RepeatOutcome::kReached) {
    PublishEvent(EventJson(
        "goal_reached", now,
        {{"operation_id", id}, {"viewframes_reached", e.viewframes_reached}}));
  }
  Emit(id, std::move(e));
}

std::optional<VelocityCommand> RobotLoop::Navigate(
    const engine::Observation& frame,
    const std::optional<drivers::Odometry>& odometry, engine::Timestamp now) {
  if (teach_) {
    Teach& t = *teach_;
    std::optional<Eigen::Vector3d> position;
    // A resumed teach does not know where odometry's origin lies in the
    // route frame: its new viewframes carry no position.
    if (odometry && !t.request->resume_from) {
      const drivers::PlanarPose& p = odometry->odom_from_body;
      if (!t.odom_from_route) t.odom_from_route = p;
      const drivers::PlanarPose& o = *t.odom_from_route;
      const double c = std::cos(o.yaw_rad), s = std::sin(o.yaw_rad);
      const double dx = p.x_m - o.x_m, dy = p.y_m - o.y_m;
      position = Eigen::Vector3d(c * dx + s * dy, -s * dx + c * dy, 0.0);
    }
    // The base's wheel odometry, when it reports any (the simulated base's
    // noisy odometry with slip and wheel-radius error, a P2OS base's SIPs, a
    // UDP base's ODOM datagrams); never the simulator's true pose. The
    // Teacher uses only its changes, so a resumed teach gets it too. A
    // non-finite reading is left out rather than failing the teach.
    engine::Result<engine::TeachStep> step =
        t.teacher.Observe(frame, position, drivers::ToTeachOdometry(odometry));
    if (!step) {
      const int64_t id = t.request->operation_id;
      teach_.reset();
      Emit(id, TeachFailure("teach: " + step.error().message));
      return std::nullopt;
    }
    t.last = *step;
    if (step->viewframe_added) {
      PublishEvent(EventJson("viewframe_switch", now,
                             {{"operation_id", t.request->operation_id},
                              {"from", step->viewframe_count - 2},
                              {"to", step->viewframe_count - 1},
                              {"reason", "teach_added"}}));
      if (t.request->checkpoint) {
        // A copy per viewframe (every second or so), not per frame.
        Emit(t.request->operation_id,
             loop_event::TeachCheckpoint{
                 std::make_shared<engine::LtMap>(t.teacher.map()),
                 step->viewframe_count});
      }
    }
    return std::nullopt;
  }
  if (!repeat_) return std::nullopt;
  Repeat& r = *repeat_;
  if (odometry) {
    const drivers::PlanarPose& p = odometry->odom_from_body;
    if (r.last_odom)
      r.distance_m +=
          std::hypot(p.x_m - r.last_odom->x_m, p.y_m - r.last_odom->y_m);
    r.last_odom = p;
  }
  if (r.paused) return VelocityCommand::Stop();
  // The same wheel odometry: the Repeater turns its last rotation by the
  // wheels' yaw between estimates and coasts on it through a blind spell.
  // The base's stall too: held, the Repeater stops and waits, retries
  // gently, backs off when held again, and held once more it ends the
  // repeat blocked (RepeaterOptions::stall_yield).
  engine::Result<engine::RepeatTelemetry> tick =
      r.repeater.Step(frame, drivers::ToTeachOdometry(odometry),
                      drivers::StalledSince(odometry, frame.stamp));
  if (!tick) {
    LTNAV_LOG(kWarn, "loop") << "repeat: " << tick.error().message;
    EndRepeat(RepeatOutcome::kAborted, now);
    return VelocityCommand::Stop();
  }
  const engine::RepeatTelemetry& t = *tick;
  r.last = t;
  ++r.frames;
  r.matches_sum += t.matches;
  const int64_t id = r.request->operation_id;
  if (t.switched_from >= 0) {
    ++r.switches;
    PublishEvent(EventJson(
        "viewframe_switch", now,
        {{"operation_id", id},
         {"from", t.switched_from},
         {"to", t.viewframe},
         {"reason", std::string(engine::SwitchReasonName(t.switch_reason))}}));
  }
  // Lost: the repeater waits (kLost) or drives its search pattern
  // (kSearching) until the route is re-acquired or it gives up (kGaveUp).
  const bool lost = t.mode == engine::RepeatMode::kLost ||
                    t.mode == engine::RepeatMode::kSearching;
  if (lost) ++r.lost_frames;
  if (lost && !r.lost) {
    r.lost_since = now;
    PublishEvent(EventJson("lost", now,
                           {{"operation_id", id}, {"viewframe", t.viewframe}}));
  }
  if (t.searching && !r.searching) {
    PublishEvent(EventJson(
        "search", now,
        {{"operation_id", id}, {"state", "started"}, {"phase", "lying_8"}}));
  }
  if ((!lost && r.lost) || t.reacquired) {
    PublishEvent(EventJson("reacquired", now,
                           {{"operation_id", id}, {"viewframe", t.viewframe}}));
  }
  r.lost = lost;
  r.searching = t.searching;
  if (r.frames % std::max(1, options_.trace_every) == 1 &&
      r.trace.size() < options_.trace_limit) {
    TraceSample sample{{.t_s = engine::ToSeconds(now - r.started),
                        .sim_time_s = sim_time_s_,
                        .odometry = r.last_odom,
                        .truth = truth_ ? truth_() : std::nullopt},
                       t};
    // Not stored: free the copy (up to trace_limit rows stay in memory).
    std::vector<engine::UsedLandmark>().swap(sample.telemetry.used);
    r.trace.push_back(std::move(sample));
  }
  if (t.mode == engine::RepeatMode::kGoalReached) {
    EndRepeat(RepeatOutcome::kReached, now);
    return VelocityCommand::Stop();
  }
  if (t.mode == engine::RepeatMode::kBlocked) {
    EndRepeat(RepeatOutcome::kBlocked, now);
    return VelocityCommand::Stop();
  }
  if (t.mode == engine::RepeatMode::kGaveUp ||
      (lost && now - r.lost_since > options_.lost_give_up)) {
    EndRepeat(RepeatOutcome::kLost, now);
    return VelocityCommand::Stop();
  }
  return VelocityCommand{t.command.linear_mps, t.command.angular_radps};
}

LoopMode RobotLoop::ModeNow(bool have_frame, bool base_drivable) const {
  if (estopped_) return LoopMode::kEStopped;
  if (!have_frame || !base_drivable) return LoopMode::kFault;
  if (teach_) return LoopMode::kTeaching;
  if (repeat_) {
    if (repeat_->paused) return LoopMode::kPaused;
    return repeat_->lost ? LoopMode::kSearching : LoopMode::kRepeating;
  }
  return teleop_ ? LoopMode::kTeleop : LoopMode::kIdle;
}

void RobotLoop::UpdateNavigationStatus() {
  if (teach_) {
    NavigationStatus n;
    n.operation_id = teach_->request->operation_id;
    n.teaching = true;
    n.route_name = teach_->request->name;
    n.viewframe_count = teach_->teacher.map().viewframe_count();
    n.viewframe = std::max(0, n.viewframe_count - 1);
    n.memory_bytes = teach_->teacher.map().Memory().total_bytes();
    n.delta_t = teach_->last.delta_t;
    n.matches = teach_->last.tracked_from_viewframe;
    n.used = teach_->last.used;
    status_.navigation = std::move(n);
    return;
  }
  if (repeat_) {
    const RepeatRequest& request = *repeat_->request;
    NavigationStatus n;
    n.operation_id = request.operation_id;
    n.route_id = request.route_id;
    n.route_name = request.route_name;
    n.viewframe_count = request.map->viewframe_count();
    n.viewframe = repeat_->repeater.current_viewframe();
    n.memory_bytes = request.map->Memory().total_bytes();
    if (repeat_->last) {
      n.step = repeat_->last->step;
      n.delta_t = repeat_->last->delta_t;
      n.matches = repeat_->last->matches;
    }
    n.repeat = repeat_->last;
    if (n.repeat)
      n.used = std::exchange(n.repeat->used, {});  // one copy, in n.used
    status_.navigation = std::move(n);
    return;
  }
  status_.navigation.reset();
}

// The loop, one iteration per camera frame (or per frame_timeout without
// one). The order of the steps is the safety argument: nothing reaches the
// base before the commands and the deadlines of this iteration are applied,
// and the e-stop and a fault are checked after the commands and before the
// motion is chosen.
void RobotLoop::Run(std::stop_token stop) {
  const double period_s = 1.0 / camera_.rate_hz();
  {
    MutexLock lock(mu_);
    status_.started = wall_.Now();
  }
  while (!stop.stop_requested()) {
    Tick tick = AwaitFrame();
    ApplyCommands(tick.now);
    ExpireTeleop(tick.now);
    HoldLatchedEStop(tick.now);
    tick.odometry = ReadOdometry();
    HoldOnFault(tick);
    const std::optional<VelocityCommand> navigated = StepEngine(tick);
    const VelocityCommand motion = ChooseMotion(tick, navigated);
    const engine::Status sent = SendMotion(motion);
    Report(tick, motion, sent, period_s);
    BackOffAfterCameraFailure(tick, period_s);
  }
  ShutDown();
}

// Watchdog: waits for the next frame at most frame_timeout, so the loop
// runs even when the camera stalls (a missing frame then holds zero, see
// ChooseMotion). The base's health is read with the frame, before any
// command of this iteration is applied.
RobotLoop::Tick RobotLoop::AwaitFrame() {
  Tick tick{camera_.Next(options_.frame_timeout),
            wall_.Now(),
            base_.health(),
            std::nullopt,
            {}};
  // A simulated camera (the one that has a truth) stamps its frames with
  // the simulator's clock.
  if (truth_ && tick.frame.has_value())
    sim_time_s_ = engine::ToSeconds(tick.frame->stamp.time_since_epoch());
  return tick;
}

// Every queued command, in the order posted, without waiting for more.
void RobotLoop::ApplyCommands(engine::Timestamp now) {
  while (std::optional<LoopCommand> command = commands_.TryPop()) {
    Apply(*command, now);
  }
}

// Command deadline: a teleop command not renewed within teleop_timeout is
// dropped, so a client that went away stops the robot.
void RobotLoop::ExpireTeleop(engine::Timestamp now) {
  if (teleop_ && now - teleop_stamp_ > options_.teleop_timeout) teleop_.reset();
}

// E-stop: an e-stop whose command did not fit the queue still holds (Post
// set the latch and stopped the base already).
void RobotLoop::HoldLatchedEStop(engine::Timestamp now) {
  if (estop_latched_ && !estopped_) On(loop_command::EmergencyStop{}, now);
}

// Sensing: the base's wheel odometry, when it reports any.
std::optional<drivers::Odometry> RobotLoop::ReadOdometry() {
  engine::Result<drivers::Odometry> odometry = base_.ReadOdometry();
  if (!odometry.has_value()) return std::nullopt;
  return *odometry;
}

// Fault: no frame (the camera stalled or failed) or a base that cannot
// drive (unplugged, silent, never connected) pauses a running repeat and,
// for the base, drops teleop; nothing moves after the fault clears until
// the operator resumes or sends a new teleop command. A base that reports
// its wheels held (a motor stall or its bumper: it ran into something) is
// a fault too, but pauses nothing: a running repeat's Repeater hears of it
// (Navigate) and waits, backs off, or ends the repeat blocked, and teleop stays
// so the operator can back away. Sets tick.fault (empty without one).
void RobotLoop::HoldOnFault(Tick& tick) {
  bool stalled = false;
  if (!tick.frame.has_value()) {
    tick.fault = "camera: " + tick.frame.error().message;
  } else if (!tick.base.drivable()) {
    tick.fault =
        std::string("base: ") + drivers::BaseLinkName(tick.base.link) +
        (tick.base.last_error.empty() ? "" : ": " + tick.base.last_error);
  } else if (tick.odometry && tick.odometry->stalled_since) {
    tick.fault =
        "base: stalled: a motor stall or the bumper holds the wheels (it "
        "ran into something)";
    stalled = true;
  }
  if (tick.fault.empty() || stalled) return;
  PauseForFault({.estop = false, .fault = tick.fault});
  if (!tick.base.drivable()) teleop_.reset();
}

// Engine step: teach and repeat see every frame (none without a frame);
// the repeater's motion, or nullopt when teleop decides.
std::optional<VelocityCommand> RobotLoop::StepEngine(const Tick& tick) {
  if (!tick.frame.has_value()) return std::nullopt;
  return Navigate(*tick.frame, tick.odometry, tick.now);
}

// The motion: zero without a frame (the camera is the loop's heartbeat) or
// under the e-stop; else the repeater's, else the live teleop command,
// else zero.
VelocityCommand RobotLoop::ChooseMotion(
    const Tick& tick, const std::optional<VelocityCommand>& navigated) const {
  if (!tick.frame.has_value() || estopped_) return VelocityCommand::Stop();
  if (navigated) return *navigated;
  return teleop_ ? *teleop_ : VelocityCommand::Stop();
}

// Motor command: once per iteration, so the base's own deadman never
// expires while the loop runs. Under the e-stop nothing is sent: the base
// holds its emergency stop until ReleaseEmergencyStop.
engine::Status RobotLoop::SendMotion(const VelocityCommand& motion) {
  return estopped_ ? engine::Status() : base_.Send(motion);
}

// Mode change events, the status (under mu_) and the telemetry of this
// iteration; nothing here reaches the base.
void RobotLoop::Report(const Tick& tick, const VelocityCommand& motion,
                       const engine::Status& sent, double period_s) {
  const LoopMode mode = ModeNow(tick.frame.has_value(), tick.base.drivable());
  if (mode != last_mode_) {
    PublishEvent(EventJson(
        "mode", tick.now,
        {{"from", LoopModeName(last_mode_)}, {"to", LoopModeName(mode)}}));
    if (mode == LoopMode::kFault)
      PublishEvent(EventJson("fault", tick.now, {{"reason", tick.fault}}));
    last_mode_ = mode;
  }
  // A stall is a fault the mode does not show: its own event when it begins.
  const bool stalled = tick.odometry && tick.odometry->stalled_since;
  if (stalled && !stalled_ && mode != LoopMode::kFault)
    PublishEvent(EventJson("fault", tick.now, {{"reason", tick.fault}}));
  stalled_ = stalled;
  CaptureBearings(tick.frame);
  {
    MutexLock lock(mu_);
    UpdateStatus(tick, mode, motion, sent, period_s);
  }
  last_iteration_ = tick.now;
  PublishTelemetry(tick.now);
}

void RobotLoop::UpdateStatus(const Tick& tick, LoopMode mode,
                             const VelocityCommand& motion,
                             const engine::Status& sent, double period_s) {
  const engine::Timestamp now = tick.now;
  status_.fault = tick.fault;
  status_.base = tick.base;
  status_.last_iteration = now;
  if (tick.frame.has_value()) {
    ++status_.frames;
    status_.last_frame = now;
    status_.landmarks = static_cast<int>(tick.frame->landmarks.size());
  } else {
    if (tick.frame.error().code == engine::ErrorCode::kDeadlineExceeded) {
      ++status_.frame_timeouts;
    } else {
      ++status_.camera_errors;
    }
    status_.last_error = "camera: " + tick.frame.error().message;
  }
  if (!sent) status_.last_error = "base: " + sent.error().message;
  status_.mode = mode;
  status_.commanded = estopped_ ? VelocityCommand::Stop() : motion;
  status_.odometry = tick.odometry;
  if (truth_) status_.truth = truth_();
  status_.sim_time_s = sim_time_s_;
  UpdateNavigationStatus();
  if (last_iteration_ == engine::Timestamp{}) return;
  const double dt = engine::ToSeconds(now - last_iteration_);
  if (dt > 0.0) {
    status_.loop_rate_hz =
        status_.loop_rate_hz == 0.0
            ? 1.0 / dt
            : (1 - kRateSmoothing) * status_.loop_rate_hz + kRateSmoothing / dt;
  }
  const bool overran = dt > 1.5 * period_s;
  if (overran) ++status_.overruns;
  iterations_.emplace_back(now, overran);
  while (!iterations_.empty() &&
         now - iterations_.front().first > kOverrunWindow) {
    iterations_.pop_front();
  }
  status_.recent_iterations = iterations_.size();
  status_.recent_overruns = static_cast<uint64_t>(
      std::count_if(iterations_.begin(), iterations_.end(),
                    [](const auto& i) { return i.second; }));
}

// A failed or ended camera answers at once: wait a frame period rather than
// spin (the robot is already held at zero). A timeout has waited already.
void RobotLoop::BackOffAfterCameraFailure(const Tick& tick, double period_s) {
  if (tick.frame.has_value() ||
      tick.frame.error().code == engine::ErrorCode::kDeadlineExceeded)
    return;
  std::this_thread::sleep_for(std::chrono::duration<double>(period_s));
}

// After the last iteration: the last word to the base is "stop"; a repeat
// ends aborted, a teach fails with its checkpoints kept.
void RobotLoop::ShutDown() {
  (void)base_.Send(VelocityCommand::Stop());
  const engine::Timestamp now = wall_.Now();
  if (repeat_) EndRepeat(RepeatOutcome::kAborted, now);
  if (teach_) {
    // Not saved: its checkpoints stay in the library as an interrupted teach.
    const int64_t id = teach_->request->operation_id;
    teach_.reset();
    Emit(id, loop_event::TeachFailed{"the server stopped",
                                     /*server_stopped=*/true});
  }
}

}  // namespace ltnav::server::runtime
