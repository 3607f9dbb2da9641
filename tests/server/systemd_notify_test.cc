#include "server/systemd_notify.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "drivers/clock.h"
#include "server/runtime/robot_loop.h"
#include "tests/support/notify_socket.h"
#include "tests/support/temp_dir.h"

namespace ltnav::server {
namespace {

using std::chrono::microseconds;
using std::chrono::milliseconds;
using test::NotifySocket;
using test::ScopedEnv;

std::string AbstractName() {
  return "@ltnav-notify-test-" + std::to_string(getpid()) + "-" +
         ::testing::UnitTest::GetInstance()->current_test_info()->name();
}

TEST(SystemdNotifier, SendsOneDatagramToAPathSocket) {
  test::TempDir dir;
  NotifySocket systemd(dir.File("notify"));
  SystemdNotifier notifier(systemd.name(), std::nullopt);

  ASSERT_TRUE(notifier.enabled()) << notifier.error();
  ASSERT_TRUE(notifier.Notify("READY=1\nSTATUS=serving"));

  EXPECT_EQ(systemd.Receive(milliseconds(1000)), "READY=1\nSTATUS=serving");
}

TEST(SystemdNotifier, SendsToAnAbstractSocket) {
  NotifySocket systemd(AbstractName());
  SystemdNotifier notifier(systemd.name(), std::nullopt);

  ASSERT_TRUE(notifier.Notify("STOPPING=1"));

  EXPECT_EQ(systemd.Receive(milliseconds(1000)), "STOPPING=1");
}

TEST(SystemdNotifier, DisabledSendsNothingAndSucceeds) {
  SystemdNotifier notifier;

  EXPECT_FALSE(notifier.enabled());
  EXPECT_TRUE(notifier.Notify("READY=1"));
  EXPECT_EQ(notifier.error(), "");
}

TEST(SystemdNotifier, ARelativeOrOversizedSocketNameIsNamedAndDisables) {
  SystemdNotifier relative("notify", std::nullopt);
  SystemdNotifier huge(std::string("/").append(200, 'x'), std::nullopt);

  EXPECT_FALSE(relative.enabled());
  EXPECT_EQ(
      relative.error(),
      "NOTIFY_SOCKET must be an absolute path or start with '@', got 'notify'");
  EXPECT_FALSE(huge.enabled());
  EXPECT_NE(huge.error().find("does not fit"), std::string::npos);
}

TEST(SystemdNotifier, ASocketNobodyListensOnIsAnError) {
  test::TempDir dir;
  SystemdNotifier notifier(dir.File("nobody-here"), std::nullopt);

  const engine::Status s = notifier.Notify("READY=1");

  ASSERT_FALSE(s);
  EXPECT_NE(s.error().message.find("cannot notify systemd at " +
                                   dir.File("nobody-here")),
            std::string::npos);
}

TEST(SystemdNotifier,
     FromEnvironmentReadsTheSocketAndTheWatchdogForThisProcess) {
  ScopedEnv socket("NOTIFY_SOCKET", "@ltnav-env");
  ScopedEnv usec("WATCHDOG_USEC", "10000000");
  {
    ScopedEnv pid("WATCHDOG_PID", std::nullopt);
    auto notifier = SystemdNotifier::FromEnvironment();
    EXPECT_TRUE(notifier->enabled());
    EXPECT_EQ(notifier->socket(), "@ltnav-env");
    EXPECT_EQ(notifier->watchdog_timeout(), microseconds(10000000));
  }
  {
    ScopedEnv pid("WATCHDOG_PID", std::to_string(getpid()));
    EXPECT_EQ(SystemdNotifier::FromEnvironment()->watchdog_timeout(),
              microseconds(10000000));
  }
  {
    // The watchdog of a parent that passed its environment on is not ours.
    ScopedEnv pid("WATCHDOG_PID", std::to_string(getppid()));
    EXPECT_EQ(SystemdNotifier::FromEnvironment()->watchdog_timeout(),
              std::nullopt);
  }
}

TEST(SystemdNotifier, FromEnvironmentNamesAMalformedWatchdogAndIgnoresIt) {
  ScopedEnv socket("NOTIFY_SOCKET", "@ltnav-env");
  ScopedEnv usec("WATCHDOG_USEC", "10s");
  ScopedEnv pid("WATCHDOG_PID", std::nullopt);

  auto notifier = SystemdNotifier::FromEnvironment();

  EXPECT_TRUE(notifier->enabled());
  EXPECT_EQ(notifier->watchdog_timeout(), std::nullopt);
  EXPECT_EQ(
      notifier->error(),
      "WATCHDOG_USEC must be a positive number of microseconds, got '10s'");
}

TEST(SystemdNotifier, WithoutTheSocketVariableNothingIsEnabled) {
  ScopedEnv socket("NOTIFY_SOCKET", std::nullopt);
  ScopedEnv usec("WATCHDOG_USEC", "10000000");

  auto notifier = SystemdNotifier::FromEnvironment();

  EXPECT_FALSE(notifier->enabled());
  EXPECT_EQ(notifier->error(), "");
}

TEST(WatchdogPingInterval, IsHalfTheTimeout) {
  EXPECT_EQ(WatchdogPingInterval(std::chrono::seconds(10)),
            std::chrono::seconds(5));
  EXPECT_EQ(WatchdogPingInterval(microseconds(1)), microseconds(1));
}

// The feeding rule, sample by sample: a ping only for a heartbeat that moved.
TEST(WatchdogFeeder, PingsOnlyWhenTheHeartbeatMovedSinceTheLastSample) {
  test::TempDir dir;
  NotifySocket systemd(dir.File("notify"));
  SystemdNotifier notifier(systemd.name(), microseconds(1000000));
  uint64_t beats = 7;
  WatchdogFeeder feeder(
      notifier, "robot loop", [&beats] { return beats; }, microseconds(500000));

  EXPECT_FALSE(feeder.Check());  // no beat since construction
  EXPECT_EQ(systemd.Receive(milliseconds(200)), "STATUS=robot loop stalled");
  beats = 9;
  EXPECT_TRUE(feeder.Check());
  EXPECT_EQ(systemd.Receive(milliseconds(200)), "WATCHDOG=1\nSTATUS=serving");
  beats = 10;
  EXPECT_TRUE(feeder.Check());
  EXPECT_EQ(systemd.Receive(milliseconds(200)), "WATCHDOG=1");
  EXPECT_FALSE(feeder.Check());  // 10 again: stalled
  EXPECT_EQ(systemd.Receive(milliseconds(200)), "STATUS=robot loop stalled");
  EXPECT_FALSE(feeder.Check());
  EXPECT_EQ(systemd.Receive(milliseconds(100)), std::nullopt);  // said once
  EXPECT_EQ(feeder.pings(), 2u);
}

TEST(WatchdogFeeder, TheNudgeRunsAfterEverySample) {
  SystemdNotifier notifier;
  std::atomic<uint64_t> ticks{0};
  int nudges = 0;
  WatchdogFeeder feeder(
      notifier, "io thread", [&ticks] { return ticks.load(); },
      microseconds(1000),
      [&] {
        ++nudges;
        ++ticks;  // the io thread ran the tick at once
      });

  EXPECT_FALSE(feeder.Check());
  EXPECT_TRUE(feeder.Check());
  EXPECT_TRUE(feeder.Check());
  EXPECT_EQ(nudges, 3);
}

// A camera whose Next() blocks for good once told to: a driver stuck in a
// read, the kind of hang the watchdog is for (the loop thread never comes
// back to count an iteration).
class HangingCamera : public drivers::CameraSource {
 public:
  engine::Result<engine::Observation> Next(engine::Duration) override {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait(lock, [this] { return !hang_; });
    lock.unlock();
    std::this_thread::sleep_for(milliseconds(10));
    engine::Observation o;
    o.landmarks.resize(3);
    return o;
  }
  double rate_hz() const override { return 100.0; }
  void Hang(bool hang) {
    {
      std::lock_guard<std::mutex> lock(mu_);
      hang_ = hang;
    }
    cv_.notify_all();
  }

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  bool hang_ = false;
};

class StillBase : public drivers::RobotBase {
 public:
  engine::Status Send(const drivers::VelocityCommand&) override { return {}; }
  engine::Result<drivers::Odometry> ReadOdometry() override {
    return engine::Unavailable("none");
  }
  void EmergencyStop() override {}
  void ReleaseEmergencyStop() override {}
};

// How many datagrams saying WATCHDOG=1 arrive within `window`.
int PingsWithin(NotifySocket& systemd, milliseconds window) {
  int pings = 0;
  const auto end = std::chrono::steady_clock::now() + window;
  while (true) {
    const auto left = std::chrono::duration_cast<milliseconds>(
        end - std::chrono::steady_clock::now());
    if (left.count() <= 0) break;
    std::optional<std::string> d = systemd.Receive(left);
    if (!d) break;
    if (d->find("WATCHDOG=1") != std::string::npos) ++pings;
  }
  return pings;
}

TEST(WatchdogFeeder, AHungRobotLoopStopsThePingsAndAResumedOneRestartsThem) {
  test::TempDir dir;
  NotifySocket systemd(dir.File("notify"));
  SystemdNotifier notifier(systemd.name(), microseconds(100000));
  HangingCamera camera;
  StillBase base;
  runtime::TelemetryHub hub;
  drivers::SteadyClock clock;
  runtime::RobotLoop loop(camera, base, hub, clock,
                          runtime::RobotLoop::Options{});
  loop.Start();
  WatchdogFeeder feeder(notifier, "robot loop", LoopHeartbeat(loop),
                        WatchdogPingInterval(microseconds(100000)));  // 50 ms
  feeder.Start();

  const int beating = PingsWithin(systemd, milliseconds(500));
  camera.Hang(true);
  // The sample in flight when the loop stopped may still see its last beats.
  (void)PingsWithin(systemd, milliseconds(150));
  const int hung = PingsWithin(systemd, milliseconds(500));
  camera.Hang(false);
  const int resumed = PingsWithin(systemd, milliseconds(500));
  feeder.Stop();
  loop.Stop();

  EXPECT_GE(beating, 5) << "about 10 samples of 50 ms in 0.5 s";
  EXPECT_EQ(hung, 0);
  EXPECT_GE(resumed, 5);
}

}  // namespace
}  // namespace ltnav::server
