#include "server/runtime/robot_loop.h"

#include <thread>

#include <gtest/gtest.h>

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
      return engine::Error{engine::ErrorCode::kDeadlineExceeded, "no frame", {}};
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
    loop_ = std::make_unique<RobotLoop>(*camera_, base_, hub_, clock_, RobotLoop::Options{});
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
  return {LoopCommand::Kind::kTeleop, {.linear_mps = v, .angular_radps = 0.0}};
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
  Run({true, true, true},
      {{LoopCommand::Kind::kEmergencyStop, {}}, Teleop(0.3)});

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

}  // namespace
}  // namespace ltnav::server::runtime
