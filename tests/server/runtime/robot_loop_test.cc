#include "server/runtime/robot_loop.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <mutex>
#include <thread>

#include "drivers/sim/sim_drivers.h"
#include "drivers/sim/simulator.h"
#include "drivers/sim/world.h"
#include "tests/support/sim_time_clock.h"
#include "tests/support/source_dir.h"

namespace ltnav::server::runtime {
namespace {

using std::chrono::milliseconds;

constexpr milliseconds kFramePeriod{200};  // 5 Hz, the paper's camera

// A camera that plays a script: each Next() advances the shared manual
// clock by one frame period and returns a frame (true) or a stall (false).
// After the script it reports kUnavailable without advancing time.
class ScriptedCamera : public drivers::CameraSource {
 public:
  ScriptedCamera(drivers::ManualClock& clock, std::vector<bool> script)
      : clock_(clock), script_(std::move(script)) {}

  engine::Result<engine::Observation> Next(engine::Duration) override {
    const size_t i = next_++;
    if (i >= script_.size()) {
      std::this_thread::sleep_for(milliseconds(1));
      return engine::Unavailable("script over");
    }
    clock_.Advance(kFramePeriod);
    if (!script_[i]) {
      return engine::Error{
          engine::ErrorCode::kDeadlineExceeded, "no frame", {}};
    }
    engine::Observation o;
    o.stamp = clock_.Now();
    o.landmarks.resize(3);
    return o;
  }
  double rate_hz() const override { return 5.0; }
  bool done() const { return next_ > script_.size(); }
  size_t calls() const { return next_; }

 private:
  drivers::ManualClock& clock_;
  std::vector<bool> script_;
  std::atomic<size_t> next_{0};
};

// Records what the loop sends (a fake at the hardware seam).
class RecordingBase : public drivers::RobotBase {
 public:
  engine::Status Send(const drivers::VelocityCommand& c) override {
    std::lock_guard<std::mutex> lock(mu);
    sent.push_back(c.linear_mps);
    return {};
  }
  engine::Result<drivers::Odometry> ReadOdometry() override {
    return engine::Unavailable("none");
  }
  void EmergencyStop() override { estops++; }
  void ReleaseEmergencyStop() override {}

  std::vector<double> Sent() {
    std::lock_guard<std::mutex> lock(mu);
    return sent;
  }
  std::mutex mu;
  std::vector<double> sent;
  std::atomic<int> estops{0};
};

class RobotLoopTest : public ::testing::Test {
 protected:
  void Run(std::vector<bool> script, const std::vector<LoopCommand>& commands) {
    camera_ = std::make_unique<ScriptedCamera>(clock_, std::move(script));
    loop_ = std::make_unique<RobotLoop>(*camera_, base_, hub_, clock_,
                                        RobotLoop::Options{});
    for (const LoopCommand& c : commands) ASSERT_TRUE(loop_->Post(c));
    loop_->Start();
    while (!camera_->done()) std::this_thread::sleep_for(milliseconds(1));
    loop_->Stop();
  }

  drivers::ManualClock clock_;
  RecordingBase base_;
  TelemetryHub hub_;
  std::unique_ptr<ScriptedCamera> camera_;
  std::unique_ptr<RobotLoop> loop_;
};

LoopCommand Teleop(double v) {
  return loop_command::Teleop{{.linear_mps = v, .angular_radps = 0.0}};
}

TEST_F(RobotLoopTest, TeleopDrivesUntilItIsNotRenewedForHalfASecond) {
  Run({true, true, true, true, true}, {Teleop(0.3)});

  // Frames at 0.2 s (teleop applied), 0.4, 0.6: fresh; 0.8: 0.6 s old.
  const std::vector<double> sent = base_.Sent();
  ASSERT_GE(sent.size(), 5u);
  EXPECT_EQ(sent[0], 0.3);
  EXPECT_EQ(sent[1], 0.3);
  EXPECT_EQ(sent[2], 0.3);
  EXPECT_EQ(sent[3], 0.0);
  EXPECT_EQ(sent.back(), 0.0);
}

TEST_F(RobotLoopTest, ACameraStallStopsTheRobotAndIsCounted) {
  Run({true, false, true}, {Teleop(0.3)});

  const std::vector<double> sent = base_.Sent();
  ASSERT_GE(sent.size(), 3u);
  EXPECT_EQ(sent[0], 0.3);
  EXPECT_EQ(sent[1], 0.0);  // no frame, no motion
  EXPECT_EQ(loop_->status().frame_timeouts, 1u);
}

TEST_F(RobotLoopTest, EmergencyStopLatchesAndIgnoresTeleop) {
  Run({true, true, true}, {loop_command::EmergencyStop{}, Teleop(0.3)});

  EXPECT_EQ(base_.estops, 1);
  for (double v : base_.Sent()) EXPECT_EQ(v, 0.0);
  EXPECT_EQ(loop_->status().mode, LoopMode::kEStopped);
}

TEST_F(RobotLoopTest, PublishesTelemetryEveryFrame) {
  struct Counter : TelemetrySubscriber {
    void Deliver(const std::shared_ptr<const StreamMessage>& m) override {
      if (m->topic == "telemetry") ++count;
    }
    std::atomic<int> count{0};
  };
  auto counter = std::make_shared<Counter>();
  hub_.Subscribe(counter);

  Run({true, true, true, true}, {});

  EXPECT_GE(counter->count, 4);
  EXPECT_EQ(loop_->status().frames, 4u);
  EXPECT_EQ(loop_->status().landmarks, 3);
}

// A base that reports its wheels held (a stall, its bumper) while the
// clock is in [from, to).
class StallingBase final : public drivers::RobotBase {
 public:
  StallingBase(const drivers::ManualClock& clock, engine::Timestamp from,
               engine::Timestamp to)
      : clock_(clock), from_(from), to_(to) {}
  engine::Status Send(const drivers::VelocityCommand&) override { return {}; }
  engine::Result<drivers::Odometry> ReadOdometry() override {
    drivers::Odometry o;
    o.stamp = clock_.Now();
    if (o.stamp >= from_ && o.stamp < to_) o.stalled_since = from_;
    return o;
  }
  void EmergencyStop() override {}
  void ReleaseEmergencyStop() override {}

