// Teach, repeat and missions through the robot loop and the operations
// registry, on the simulator running as fast as the CPU allows:
// the loop's clock is simulated time, a scripted operator drives by teleop
// from inside the camera (so every frame has a fresh command), and the route
// library is a real SQLite file in a temporary directory.

#include "server/runtime/operations.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <variant>

#include "drivers/sim/sim_drivers.h"
#include "drivers/sim/simulator.h"
#include "drivers/sim/world.h"
#include "tests/support/sim_time_clock.h"
#include "tests/support/source_dir.h"
#include "tests/support/temp_dir.h"

namespace ltnav::server::runtime {

// Failure messages spell states as the API does.
void PrintTo(OperationState state, std::ostream* os) {
  *os << OperationStateName(state);
}
void PrintTo(OperationKind kind, std::ostream* os) {
  *os << OperationKindName(kind);
}

namespace {

namespace sim = drivers::sim;
using std::chrono::milliseconds;

constexpr double kTeachSpeedMps = 0.3;
// Wall time for anything to happen; the simulator runs far faster.
constexpr milliseconds kDeadline{60000};
// A repeat reached its goal within this distance, as the experiment
// harness scores it. On these 2 m routes (a 0.2 m goal leg) the robot
// passed the goal at its full speed and stopped 0.13–0.32 m beyond it
// while its slowing for the goal ran on δ_t alone, which so short a leg
// does not let fall far enough first; RepeaterOptions::goal_slow_distance_m
// (on by default) slows it by the wheels' distance left instead.
constexpr double kReachedM = 0.5;

int64_t NowUnixMs() {
  return std::chrono::duration_cast<milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

using test::SimTimeClock;

// The outcome a repeat's result names; "" while there is none.
std::string OutcomeOf(const Operation& op) {
  const auto* result = std::get_if<RepeatResult>(&op.result);
  return result ? std::string(RepeatOutcomeName(result->outcome)) : "";
}

// The simulated camera with a hook that runs before each frame on the loop
// thread: the scripted operator.
class OperatorCamera final : public drivers::CameraSource {
 public:
  explicit OperatorCamera(sim::Simulator& simulator) : camera_(simulator) {}
  // A camera fault: frames stop (kStall: nothing within the timeout) or the
  // camera fails (kError). Simulated time stands still meanwhile.
  enum class Fault { kNone, kStall, kError };
  void SetFault(Fault f) { fault_ = f; }

  engine::Result<engine::Observation> Next(engine::Duration timeout) override {
    switch (fault_.load()) {
      case Fault::kNone:
        break;
      case Fault::kStall:
        std::this_thread::sleep_for(milliseconds(20));  // the wait, shortened
        return engine::Error{
            engine::ErrorCode::kDeadlineExceeded, "no frame within 0.5 s", {}};
      case Fault::kError:
        return engine::Unavailable("capture failed: device unplugged");
    }
    std::function<void(const drivers::PlanarPose&)> hook;
    {
      std::lock_guard lock(mu_);
      hook = hook_;
    }
    if (hook) hook(camera_.last_truth().world_from_body);
    return camera_.Next(timeout);
  }
  double rate_hz() const override { return camera_.rate_hz(); }
  void SetHook(std::function<void(const drivers::PlanarPose&)> hook) {
    std::lock_guard lock(mu_);
    hook_ = std::move(hook);
  }
  const sim::FrameTruth& last_truth() const { return camera_.last_truth(); }

 private:
  sim::SimCamera camera_;
  std::atomic<Fault> fault_{Fault::kNone};
  std::mutex mu_;
  std::function<void(const drivers::PlanarPose&)> hook_;
};

// The simulated base, recording the last command sent (the hardware seam).
class RecordingBase final : public drivers::RobotBase {
 public:
  explicit RecordingBase(sim::Simulator& simulator) : base_(simulator) {}
  engine::Status Send(const drivers::VelocityCommand& command) override {
    last_linear_mps = command.linear_mps;
    last_angular_radps = command.angular_radps;
    if (command.linear_mps < min_linear_mps)
      min_linear_mps = command.linear_mps;
    // Held, the wheels turn nothing whatever is commanded (drivers/base.h):
    // the robot rolls out and stands.
    if (held.load()) return base_.Send(drivers::VelocityCommand::Stop());
    return base_.Send(command);
  }
  // With `held` set, the wheels are held (a stall, its bumper) and
  // reported so from the first reading after it was set, as a base pressed
  // against an obstacle reports them whatever it is commanded.
  engine::Result<drivers::Odometry> ReadOdometry() override {
    engine::Result<drivers::Odometry> odometry = base_.ReadOdometry();
    if (!held.load()) {
      held_from_.reset();
    } else if (odometry) {
      if (!held_from_) held_from_ = odometry->stamp;
      odometry->stalled_since = held_from_;
    }
    return odometry;
  }
  void EmergencyStop() override { base_.EmergencyStop(); }
  void ReleaseEmergencyStop() override { base_.ReleaseEmergencyStop(); }
  // The link a hardware base reports (the simulator's cannot break).
  drivers::BaseHealth health() const override {
    drivers::BaseHealth h = base_.health();
    h.link = link.load();
    if (!h.drivable()) {
      h.state = drivers::BaseLinkName(h.link);
      h.last_error = "serial read: Input/output error";
    }
    return h;
  }

  std::atomic<drivers::BaseHealth::Link> link{
      drivers::BaseHealth::Link::kConnected};
  std::atomic<double> last_linear_mps{0.0};
  std::atomic<double> last_angular_radps{0.0};
  std::atomic<double> min_linear_mps{0.0};  // the most backwards sent
  std::atomic<bool> held{false};

 private:
  sim::SimBase base_;
  std::optional<engine::Timestamp> held_from_;  // the loop thread's
};

sim::World LabWorld() {
  const std::string dir = ltnav::test::SourceDir() + "/drivers/sim/worlds";
  return sim::LoadWorldFile(sim::FindWorldFile("indoor-lab", {dir}).value())
      .value();
}

double Distance(const drivers::PlanarPose& a, const drivers::PlanarPose& b) {
  return std::hypot(a.x_m - b.x_m, a.y_m - b.y_m);
}

class OperationsTest : public ::testing::Test {
 protected:
  OperationsTest()
      : world_(LabWorld()),
        simulator_(world_, sim::SimulatorOptions{}, /*seed=*/1),
        camera_(simulator_),
        base_(simulator_),
        clock_(simulator_),
        library_(
            LibraryService::Open(dir_.File("ltnav.db"), NowUnixMs).value()) {
    loop_ = std::make_unique<RobotLoop>(
        camera_, base_, hub_, clock_, RobotLoop::Options{},
        [this] { return camera_.last_truth().world_from_body; });
    ops_ = std::make_unique<Operations>(*loop_, *library_, hub_, NowUnixMs,
                                        Operations::Options{});
    ops_->AttachTo(*loop_);
    loop_->Start();
    WaitFrames(2);  // the truth of a first frame is there
  }
  ~OperationsTest() override {
    camera_.SetHook({});
    {
      // A test that failed while the loop was held, or before it was.
      std::lock_guard lock(hold_mu_);
      closing_ = true;
      hold_cv_.notify_all();
    }
    loop_->Stop();
    ops_->Shutdown();
  }

  // Polls `pred` (cheap status reads) until it holds or the deadline passes.
  bool WaitFor(const std::function<bool()>& pred,
               milliseconds deadline = kDeadline) {
    const auto end = std::chrono::steady_clock::now() + deadline;
    while (std::chrono::steady_clock::now() < end) {
      if (pred()) return true;
      std::this_thread::sleep_for(milliseconds(1));
    }
    return pred();
  }
  drivers::PlanarPose Truth() { return *loop_->status().truth; }
  // Waits until the loop has handled `n` more frames.
  void WaitFrames(uint64_t n) {
    const uint64_t until = loop_->status().frames + n;
    ASSERT_TRUE(WaitFor([&] { return loop_->status().frames >= until; }));
  }

  // Holds the loop thread before the first frame at which `when` holds for
  // the loop's last status, and returns once it waits there: the test then
  // acts (pauses, e-stops, faults) at that point of the repeat's own progress
  // in simulated time, however late its own thread runs. Polling the status
  // from the test thread instead let the free-running simulator drive on for
  // as long as the machine kept the test thread waiting. Release() lets the
  // loop take that frame; what the test posted meanwhile applies to it.
  void HoldWhen(std::function<bool(const LoopStatus&)> when) {
    camera_.SetHook([this, when](const drivers::PlanarPose&) {
      if (!when(loop_->status())) return;
      camera_.SetHook({});  // once (the camera calls its own copy)
      std::unique_lock lock(hold_mu_);
      if (closing_) return;
      held_ = true;
      hold_cv_.notify_all();
      hold_cv_.wait(lock, [this] { return !held_ || closing_; });
    });
    std::unique_lock lock(hold_mu_);
    ASSERT_TRUE(hold_cv_.wait_for(lock, kDeadline, [this] { return held_; }))
        << "the loop never reached the state to hold it in";
  }
  void Release() {
    std::lock_guard lock(hold_mu_);
    held_ = false;
    hold_cv_.notify_all();
  }
  // Holds the loop while it repeats and has reached viewframe 2 (with the
  // base faster than `min_speed_mps`, when that is above zero): well before
  // the goal of a route of 2 m or more (about a dozen viewframes).
  void HoldWhileRepeating(double min_speed_mps) {
    HoldWhen([min_speed_mps](const LoopStatus& s) {
      return s.mode == LoopMode::kRepeating && s.navigation &&
             s.navigation->step >= 2 &&
             (min_speed_mps <= 0.0 ||
              (s.odometry && std::abs(s.odometry->linear_mps) > min_speed_mps));
    });
  }

  // The operator drives straight ahead for `distance_m` and stops.
  void DriveStraight(double distance_m) {
    std::optional<drivers::PlanarPose> start;
    std::atomic<bool> done{false};
    camera_.SetHook([&, distance_m](const drivers::PlanarPose& pose) {
      if (!start) start = pose;
      if (Distance(pose, *start) < distance_m) {
        loop_->Post(loop_command::Teleop{{kTeachSpeedMps, 0.0}});
      } else {
        done = true;
      }
    });
    ASSERT_TRUE(WaitFor([&] { return done.load(); }));
    camera_.SetHook({});
    // Standing still again (the teleop command expired, the base ramped down).
    ASSERT_TRUE(WaitFor([&] {
      const LoopStatus s = loop_->status();
      return s.odometry && std::abs(s.odometry->linear_mps) < 1e-3;
    }));
  }

  // Teaches a straight route of `distance_m` and returns its id.
  int64_t TeachStraight(const std::string& name, double distance_m,
                        std::optional<int64_t> from = std::nullopt,
                        std::optional<int64_t> to = std::nullopt) {
    engine::Result<Operation> op = ops_->StartTeach({name, from, to, {}, {}});
    EXPECT_TRUE(op.has_value()) << op.error().message;
    if (!op) return 0;
    EXPECT_TRUE(
        WaitFor([&] { return loop_->status().mode == LoopMode::kTeaching; }));
    DriveStraight(distance_m);
    engine::Result<Operation> stopped = ops_->StopTeach();
    EXPECT_TRUE(stopped.has_value()) << stopped.error().message;
    if (!stopped) return 0;
    EXPECT_EQ(stopped->state, OperationState::kSucceeded) << stopped->message;
    return stopped->route_id.value_or(0);
  }

  // Waits for operation `id` to end and returns it.
  Operation WaitEnded(int64_t id) {
    EXPECT_TRUE(WaitFor([&] { return ops_->Get(id)->terminal(); }))
        << ops_->Get(id)->message;
    return ops_->Get(id).value();
  }

  test::TempDir dir_;
  sim::World world_;
  sim::Simulator simulator_;
  OperatorCamera camera_;
  RecordingBase base_;
  SimTimeClock clock_;
  TelemetryHub hub_;
  std::unique_ptr<LibraryService> library_;
  std::unique_ptr<RobotLoop> loop_;
  std::unique_ptr<Operations> ops_;
  std::mutex hold_mu_;
  std::condition_variable hold_cv_;
  bool held_ = false;     // the loop thread waits in HoldWhen's hook
  bool closing_ = false;  // the fixture ends: nothing holds the loop
};

TEST(OperationNamesTest, EveryKindAndStateHasOneSpellingThatParsesBack) {
  for (OperationKind kind : {OperationKind::kTeach, OperationKind::kRepeat,
                             OperationKind::kMission}) {
    EXPECT_EQ(ParseOperationKind(OperationKindName(kind)), kind);
  }
  EXPECT_EQ(OperationKindName(OperationKind::kMission), "mission");
  for (OperationState state :
       {OperationState::kPending, OperationState::kRunning,
        OperationState::kPaused, OperationState::kSucceeded,
        OperationState::kFailed, OperationState::kCancelled}) {
    EXPECT_EQ(ParseOperationState(OperationStateName(state)), state);
    EXPECT_EQ(IsTerminal(state), state == OperationState::kSucceeded ||
                                     state == OperationState::kFailed ||
                                     state == OperationState::kCancelled);
  }
  EXPECT_EQ(OperationStateName(OperationState::kCancelled), "cancelled");
  EXPECT_EQ(ParseOperationKind("Teach"), std::nullopt);
  EXPECT_EQ(ParseOperationState(""), std::nullopt);
  EXPECT_EQ(ParseOperationState("canceled"), std::nullopt);
}

TEST_F(OperationsTest, TeachByTeleopSavesACompleteRoute) {
  const drivers::PlanarPose start = Truth();
  const int64_t route_id = TeachStraight("lab-straight", 2.0);
  const double driven_m = Distance(Truth(), start);  // with the ramp-down

  ASSERT_GT(route_id, 0);
  engine::Result<db::RouteInfo> info = library_->Run(
      [&](db::RouteLibrary& lib) { return lib.GetRoute(route_id); });
  ASSERT_TRUE(info.has_value()) << info.error().message;
  EXPECT_EQ(info->name, "lab-straight");
  EXPECT_TRUE(info->complete);
  EXPECT_GE(info->statistics.viewframe_count, 3);
  // The length comes from odometry: about the distance driven.
  ASSERT_TRUE(info->length_m.has_value());
  EXPECT_NEAR(*info->length_m, driven_m, 0.1);
  EXPECT_TRUE(WaitFor([&] { return loop_->status().mode == LoopMode::kIdle; }));
  // The teach's checkpoint became the route: nothing is left interrupted.
  EXPECT_TRUE(ops_->ListInterrupted()->empty());
}

TEST_F(OperationsTest, CancelledTeachSavesNothing) {
  ASSERT_TRUE(ops_->StartTeach({"never", {}, {}, {}, {}}).has_value());
  DriveStraight(0.5);

  engine::Result<Operation> cancelled = ops_->CancelTeach();

  ASSERT_TRUE(cancelled.has_value());
  EXPECT_EQ(cancelled->state, OperationState::kCancelled);
  EXPECT_TRUE(
      library_->Run([](db::RouteLibrary& lib) { return lib.ListRoutes(); })
          ->empty());
  EXPECT_TRUE(WaitFor([&] { return ops_->ListInterrupted()->empty(); }));
}

TEST_F(OperationsTest, ATeachCutShortByAStopIsResumedAndFinished) {
  const int64_t first = ops_->StartTeach({"resumed", {}, {}, {}, {}})->id;
  DriveStraight(1.2);
  loop_->Stop();  // the server stops mid-teach: the checkpoint stays
  ASSERT_TRUE(WaitFor([&] { return ops_->Get(first)->terminal(); }));
  EXPECT_EQ(ops_->Get(first)->state, OperationState::kFailed);
  loop_->Start();
  const std::vector<db::TeachCheckpoint> interrupted =
      ops_->ListInterrupted().value();
  ASSERT_EQ(interrupted.size(), 1u);
  const int64_t checkpointed = interrupted[0].statistics.viewframe_count;
  ASSERT_GE(checkpointed, 2);

  engine::Result<Operation> resumed = ops_->ResumeTeach(interrupted[0].id);
  ASSERT_TRUE(resumed.has_value()) << resumed.error().message;
  ASSERT_TRUE(
      WaitFor([&] { return loop_->status().mode == LoopMode::kTeaching; }));
  DriveStraight(1.2);
  engine::Result<Operation> stopped = ops_->StopTeach();

  ASSERT_TRUE(stopped.has_value());
  EXPECT_EQ(stopped->state, OperationState::kSucceeded) << stopped->message;
  const db::RouteInfo info = library_
                                 ->Run([&](db::RouteLibrary& lib) {
                                   return lib.GetRoute(*stopped->route_id);
                                 })
                                 .value();
  EXPECT_EQ(info.name, "resumed");
  EXPECT_TRUE(info.complete);
  EXPECT_GT(info.statistics.viewframe_count, checkpointed);
  EXPECT_TRUE(ops_->ListInterrupted()->empty());
}

TEST_F(OperationsTest, RepeatInReverseReachesTheStartAndLogsTheRun) {
  const drivers::PlanarPose start = Truth();
  const int64_t route_id = TeachStraight("r", 2.0);
  ASSERT_GT(route_id, 0);

  engine::Result<Operation> op =
      ops_->StartRepeat({route_id, /*reverse=*/true, 0});
  ASSERT_TRUE(op.has_value()) << op.error().message;
  const Operation ended = WaitEnded(op->id);

  EXPECT_EQ(ended.state, OperationState::kSucceeded) << ended.message;
  EXPECT_EQ(OutcomeOf(ended), "reached");
  EXPECT_LT(Distance(Truth(), start), kReachedM) << ended.message;
  auto runs = library_->Run(
      [&](db::RouteLibrary& lib) { return lib.ListRunLogs(route_id); });
  ASSERT_TRUE(runs.has_value());
  ASSERT_EQ(runs->size(), 1u);
  EXPECT_EQ((*runs)[0].outcome, "reached");
  EXPECT_TRUE((*runs)[0].reverse);
  EXPECT_FALSE((*runs)[0].trace.empty());
  // The operation ends on the loop's event; its status snapshot follows at
  // the end of that iteration.
  EXPECT_TRUE(WaitFor([&] { return loop_->status().mode == LoopMode::kIdle; }));
}

TEST_F(OperationsTest, TrimmedRepeatLeavesTheStoredRouteAsItWas) {
  const int64_t route_id = TeachStraight("r", 2.0);
  ASSERT_GT(route_id, 0);
  const db::RouteInfo before =
      library_
          ->Run([&](db::RouteLibrary& lib) { return lib.GetRoute(route_id); })
          .value();
  ASSERT_GE(before.statistics.height, 2);

  engine::Result<Operation> op = ops_->StartRepeat({route_id, true, 1});
  ASSERT_TRUE(op.has_value()) << op.error().message;
  const Operation ended = WaitEnded(op->id);

  EXPECT_EQ(ended.state, OperationState::kSucceeded) << ended.message;
  const db::RouteInfo after =
      library_
          ->Run([&](db::RouteLibrary& lib) { return lib.GetRoute(route_id); })
          .value();
  EXPECT_EQ(after.current_version, before.current_version);
  EXPECT_EQ(after.statistics.landmark_count, before.statistics.landmark_count);
  EXPECT_EQ(library_
                ->Run([&](db::RouteLibrary& lib) {
                  return lib.ListRunLogs(route_id);
                })
                ->at(0)
                .trim_levels,
            1);
}

TEST_F(OperationsTest, PauseHoldsZeroVelocityAndResumeReachesTheGoal) {
  const int64_t route_id = TeachStraight("r", 2.0);
  ASSERT_GT(route_id, 0);
  const int64_t id = ops_->StartRepeat({route_id, true, 0})->id;
  HoldWhileRepeating(0.0);

  engine::Result<Operation> paused = ops_->PauseRepeat();
  Release();
  ASSERT_TRUE(paused.has_value()) << paused.error().message;
  EXPECT_EQ(paused->state, OperationState::kPaused);
  ASSERT_TRUE(
      WaitFor([&] { return loop_->status().mode == LoopMode::kPaused; }));
  // Pose and speed from one status, once the loop holds zero: what is left
  // is the ramp-down at the robot's deceleration limit.
  const LoopStatus at_pause = loop_->status();
  const drivers::PlanarPose held = *at_pause.truth;
  const double speed = std::abs(at_pause.odometry->linear_mps);
  WaitFrames(10);  // 2 s of simulated time

  const LoopStatus s = loop_->status();
  EXPECT_EQ(s.commanded.linear_mps, 0.0);
  EXPECT_EQ(s.commanded.angular_radps, 0.0);
  const double v = std::max(speed, engine::RepeaterOptions{}.max_linear_mps);
  const double ramp_down_m =
      v * v / (2.0 * sim::RobotOptions{}.linear_decel_mps2) +
      v / camera_.rate_hz();
  EXPECT_LE(Distance(Truth(), held), ramp_down_m);
  EXPECT_EQ(ops_->Get(id)->state, OperationState::kPaused);

  ASSERT_TRUE(ops_->ResumeRepeat().has_value());
  EXPECT_EQ(WaitEnded(id).state, OperationState::kSucceeded);
}

TEST_F(OperationsTest, EmergencyStopDuringRepeatStopsAndReleaseStaysPaused) {
  const int64_t route_id = TeachStraight("r", 2.0);
  ASSERT_GT(route_id, 0);
  const int64_t id = ops_->StartRepeat({route_id, true, 0})->id;
  HoldWhileRepeating(0.05);

  const bool posted = loop_->Post(loop_command::EmergencyStop{});
  Release();
  ASSERT_TRUE(posted);
  ASSERT_TRUE(
      WaitFor([&] { return loop_->status().mode == LoopMode::kEStopped; }));
  WaitFrames(1);
  const drivers::PlanarPose stopped = Truth();
  WaitFrames(5);

  EXPECT_EQ(loop_->status().odometry->linear_mps, 0.0);  // latched: at once
  EXPECT_LT(Distance(Truth(), stopped), 1e-6);
  EXPECT_TRUE(
      WaitFor([&] { return ops_->Get(id)->state == OperationState::kPaused; }));
  // Resume is refused while the e-stop holds.
  EXPECT_EQ(ops_->ResumeRepeat().error().code,
            engine::ErrorCode::kFailedPrecondition);

  ASSERT_TRUE(loop_->Post(loop_command::Release{}));
  ASSERT_TRUE(
      WaitFor([&] { return loop_->status().mode == LoopMode::kPaused; }));
  WaitFrames(5);
  EXPECT_EQ(loop_->status().mode,
            LoopMode::kPaused);  // never resumes by itself
  EXPECT_LT(Distance(Truth(), stopped), 1e-6);

  ASSERT_TRUE(ops_->ResumeRepeat().has_value());
  EXPECT_EQ(WaitEnded(id).state, OperationState::kSucceeded);
}

TEST_F(OperationsTest, StopEndsTheRepeatCancelledAndLogsItAborted) {
  const int64_t route_id = TeachStraight("r", 2.0);
  ASSERT_GT(route_id, 0);
  const int64_t id = ops_->StartRepeat({route_id, true, 0})->id;
  HoldWhen([](const LoopStatus& s) { return s.mode == LoopMode::kRepeating; });

  // StopRepeat waits for the loop to end the repeat: it runs beside the held
  // loop, which is let go once the stop is posted.
  std::future<engine::Result<Operation>> stopping =
      std::async(std::launch::async, [&] { return ops_->StopRepeat(); });
  const bool posted =
      WaitFor([&] { return ops_->Get(id)->message == "stopping"; });
  Release();
  ASSERT_TRUE(posted) << ops_->Get(id)->message;
  engine::Result<Operation> stopped = stopping.get();

  ASSERT_TRUE(stopped.has_value());
  EXPECT_EQ(stopped->state, OperationState::kCancelled);
  EXPECT_EQ(OutcomeOf(*stopped), "aborted");
  EXPECT_EQ(library_
                ->Run([&](db::RouteLibrary& lib) {
                  return lib.ListRunLogs(route_id);
                })
                ->at(0)
                .outcome,
            "aborted");
  WaitFrames(2);
  EXPECT_EQ(loop_->status().mode, LoopMode::kIdle);
  EXPECT_EQ(loop_->status().commanded.linear_mps, 0.0);
}

TEST_F(OperationsTest, StoppingTheLoopDuringARepeatSendsZeroAndLogsItAborted) {
  const int64_t route_id = TeachStraight("r", 2.0);
  ASSERT_GT(route_id, 0);
  const int64_t id = ops_->StartRepeat({route_id, true, 0})->id;
  ASSERT_TRUE(
      WaitFor([&] { return std::abs(base_.last_linear_mps.load()) > 0.05; }));

  loop_->Stop();  // what SIGTERM does, then Shutdown()
  ops_->Shutdown();

  EXPECT_EQ(base_.last_linear_mps.load(), 0.0);  // the last word is "stop"
  EXPECT_EQ(base_.last_angular_radps.load(), 0.0);
  EXPECT_TRUE(ops_->Get(id)->terminal());
  EXPECT_EQ(library_
                ->Run([&](db::RouteLibrary& lib) {
                  return lib.ListRunLogs(route_id);
                })
                ->at(0)
                .outcome,
            "aborted");
}

TEST_F(OperationsTest, InvalidTransitionsAreFailedPreconditions) {
  const auto code = [](const auto& result) {
    return result.has_value() ? std::optional<engine::ErrorCode>()
                              : result.error().code;
  };
  constexpr auto k409 = engine::ErrorCode::kFailedPrecondition;
  EXPECT_EQ(code(ops_->StopTeach()), k409);
  EXPECT_EQ(code(ops_->PauseRepeat()), k409);
  EXPECT_EQ(code(ops_->StopRepeat()), k409);
  const int64_t route_id = TeachStraight("r", 1.0);
  ASSERT_GT(route_id, 0);

  ASSERT_TRUE(ops_->StartTeach({"second", {}, {}, {}, {}}).has_value());
  EXPECT_EQ(code(ops_->StartTeach({"third", {}, {}, {}, {}})), k409);
  EXPECT_EQ(code(ops_->StartRepeat({route_id, false, 0})),
            k409);  // repeat while teaching
  ASSERT_TRUE(ops_->CancelTeach().has_value());

  ASSERT_TRUE(ops_->StartRepeat({route_id, true, 0}).has_value());
  EXPECT_EQ(code(ops_->StartTeach({"t", {}, {}, {}, {}})),
            k409);                              // teach while repeating
  EXPECT_EQ(code(ops_->ResumeRepeat()), k409);  // not paused
  EXPECT_EQ(code(ops_->StartRepeat({route_id, true, 0})), k409);
  // The route in use cannot be pruned or deleted meanwhile.
  EXPECT_EQ(library_->CheckNotInUse(route_id, "delete").error().code, k409);
  ASSERT_TRUE(ops_->StopRepeat().has_value());
  EXPECT_TRUE(library_->CheckNotInUse(route_id, "delete").has_value());

  EXPECT_EQ(code(ops_->StartRepeat({route_id + 100, true, 0})),
            engine::ErrorCode::kNotFound);
  EXPECT_EQ(code(ops_->StartRepeat({route_id, true, 99})),
            engine::ErrorCode::kInvalidArgument);

  ASSERT_TRUE(loop_->Post(loop_command::EmergencyStop{}));
  EXPECT_EQ(code(ops_->StartTeach({"t", {}, {}, {}, {}})), k409);  // e-stopped
  EXPECT_EQ(code(ops_->StartRepeat({route_id, true, 0})), k409);
}

TEST_F(OperationsTest, MissionRunsTwoLegsInReverseBackToTheStart) {
  const drivers::PlanarPose start = Truth();
  auto workspace = [&](const char* name) {
    return library_
        ->Run([&](db::RouteLibrary& lib) { return lib.CreateWorkspace(name); })
        .value();
  };
  const int64_t a = workspace("A"), b = workspace("B"), c = workspace("C");
  const int64_t ab = TeachStraight("A-B", 1.5, a, b);
  const int64_t bc = TeachStraight("B-C", 1.5, b, c);
  ASSERT_GT(ab, 0);
  ASSERT_GT(bc, 0);

  engine::Result<Operation> op =
      ops_->StartMission(c, a, db::RouteCost::kLength);
  ASSERT_TRUE(op.has_value()) << op.error().message;
  ASSERT_EQ(op->legs.size(), 2u);
  EXPECT_EQ(op->legs[0].route_id, bc);
  EXPECT_TRUE(op->legs[0].reverse);
  EXPECT_EQ(op->legs[1].route_id, ab);
  const Operation ended = WaitEnded(op->id);

  EXPECT_EQ(ended.state, OperationState::kSucceeded) << ended.message;
  EXPECT_EQ(ended.legs[0].state, OperationState::kSucceeded);
  EXPECT_EQ(ended.legs[1].state, OperationState::kSucceeded);
  EXPECT_EQ(ended.progress, 1.0);
  EXPECT_LT(Distance(Truth(), start), kReachedM);
  EXPECT_EQ(
      library_->Run([&](db::RouteLibrary& lib) { return lib.ListRunLogs(ab); })
          ->size(),
      1u);
  EXPECT_EQ(ops_->List().front().id, op->id);  // newest first
}

TEST_F(OperationsTest, AMissionBudgetRepeatsEachRoutePrunedByValueInMemory) {
  const drivers::PlanarPose start = Truth();
  auto workspace = [&](const char* name) {
    return library_
        ->Run([&](db::RouteLibrary& lib) { return lib.CreateWorkspace(name); })
        .value();
  };
  const int64_t a = workspace("A"), b = workspace("B");
  const int64_t ab = TeachStraight("A-B", 2.0, a, b);
  ASSERT_GT(ab, 0);
  const auto stored = [&] {
    return library_
        ->Run([&](db::RouteLibrary& lib) { return lib.LoadRoute(ab); })
        .value();
  };
  const int64_t full_bytes = stored().Memory().total_bytes();

  // Out of (0, 100]: refused before anything runs.
  for (double bad : {0.0, -5.0, 100.5}) {
    engine::Result<Operation> refused =
        ops_->StartMission(b, a, db::RouteCost::kLength, bad);
    ASSERT_FALSE(refused.has_value()) << bad;
    EXPECT_EQ(refused.error().code, engine::ErrorCode::kInvalidArgument);
    EXPECT_EQ(refused.error().pointer, "/budget_pct");
  }

  engine::Result<Operation> op =
      ops_->StartMission(b, a, db::RouteCost::kLength, 60.0);
  ASSERT_TRUE(op.has_value()) << op.error().message;
  ASSERT_EQ(op->legs.size(), 1u);
  EXPECT_EQ(op->legs[0].budget_pct, 60.0);
  const Operation ended = WaitEnded(op->id);

  EXPECT_EQ(ended.state, OperationState::kSucceeded) << ended.message;
  EXPECT_GT(ended.legs[0].map_bytes, 0);
  EXPECT_LE(ended.legs[0].map_bytes, full_bytes * 6 / 10);
  ASSERT_TRUE(ended.legs[0].predicted_success.has_value());
  EXPECT_LT(Distance(Truth(), start), kReachedM);
  // The stored route is untouched: one version, all its bytes.
  EXPECT_EQ(
      library_->Run([&](db::RouteLibrary& lib) { return lib.ListVersions(ab); })
          ->size(),
      1u);
  EXPECT_EQ(stored().Memory().total_bytes(), full_bytes);

  // A budget no prune reaches fails the leg, naming the field.
  engine::Result<Operation> tiny =
      ops_->StartMission(a, b, db::RouteCost::kLength, 0.01);
  ASSERT_TRUE(tiny.has_value()) << tiny.error().message;
  const Operation failed = WaitEnded(tiny->id);
  EXPECT_EQ(failed.state, OperationState::kFailed);
  ASSERT_TRUE(failed.error.has_value());
  EXPECT_EQ(failed.error->pointer, "/budget_pct");
}

// Faults mid-repeat: the robot stops, status says why, the repeat pauses
// and nothing moves until the operator resumes it. Distances are bounded by
// the robot's deceleration from the speed sampled at the fault.
class RepeatFaultTest : public OperationsTest {
 protected:
  // Starts a reverse repeat of a taught 2.5 m route and holds the loop once
  // it drives (HoldWhen); returns the operation id. The caller makes the
  // fault, then releases the loop.
  int64_t RepeatUntilMoving() {
    const int64_t route_id = TeachStraight("r", 2.5);
    EXPECT_GT(route_id, 0);
    const int64_t id = ops_->StartRepeat({route_id, true, 0})->id;
    HoldWhileRepeating(0.1);
    return id;
  }
  // How far the robot may roll once zero is sent: from the repeat's speed
  // limit at the robot's deceleration limit, plus one frame at that speed.
  double RollOutM() const {
    const double v = engine::RepeaterOptions{}.max_linear_mps;
    return v * v / (2.0 * sim::RobotOptions{}.linear_decel_mps2) +
           v / camera_.rate_hz();
  }
  // After the fault cleared: braked within the roll-out, then not a
  // millimetre more for 20 frames (4 s simulated), still paused.
  void ExpectHeldStill(int64_t id, double /*speed_at_fault_mps*/,
                       const drivers::PlanarPose& at_fault) {
    ASSERT_TRUE(
        WaitFor([&] { return loop_->status().mode == LoopMode::kPaused; }));
    ASSERT_TRUE(WaitFor([&] {
      const LoopStatus s = loop_->status();
      return s.odometry && std::abs(s.odometry->linear_mps) < 1e-9;
    }));
    const drivers::PlanarPose standstill = Truth();
    EXPECT_LE(Distance(standstill, at_fault), RollOutM());
    WaitFrames(20);
    const LoopStatus s = loop_->status();
    EXPECT_EQ(s.mode, LoopMode::kPaused);
    EXPECT_TRUE(s.fault.empty()) << s.fault;
    EXPECT_EQ(s.commanded.linear_mps, 0.0);
    EXPECT_EQ(s.commanded.angular_radps, 0.0);
    EXPECT_LT(Distance(Truth(), standstill), 1e-3);
    EXPECT_EQ(ops_->Get(id)->state, OperationState::kPaused);
  }
  void CameraFaultPausesAndResumes(OperatorCamera::Fault fault,
                                   const char* detail) {
    const int64_t id = RepeatUntilMoving();

    camera_.SetFault(fault);  // from the frame after the held one
    Release();
    ASSERT_TRUE(
        WaitFor([&] { return loop_->status().mode == LoopMode::kFault; }));
    // The state sampled once the loop holds the robot (the simulator stands
    // still while no frame comes).
    const LoopStatus faulted = loop_->status();
    const double speed = faulted.odometry->linear_mps;
    const drivers::PlanarPose at_fault = *faulted.truth;
    EXPECT_EQ(faulted.commanded.linear_mps, 0.0);
    EXPECT_EQ(faulted.commanded.angular_radps, 0.0);
    EXPECT_THAT(faulted.fault, ::testing::HasSubstr(detail));
    ASSERT_TRUE(WaitFor(
        [&] { return ops_->Get(id)->state == OperationState::kPaused; }));
    EXPECT_THAT(ops_->Get(id)->message, ::testing::HasSubstr(detail));
    // No resume while the camera is still out.
    EXPECT_EQ(ops_->ResumeRepeat().error().code,
              engine::ErrorCode::kFailedPrecondition);

    camera_.SetFault(OperatorCamera::Fault::kNone);
    ExpectHeldStill(id, speed, at_fault);

    ASSERT_TRUE(ops_->ResumeRepeat().has_value());
    const Operation ended = WaitEnded(id);
    EXPECT_EQ(ended.state, OperationState::kSucceeded) << ended.message;
  }
};

TEST_F(RepeatFaultTest, ACameraThatStallsStopsAndPausesTheRepeatUntilResumed) {
  CameraFaultPausesAndResumes(OperatorCamera::Fault::kStall, "no frame");
}

TEST_F(RepeatFaultTest, ACameraThatFailsStopsAndPausesTheRepeatUntilResumed) {
  CameraFaultPausesAndResumes(OperatorCamera::Fault::kError,
                              "device unplugged");
}

TEST_F(RepeatFaultTest, ABaseThatLosesItsLinkPausesTheRepeatUntilResumed) {
  const int64_t id = RepeatUntilMoving();

  base_.link = drivers::BaseHealth::Link::kDisconnected;
  Release();
  ASSERT_TRUE(
      WaitFor([&] { return loop_->status().mode == LoopMode::kFault; }));
  // Sampled while the loop holds zero: the rest is the robot's braking.
  const LoopStatus faulted = loop_->status();
  const double speed = faulted.odometry->linear_mps;
  const drivers::PlanarPose at_fault = *faulted.truth;
  EXPECT_THAT(faulted.fault, ::testing::HasSubstr("base: disconnected"));
  EXPECT_EQ(faulted.base.link, drivers::BaseHealth::Link::kDisconnected);
  EXPECT_EQ(faulted.commanded.linear_mps, 0.0);
  ASSERT_TRUE(
      WaitFor([&] { return ops_->Get(id)->state == OperationState::kPaused; }));
  EXPECT_EQ(ops_->ResumeRepeat().error().code,
            engine::ErrorCode::kFailedPrecondition);

  base_.link = drivers::BaseHealth::Link::kConnected;  // reconnected
  ExpectHeldStill(id, speed, at_fault);

  ASSERT_TRUE(ops_->ResumeRepeat().has_value());
  const Operation ended = WaitEnded(id);
  EXPECT_EQ(ended.state, OperationState::kSucceeded) << ended.message;
}

// A base held where it stands mid-repeat (pressed against something): the
// repeat does not pause, the Repeater waits, retries, backs off, is held
// again and the repeat ends blocked, in the operation and its run log.
TEST_F(RepeatFaultTest,
       ABaseHeldMidRepeatWaitsBacksOffThenEndsTheRepeatBlocked) {
  const int64_t id = RepeatUntilMoving();

  base_.min_linear_mps = 0.0;
  base_.held = true;
  Release();  // the loop goes on from the held frame
  const Operation ended = WaitEnded(id);

  EXPECT_EQ(ended.state, OperationState::kFailed) << ended.message;
  EXPECT_EQ(OutcomeOf(ended), "blocked");
  EXPECT_THAT(ended.message, ::testing::HasSubstr("blocked"));
  ASSERT_TRUE(ended.error.has_value());
  EXPECT_THAT(ended.error->message, ::testing::HasSubstr("ended blocked"));
  EXPECT_LT(base_.min_linear_mps.load(), 0.0);  // it backed off first
  EXPECT_TRUE(WaitFor([&] { return loop_->status().mode == LoopMode::kIdle; }));
  EXPECT_EQ(loop_->status().commanded.linear_mps, 0.0);
  const int64_t route_id = ended.route_id.value_or(0);
  auto runs = library_->Run(
      [&](db::RouteLibrary& lib) { return lib.ListRunLogs(route_id); });
  ASSERT_TRUE(runs.has_value());
  ASSERT_EQ(runs->size(), 1u);
  EXPECT_EQ((*runs)[0].outcome, "blocked");
  base_.held = false;
}

}  // namespace
}  // namespace ltnav::server::runtime