 private:
  const drivers::ManualClock& clock_;
  engine::Timestamp from_, to_;
};

TEST(RobotLoopStallTest, AStalledBaseIsAFaultEventOnceWhenItBegins) {
  struct Events : TelemetrySubscriber {
    void Deliver(const std::shared_ptr<const StreamMessage>& m) override {
      if (m->topic != "events") return;
      std::lock_guard lock(mu);
      json.push_back(m->json);
    }
    std::mutex mu;
    std::vector<std::string> json;
  };
  drivers::ManualClock clock;
  const engine::Timestamp t0 = clock.Now();
  StallingBase base(clock, t0 + milliseconds(400), t0 + milliseconds(1000));
  TelemetryHub hub;
  auto events = std::make_shared<Events>();
  hub.Subscribe(events);
  // Frames at 0.2 ... 1.2 s; the base stalled at 0.4, 0.6 and 0.8 s.
  ScriptedCamera camera(clock, std::vector<bool>(6, true));
  RobotLoop loop(camera, base, hub, clock, RobotLoop::Options{});
  loop.Start();
  while (!camera.done()) std::this_thread::sleep_for(milliseconds(1));
  loop.Stop();
  std::lock_guard lock(events->mu);
  int stalls = 0;
  for (const std::string& j : events->json) {
    if (j.find("\"event\":\"fault\"") == std::string::npos) continue;
    if (j.find("base: stalled") != std::string::npos) ++stalls;
  }
  EXPECT_EQ(stalls, 1);  // once, when it began, not every frame
}

TEST_F(RobotLoopTest, AnEndedCameraIsPolledAtTheFrameRateNotSpun) {
  camera_ = std::make_unique<ScriptedCamera>(clock_, std::vector<bool>{});
  RobotLoop loop(*camera_, base_, hub_, clock_, RobotLoop::Options{});

  loop.Start();
  std::this_thread::sleep_for(milliseconds(500));
  loop.Stop();

  // 5 Hz for 0.5 s is ~3 polls; spinning would be hundreds (1 ms each).
  EXPECT_LE(camera_->calls(), 10u);
  EXPECT_GE(loop.status().camera_errors, 1u);
}

TEST_F(RobotLoopTest, AFullCommandQueueRefusesInsteadOfBlocking) {
  camera_ = std::make_unique<ScriptedCamera>(clock_, std::vector<bool>{});
  RobotLoop::Options options;
  options.command_queue = 2;
  RobotLoop loop(*camera_, base_, hub_, clock_, options);

  EXPECT_TRUE(loop.Post(Teleop(0.1)));
  EXPECT_TRUE(loop.Post(Teleop(0.1)));
  EXPECT_FALSE(loop.Post(Teleop(0.1)));
  EXPECT_EQ(loop.queue_refused(), 1u);
}

// Teaching through the loop on the simulator: the Teacher gets the base's
// wheel odometry when the base reports it. Observed through the Teacher's
// documented use of it: with odometry, a viewframe is added at least every
// max_viewframe_spacing_m driven (by the wheels), and δ_t is set never to
// trigger here, so the map's viewframe count follows the odometry.
namespace sim = drivers::sim;

using test::SimTimeClock;

// The simulated camera; before each frame (on the loop thread) the scripted
// operator drives straight ahead by teleop for distance_m of true travel,
// then finishes the teach.
class DrivingCamera final : public drivers::CameraSource {
 public:
  DrivingCamera(sim::Simulator& simulator, double distance_m)
      : camera_(simulator), distance_m_(distance_m) {}
  void SetLoop(RobotLoop* loop) { loop_ = loop; }

  engine::Result<engine::Observation> Next(engine::Duration timeout) override {
    if (frames_++ > 0 && !finished_) {
      const drivers::PlanarPose& pose = camera_.last_truth().world_from_body;
      if (!start_) start_ = pose;
      if (std::hypot(pose.x_m - start_->x_m, pose.y_m - start_->y_m) <
          distance_m_) {
        loop_->Post(
            loop_command::Teleop{{.linear_mps = 0.3, .angular_radps = 0.0}});
      } else {
        loop_->Post(loop_command::FinishTeach{1});
        finished_ = true;
      }
    }
    return camera_.Next(timeout);
  }
  double rate_hz() const override { return camera_.rate_hz(); }

 private:
  sim::SimCamera camera_;
  double distance_m_;
  RobotLoop* loop_ = nullptr;
  std::optional<drivers::PlanarPose> start_;
  bool finished_ = false;
  int frames_ = 0;
};

// The simulated base, reporting its wheel odometry as a base would: not at
// all, as it is, or with distances doubled (wheel radii configured twice too
// large), which no true pose could explain.
enum class Wheels { kNone, kAsIs, kDoubled };
class OdometryBase final : public drivers::RobotBase {
 public:
  OdometryBase(sim::Simulator& simulator, Wheels wheels)
      : base_(simulator), wheels_(wheels) {}
  engine::Status Send(const drivers::VelocityCommand& c) override {
    return base_.Send(c);
  }
  engine::Result<drivers::Odometry> ReadOdometry() override {
    if (wheels_ == Wheels::kNone)
      return engine::Unavailable("this base reports no odometry");
    engine::Result<drivers::Odometry> o = base_.ReadOdometry();
    if (o && wheels_ == Wheels::kDoubled) {
      o->odom_from_body.x_m *= 2.0;
      o->odom_from_body.y_m *= 2.0;
    }
    return o;
  }
  void EmergencyStop() override { base_.EmergencyStop(); }
  void ReleaseEmergencyStop() override { base_.ReleaseEmergencyStop(); }

 private:
  sim::SimBase base_;
  Wheels wheels_;
};

// Teaches 2 m straight ahead in indoor-lab through a real RobotLoop and
// returns the map's viewframe count (-1 when the teach did not finish).
int TeachViewframes(Wheels wheels) {
  const std::string dir = ltnav::test::SourceDir() + "/drivers/sim/worlds";
  const sim::World world =
      sim::LoadWorldFile(sim::FindWorldFile("indoor-lab", {dir}).value())
          .value();
  sim::Simulator simulator(world, sim::SimulatorOptions{}, /*seed=*/1);
  DrivingCamera camera(simulator, 2.0);
  OdometryBase base(simulator, wheels);
  SimTimeClock clock(simulator);
  TelemetryHub hub;
  RobotLoop loop(camera, base, hub, clock, RobotLoop::Options{});
  camera.SetLoop(&loop);
  std::mutex mu;
  std::optional<int> viewframes;
  std::string failure;
  loop.SetEventSink([&](LoopEvent e) {
    std::lock_guard lock(mu);
    if (const auto* f = std::get_if<loop_event::TeachFinished>(&e.payload)) {
      viewframes = f->map->viewframe_count();
    }
    if (const auto* f = std::get_if<loop_event::TeachFailed>(&e.payload))
      failure = f->reason;
  });
  auto request = std::make_shared<TeachRequest>();
  request->operation_id = 1;
  request->name = "straight";
  request->checkpoint = false;
  request->options.delta_t_threshold = 1.0;         // δ_t never triggers
  request->options.min_tracked_from_viewframe = 0;  // nor the tracked count
  request->options.min_tracked_fraction = 0.0;      // nor its share
  request->options.max_unrelated_frames = 0;        // nor a lost viewframe
  request->options.max_viewframe_spacing_m = 0.4;   // only the wheels do
  EXPECT_TRUE(loop.Post(loop_command::StartTeach{request}));
  loop.Start();
  const auto deadline =
      std::chrono::steady_clock::now() + std::chrono::seconds(60);
  for (;;) {
    {
      std::lock_guard lock(mu);
      if (viewframes || !failure.empty()) break;
    }
    if (std::chrono::steady_clock::now() > deadline) break;
    std::this_thread::sleep_for(milliseconds(1));
  }
  loop.Stop();
  std::lock_guard lock(mu);
  EXPECT_EQ(failure, "");
  return viewframes.value_or(-1);
}

TEST(RobotLoopTeachTest, TheTeacherGetsTheBasesWheelOdometryWhenItReportsAny) {
  // No odometry: the first viewframe and the goal, nothing between.
  const int none = TeachViewframes(Wheels::kNone);
  // The simulated base's noisy odometry: one every 0.4 m of 2 m, the first
  // and the goal.
  const int as_is = TeachViewframes(Wheels::kAsIs);
  // Doubled distances: twice as many, so it is the base's report the
  // Teacher reads, not the simulator's true pose.
  const int doubled = TeachViewframes(Wheels::kDoubled);
  SCOPED_TRACE("viewframes: none " + std::to_string(none) + ", as is " +
               std::to_string(as_is) + ", doubled " + std::to_string(doubled));
  EXPECT_EQ(none, 2);
  EXPECT_GE(as_is, 5);
  EXPECT_LE(as_is, 8);
  EXPECT_GE(doubled, 2 * as_is - 3);
  EXPECT_LE(doubled, 2 * as_is + 1);
}

}  // namespace
}  // namespace ltnav::server::runtime
