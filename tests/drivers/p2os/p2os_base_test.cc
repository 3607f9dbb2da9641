// The P2OS driver against a simulated ARCOS controller on a pseudo-terminal.
// These tests run in real time (a serial driver's timers are the behaviour
// under test); each waits for a condition with a generous deadline. Where a
// test bounds when the driver acts, it counts the driver's cycles on the
// wire (with the keep-alive at one cycle, every cycle sends a packet), not
// wall time: on a loaded machine the io thread may run late, and that is the
// scheduler's doing, not the driver's.

#include "drivers/p2os/p2os_base.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "engine/common/angles.h"
#include "tests/drivers/p2os/arcos_peer.h"
#include "tests/support/temp_dir.h"

namespace ltnav::drivers::p2os {
namespace {

using std::chrono::milliseconds;
using test::ArcosPeer;
using ::testing::ElementsAreArray;

constexpr milliseconds kConnectDeadline{3000};
constexpr milliseconds kEventDeadline{3000};

bool IsCommand(const ArcosPeer::Received& r, Command c) {
  return !r.payload.empty() && r.payload[0] == static_cast<uint8_t>(c);
}

int IntArg(const Bytes& p) {
  const int magnitude = p[2] | (p[3] << 8);
  return p[1] == kArgNegInt ? -magnitude : magnitude;
}

// One driver cycle on the wire, once connected: each cycle sends VEL (with
// RVEL) or, with `pulse` at one cycle, a PULSE.
bool IsCycle(const ArcosPeer::Received& r) {
  return (IsCommand(r, Command::kVel) && r.payload.size() == 4) ||
         (IsCommand(r, Command::kPulse) && r.payload.size() == 1);
}

// Options under which every driver cycle leaves a packet (the keep-alive
// at one cycle), so the peer sees each cycle.
P2osOptions EveryCycleOnTheWire() {
  P2osOptions options;
  options.pulse = options.cycle;
  return options;
}

// steady_clock's own time as the driver's clock, so that the stamps in the
// driver's status compare with the peer's times.
class PeerTimeClock final : public Clock {
 public:
  engine::Timestamp Now() const override {
    return engine::Timestamp(std::chrono::duration_cast<engine::Duration>(
        std::chrono::steady_clock::now().time_since_epoch()));
  }
  static std::chrono::steady_clock::time_point ToPeerTime(engine::Timestamp t) {
    return std::chrono::steady_clock::time_point(
        std::chrono::duration_cast<std::chrono::steady_clock::duration>(
            t.time_since_epoch()));
  }
};

class P2osBaseTest : public ::testing::Test {
 protected:
  P2osBaseTest() : link_(dir_.File("ttyP2OS")) {}

  void StartPeer(bool session_left_open = false) {
    peer_ = std::make_unique<ArcosPeer>(link_, session_left_open);
  }
  void StartDriver(P2osOptions options = {}) {
    options.device = link_;
    options.reconnect_min = milliseconds(50);
    options.reconnect_max = milliseconds(200);
    driver_ = std::make_unique<P2osBase>(options, clock_);
    driver_->Start();
  }
  bool WaitConnected(uint64_t connects = 1) {
    return ArcosPeer::WaitFor(
        [&] {
          const P2osStatus s = driver_->status();
          return s.state == P2osState::kConnected && s.connects >= connects;
        },
        kConnectDeadline);
  }

  ltnav::test::TempDir dir_;
  std::string link_;
  PeerTimeClock clock_;
  std::unique_ptr<ArcosPeer> peer_;
  std::unique_ptr<P2osBase> driver_;
};

// Renews a velocity request every 50 ms, as a client must: the driver's
// deadman drops a request not renewed within its command timeout, so on a
// loaded machine, where the io thread may run later than that, a single
// request can miss the wire entirely.
class Renewer {
 public:
  Renewer(P2osBase& base, double linear_mps, double angular_radps = 0.0)
      : thread_([this, &base, linear_mps, angular_radps](std::stop_token stop) {
          while (!stop.stop_requested()) {
            base.SetVelocity(linear_mps, angular_radps);
            last_ticks_ =
                std::chrono::steady_clock::now().time_since_epoch().count();
            std::this_thread::sleep_for(milliseconds(50));
          }
        }) {}

  // When it last renewed (the epoch before the first).
  std::chrono::steady_clock::time_point last_renewal() const {
    return std::chrono::steady_clock::time_point(
        std::chrono::steady_clock::duration(last_ticks_.load()));
  }

 private:
  std::atomic<std::chrono::steady_clock::rep> last_ticks_{0};
  std::jthread thread_;
};

TEST_F(P2osBaseTest, HandshakeReportsTheRobotsNameTypeAndSubtype) {
  StartPeer();
  StartDriver();

  ASSERT_TRUE(WaitConnected()) << driver_->status().last_error;
  ASSERT_TRUE(ArcosPeer::WaitFor(
      [&] { return peer_->opened() && peer_->received().size() >= 5; },
      kEventDeadline));

  const P2osStatus s = driver_->status();
  EXPECT_EQ(s.robot_name, "Pioneer");
  EXPECT_EQ(s.robot_type, "P3DX");
  EXPECT_EQ(s.robot_subtype, "P3DX-SH");
  EXPECT_TRUE(peer_->opened());
  // SYNC0, SYNC1, SYNC2, OPEN, ENABLE 1 in that order.
  const auto got = peer_->received();
  ASSERT_GE(got.size(), 5u);
  EXPECT_THAT(got[0].payload, ElementsAreArray({0x00}));
  EXPECT_THAT(got[1].payload, ElementsAreArray({0x01}));
  EXPECT_THAT(got[2].payload, ElementsAreArray({0x02}));
  EXPECT_THAT(got[3].payload, ElementsAreArray({0x01}));
  EXPECT_THAT(got[4].payload, ElementsAreArray({0x04, 0x3B, 0x01, 0x00}));
}

TEST_F(P2osBaseTest, ClosesALeftOpenSessionAndSyncsAgain) {
  StartPeer(/*session_left_open=*/true);
  StartDriver();

  ASSERT_TRUE(WaitConnected()) << driver_->status().last_error;

  // A CLOSE (2) before any SYNC1 (1): the old session was closed first.
  const auto got = peer_->received();
  auto first = [&got](uint8_t command) {
    return std::find_if(got.begin(), got.end(), [command](const auto& r) {
      return r.payload.size() == 1 && r.payload[0] == command;
    });
  };
  ASSERT_NE(first(0x02), got.end());
  EXPECT_LT(first(0x02), first(0x01));
}

TEST_F(P2osBaseTest, VelocityCommandsAreByteExactOnTheWire) {
  StartPeer();
  StartDriver();
  ASSERT_TRUE(WaitConnected());

  Renewer renew(*driver_, 0.2, engine::DegToRad(30));

  ASSERT_TRUE(ArcosPeer::WaitFor(
      [&] { return peer_->vel_mmps() == 200 && peer_->rvel_degps() == 30; },
      kEventDeadline));
  bool vel = false, rvel = false;
  for (const auto& r : peer_->received()) {
    vel |= Frame(r.payload) ==
           Bytes{0xFA, 0xFB, 0x06, 0x0B, 0x3B, 0xC8, 0x00, 0xD3, 0x3B};
    rvel |= Frame(r.payload) ==
            Bytes{0xFA, 0xFB, 0x06, 0x15, 0x3B, 0x1E, 0x00, 0x33, 0x3B};
  }
  EXPECT_TRUE(vel);
  EXPECT_TRUE(rvel);
}

TEST_F(P2osBaseTest, ClampsToTheRobotsSpeedLimits) {
  StartPeer();
  StartDriver();
  ASSERT_TRUE(WaitConnected());

  Renewer renew(*driver_, 5.0, -10.0);

  EXPECT_TRUE(ArcosPeer::WaitFor(
      [&] { return peer_->vel_mmps() == 750 && peer_->rvel_degps() == -100; },
      kEventDeadline))
      << peer_->vel_mmps() << " " << peer_->rvel_degps();
}

TEST_F(P2osBaseTest, OdometryFollowsTheRobotsSips) {
  StartPeer();
  StartDriver();
  ASSERT_TRUE(WaitConnected());

  for (int i = 0; i < 20; ++i) {  // drive 1 s at 0.3 m/s, renewing
    driver_->SetVelocity(0.3, 0.0);
    std::this_thread::sleep_for(milliseconds(50));
  }
  ASSERT_TRUE(
      ArcosPeer::WaitFor([&] { return peer_->x_mm() > 150; }, kEventDeadline));
  const double peer_x_m = peer_->x_mm() / 1000.0;
  ASSERT_TRUE(ArcosPeer::WaitFor(
      [&] {
        return std::abs(driver_->status().pose.x_m - peer_->x_mm() / 1000.0) <
               0.05;
      },
      kEventDeadline));

  const P2osStatus s = driver_->status();
  EXPECT_GT(s.pose.x_m, 0.1);
  EXPECT_NEAR(s.pose.x_m, peer_x_m, 0.1);
  EXPECT_NEAR(s.pose.y_m, 0.0, 0.01);
  EXPECT_GT(s.sips, 5u);
  EXPECT_NEAR(s.battery_v, 13.0, 1e-9);
}

TEST_F(P2osBaseTest, StallBitsOfTheSipAreTheOdometrysStallWithItsStart) {
  StartPeer();
  StartDriver();
  ASSERT_TRUE(WaitConnected());
  ASSERT_TRUE(ArcosPeer::WaitFor(
      [&] { return driver_->ReadOdometry().has_value(); }, kEventDeadline));
  EXPECT_FALSE(driver_->ReadOdometry()->stalled_since.has_value());

  peer_->SetStall(false, true);
  ASSERT_TRUE(ArcosPeer::WaitFor(
      [&] { return driver_->ReadOdometry()->stalled_since.has_value(); },
      kEventDeadline));
  const engine::Timestamp since = *driver_->ReadOdometry()->stalled_since;
  // Later SIPs of the same stall keep its start.
  const int sips = peer_->sips_sent();
  ASSERT_TRUE(ArcosPeer::WaitFor([&] { return peer_->sips_sent() >= sips + 2; },
                                 kEventDeadline));
  const engine::Result<Odometry> still = driver_->ReadOdometry();
  ASSERT_TRUE(still->stalled_since.has_value());
  EXPECT_EQ(*still->stalled_since, since);
  EXPECT_LE(since, still->stamp);

  peer_->SetStall(false, false);
  EXPECT_TRUE(ArcosPeer::WaitFor(
      [&] { return !driver_->ReadOdometry()->stalled_since.has_value(); },
      kEventDeadline));
}

// The index of the first VEL with argument `value` in got[from...].
std::optional<size_t> FindVel(const std::vector<ArcosPeer::Received>& got,
                              int value, size_t from) {
  for (size_t i = from; i < got.size(); ++i) {
    if (IsCommand(got[i], Command::kVel) && got[i].payload.size() == 4 &&
        IntArg(got[i].payload) == value) {
      return i;
    }
  }
  return std::nullopt;
}

TEST_F(P2osBaseTest, UnrenewedCommandBecomesZeroVelocityOnTheWire) {
  using Steady = std::chrono::steady_clock;
  StartPeer();
  P2osOptions options = EveryCycleOnTheWire();
  // The deadman alone: SIPs that come late on a loaded machine must not
  // zero the request first (that is the stale rule, tested further down).
  options.sip_stale = options.sip_timeout = milliseconds(10000);
  StartDriver(options);
  ASSERT_TRUE(WaitConnected());

  // One request, never renewed. An io thread that runs later than the
  // command timeout finds it expired and rightly sends nothing but zero;
  // then there is nothing to measure, so the test asks again.
  Steady::time_point requested{};
  uint64_t timeouts_before = 0;
  std::optional<size_t> sent;  // the VEL 200 in received()
  for (int attempt = 0; attempt < 5 && !sent; ++attempt) {
    timeouts_before = driver_->status().command_timeouts;
    requested = Steady::now();
    driver_->SetVelocity(0.2, 0.0);
    ASSERT_TRUE(ArcosPeer::WaitFor(
        [&] { return driver_->status().command_timeouts > timeouts_before; },
        kEventDeadline));
    const auto got = peer_->received();
    size_t from = 0;
    while (from < got.size() && got[from].at <= requested) ++from;
    sent = FindVel(got, 200, from);
  }
  ASSERT_TRUE(sent) << "the io thread never saw a fresh request";
  std::optional<size_t> zero;
  ASSERT_TRUE(ArcosPeer::WaitFor(
      [&] { return (zero = FindVel(peer_->received(), 0, *sent)).has_value(); },
      kEventDeadline));
  const auto got = peer_->received();

  // The driver's promise: zero at its first cycle after the timeout. Its
  // cycles are at least one cycle apart, so at most timeout / cycle of them
  // come between the one that sent the request and the one that zeroes it,
  // however late they run.
  int cycles_between = 0;
  for (size_t i = *sent + 1; i < *zero; ++i) cycles_between += IsCycle(got[i]);
  EXPECT_LE(cycles_between, options.command_timeout / options.cycle);
  // And never early: the request holds for the whole timeout.
  EXPECT_GT(got[*zero].at - requested, options.command_timeout);
  EXPECT_EQ(driver_->status().command_timeouts, timeouts_before + 1);
}

TEST_F(P2osBaseTest, CorruptedSipsAreCountedAndDropped) {
  StartPeer();
  StartDriver();
  ASSERT_TRUE(WaitConnected());

  peer_->CorruptNextSips(3);

  ASSERT_TRUE(ArcosPeer::WaitFor(
      [&] { return driver_->status().bad_checksums >= 3; }, kEventDeadline));
  EXPECT_EQ(driver_->status().state, P2osState::kConnected);
}

TEST_F(P2osBaseTest, SilentRobotIsReportedLostAndReconnected) {
  StartPeer();
  P2osOptions options;
  options.sip_timeout = milliseconds(400);
  StartDriver(options);
  ASSERT_TRUE(WaitConnected());

  peer_->SetSilent(true);
  ASSERT_TRUE(ArcosPeer::WaitFor(
      [&] { return driver_->status().state != P2osState::kConnected; },
      kEventDeadline));
  EXPECT_THAT(driver_->status().last_error, ::testing::HasSubstr("no SIP"));
  EXPECT_TRUE(ArcosPeer::WaitFor(
      [&] {
        const auto got = peer_->received();
        return std::any_of(got.begin(), got.end(), [](const auto& r) {
          return IsCommand(r, Command::kStop);
        });
      },
      kEventDeadline));

  peer_->SetSilent(false);
  EXPECT_TRUE(WaitConnected(/*connects=*/2)) << driver_->status().last_error;
}

TEST_F(P2osBaseTest, HangUpIsReportedAndTheDriverComesBackWithTheLine) {
  StartPeer();
  StartDriver();
  ASSERT_TRUE(WaitConnected());

  peer_->HangUp();
  ASSERT_TRUE(ArcosPeer::WaitFor(
      [&] { return driver_->status().state == P2osState::kDisconnected; },
      kEventDeadline));
  EXPECT_FALSE(driver_->status().last_error.empty());

  peer_->ComeBack();
  EXPECT_TRUE(WaitConnected(/*connects=*/2)) << driver_->status().last_error;
}

TEST_F(P2osBaseTest, EmergencyStopLatchesUntilReleased) {
  StartPeer();
  StartDriver();
  ASSERT_TRUE(WaitConnected());
  {
    Renewer renew(*driver_, 0.3);
    ASSERT_TRUE(ArcosPeer::WaitFor([&] { return peer_->vel_mmps() == 300; },
                                   kEventDeadline));
  }

  driver_->EmergencyStop();
  ASSERT_TRUE(ArcosPeer::WaitFor([&] { return peer_->vel_mmps() == 0; },
                                 kEventDeadline));
  driver_->SetVelocity(0.3, 0.0);  // ignored while latched
  std::this_thread::sleep_for(milliseconds(300));
  EXPECT_EQ(peer_->vel_mmps(), 0);
  const auto got = peer_->received();
  EXPECT_TRUE(std::any_of(got.begin(), got.end(), [](const auto& r) {
    return IsCommand(r, Command::kEStop);
  }));
  EXPECT_TRUE(driver_->status().estopped);

  driver_->ReleaseEmergencyStop();
  Renewer renew(*driver_, 0.3);
  EXPECT_TRUE(ArcosPeer::WaitFor([&] { return peer_->vel_mmps() == 300; },
                                 kEventDeadline));
}

TEST_F(P2osBaseTest, StopSendsStopThenClose) {
  StartPeer();
  StartDriver();
  ASSERT_TRUE(WaitConnected());
  driver_->SetVelocity(0.2, 0.0);
  ASSERT_TRUE(ArcosPeer::WaitFor([&] { return peer_->vel_mmps() == 200; },
                                 kEventDeadline));

  driver_->Stop();

  ASSERT_TRUE(
      ArcosPeer::WaitFor([&] { return !peer_->opened(); }, kEventDeadline));
  const auto got = peer_->received();
  ASSERT_GE(got.size(), 2u);
  EXPECT_TRUE(IsCommand(got[got.size() - 2], Command::kStop));
  EXPECT_THAT(got.back().payload, ElementsAreArray({0x02}));
  EXPECT_EQ(peer_->vel_mmps(), 0);
  EXPECT_EQ(driver_->status().state, P2osState::kStopped);
}

TEST_F(P2osBaseTest, MissingDeviceIsReportedAndRetried) {
  StartDriver();  // no peer yet: the link does not exist

  ASSERT_TRUE(ArcosPeer::WaitFor(
      [&] { return !driver_->status().last_error.empty(); }, kEventDeadline));
  EXPECT_THAT(driver_->status().last_error,
              ::testing::HasSubstr("cannot open"));

  StartPeer();
  EXPECT_TRUE(WaitConnected()) << driver_->status().last_error;
}

TEST(P2osOptions, ValidateNamesTheField) {
  P2osOptions options;
  options.baud = 12345;

  const engine::Status s = options.Validate();

  ASSERT_FALSE(s.has_value());
  EXPECT_EQ(s.error().pointer, "/baud");
  EXPECT_THAT(s.error().message, ::testing::HasSubstr("got 12345"));
}

TEST(P2osOptions, ValidateNamesTheSpeedLimitInsideParams) {
  P2osOptions options;
  options.params.max_speed_mps = 0.0;

  const engine::Status s = options.Validate();

  ASSERT_FALSE(s.has_value());
  EXPECT_EQ(s.error().message, "params.max_speed_mps must be > 0, got 0");
  EXPECT_EQ(s.error().pointer, "/params/max_speed_mps");
}

}  // namespace
}  // namespace ltnav::drivers::p2os

namespace ltnav::drivers::p2os {
namespace {

TEST_F(P2osBaseTest, ServesTheRobotBaseInterface) {
  StartPeer();
  StartDriver();
  RobotBase& base = *driver_;
  ASSERT_TRUE(WaitConnected());
  ASSERT_TRUE(ArcosPeer::WaitFor(
      [&] { return base.ReadOdometry().has_value(); }, kEventDeadline));

  EXPECT_TRUE(base.Send({.linear_mps = 0.1, .angular_radps = 0.0}).has_value());
  EXPECT_TRUE(ArcosPeer::WaitFor([&] { return peer_->vel_mmps() == 100; },
                                 kEventDeadline));
  EXPECT_EQ(base.Send({.linear_mps = NAN, .angular_radps = 0.0}).error().code,
            engine::ErrorCode::kInvalidArgument);
  base.EmergencyStop();
  EXPECT_EQ(base.Send({.linear_mps = 0.1, .angular_radps = 0.0}).error().code,
            engine::ErrorCode::kFailedPrecondition);
}

TEST(P2osBase, RefusesMotionAndOdometryWhileDisconnected) {
  ltnav::test::TempDir dir;
  SteadyClock clock;
  P2osOptions options;
  options.device = dir.File("no-such-tty");
  P2osBase base(options, clock);
  base.Start();

  const engine::Status sent =
      base.Send({.linear_mps = 0.2, .angular_radps = 0.0});
  const auto odometry = base.ReadOdometry();

  ASSERT_FALSE(sent.has_value());
  EXPECT_EQ(sent.error().code, engine::ErrorCode::kFailedPrecondition);
  ASSERT_FALSE(odometry.has_value());
  EXPECT_EQ(odometry.error().code, engine::ErrorCode::kUnavailable);
}

}  // namespace
}  // namespace ltnav::drivers::p2os

// Faults on the serial line. The promise under test: zero velocity on the
// wire within 0.5 s of a fault, reconnection with back-off, and no motion
// on a new link (or after the robot answers again) until a new command.
// Bounds come from the driver's options and the state the peer sampled
// (when its last SIP left), not from how fast this machine schedules.
namespace ltnav::drivers::p2os {
namespace {

using Clock = std::chrono::steady_clock;
// The promise, from the fault to zero velocity on the wire.
constexpr milliseconds kFaultToZero{500};

// Renews a velocity every 50 ms (as the robot loop would) until destroyed.
// The first VEL with argument `value` the peer received after `after`.
std::optional<Clock::time_point> FirstVel(const ArcosPeer& peer, int value,
                                          Clock::time_point after) {
  for (const auto& r : peer.received()) {
    if (r.at > after && IsCommand(r, Command::kVel) && r.payload.size() == 4 &&
        IntArg(r.payload) == value) {
      return r.at;
    }
  }
  return std::nullopt;
}

// How many driver cycles (IsCycle) arrived after `after`.
int CyclesAfter(const ArcosPeer& peer, Clock::time_point after) {
  int n = 0;
  for (const auto& r : peer.received()) n += r.at > after && IsCycle(r);
  return n;
}

// Whether any VEL or RVEL other than zero arrived after `after`.
bool AnyMotionAfter(const ArcosPeer& peer, Clock::time_point after) {
  for (const auto& r : peer.received()) {
    if (r.at > after &&
        (IsCommand(r, Command::kVel) || IsCommand(r, Command::kRvel)) &&
        r.payload.size() == 4 && IntArg(r.payload) != 0) {
      return true;
    }
  }
  return false;
}

TEST_F(P2osBaseTest, LineNoiseAndBrokenSipsNeverDropTheLinkOrTheCommand) {
  StartPeer();
  StartDriver();
  ASSERT_TRUE(WaitConnected());
  Renewer renew(*driver_, 0.2);
  ASSERT_TRUE(ArcosPeer::WaitFor([&] { return peer_->vel_mmps() == 200; },
                                 kEventDeadline));
  const uint64_t sips_before = driver_->status().sips;
  const uint64_t timeouts_before = driver_->status().command_timeouts;
  const Clock::time_point faults = Clock::now();

  peer_->InjectNoise(40);
  peer_->CorruptNextSips(2);
  ASSERT_TRUE(ArcosPeer::WaitFor(
      [&] { return driver_->status().bad_checksums >= 2; }, kEventDeadline));
  peer_->SplitNextSips(3);  // reassembled from two reads
  ASSERT_TRUE(ArcosPeer::WaitFor(
      [&] { return driver_->status().sips >= sips_before + 5; },
      kEventDeadline));
  peer_->TruncateNextSips(1);  // half a packet, then the next whole one
  peer_->InjectNoise(17);
  const uint64_t sips_mid = driver_->status().sips;
  ASSERT_TRUE(ArcosPeer::WaitFor(
      [&] { return driver_->status().sips >= sips_mid + 3; }, kEventDeadline));

  // The command flows on the same link.
  EXPECT_TRUE(ArcosPeer::WaitFor(
      [&] { return peer_->vel_mmps() == 200 && driver_->health().drivable(); },
      kEventDeadline));
  const P2osStatus s = driver_->status();
  EXPECT_EQ(s.state, P2osState::kConnected);
  EXPECT_EQ(s.connects, 1u);  // never lost
  EXPECT_GE(s.skipped_bytes, 40u + 17u);
  EXPECT_GE(s.bad_checksums, 2u);
  // And it held throughout, unless the driver itself zeroed it for a reason
  // it records: no whole SIP for sip_stale (two broken ones in a row leave a
  // 300 ms gap, which a cycle may see) or a renewal that came late (a loaded
  // machine), by the deadman.
  if (s.last_error.empty() && s.command_timeouts == timeouts_before) {
    EXPECT_FALSE(FirstVel(*peer_, 0, faults).has_value());
  }
  ASSERT_TRUE(driver_->health().battery_v.has_value());
  EXPECT_NEAR(*driver_->health().battery_v, 13.0, 1e-9);
}

TEST_F(P2osBaseTest, AControllerThatStopsAnsweringGetsZeroWithinHalfASecond) {
  StartPeer();
  const P2osOptions options = EveryCycleOnTheWire();
  StartDriver(options);
  ASSERT_TRUE(WaitConnected());
  std::optional<Renewer> renew(std::in_place, *driver_, 0.3);
  ASSERT_TRUE(ArcosPeer::WaitFor([&] { return peer_->vel_mmps() == 300; },
                                 kEventDeadline));
  // The command can arrive before the first SIP is out; the bound below is
  // counted from the last SIP, so there must be one.
  const int sips_at_command = peer_->sips_sent();
  ASSERT_TRUE(ArcosPeer::WaitFor(
      [&] { return peer_->sips_sent() > sips_at_command; }, kEventDeadline));

  peer_->SetSilent(true);  // still reads what the driver sends
  std::optional<Clock::time_point> zero_at;
  ASSERT_TRUE(ArcosPeer::WaitFor(
      [&] {
        return (zero_at = FirstVel(*peer_, 0, peer_->last_sip_at()))
            .has_value();
      },
      kEventDeadline));

  // The driver's rule: zero at its first cycle more than sip_stale after it
  // read the last SIP (`read_at`, its own stamp). Counted in its cycles,
  // which are at least one cycle apart: those between the peer's last look
  // at the line and `read_at`, and those after it while the SIPs were not
  // yet stale — each span one per cycle, plus one.
  const Clock::time_point looked = peer_->looked_before_last_sip();
  const Clock::time_point read_at =
      PeerTimeClock::ToPeerTime(driver_->status().pose_stamp);
  ASSERT_GE(read_at, looked);
  const int most = static_cast<int>((read_at - looked) / options.cycle + 1 +
                                    options.sip_stale / options.cycle + 1);
  int cycles = 0;
  for (const auto& r : peer_->received()) {
    cycles += r.at > peer_->last_sip_at() && r.at < *zero_at && IsCycle(r);
  }
  EXPECT_LE(cycles, most) << "looked " << (read_at - looked).count()
                          << " ns before the driver read the last SIP";
  // With its cycles on time that is sip_stale plus one cycle after the last
  // SIP: inside the promise.
  EXPECT_LE(options.sip_stale + options.cycle, kFaultToZero);
  EXPECT_FALSE(driver_->health().drivable());

  // Renewals while the robot is silent change nothing on the wire: one
  // after the zero, then two cycles after it (or the link dropped first,
  // at sip_timeout, if the renewer ran late).
  ASSERT_TRUE(ArcosPeer::WaitFor(
      [&] { return renew->last_renewal() > *zero_at; }, kEventDeadline));
  const Clock::time_point renewed = renew->last_renewal();
  ASSERT_TRUE(ArcosPeer::WaitFor(
      [&] {
        return CyclesAfter(*peer_, renewed) >= 2 ||
               driver_->status().state != P2osState::kConnected;
      },
      kEventDeadline));
  EXPECT_FALSE(AnyMotionAfter(*peer_, *zero_at));
  renew.reset();  // the robot loop stops asking (its repeat pauses)

  // After sip_timeout: STOP, the line closed and reopened; the robot answers
  // again and nothing moves until the next command, for longer than the
  // deadman holds one (counted in the driver's cycles on the new link).
  ASSERT_TRUE(ArcosPeer::WaitFor(
      [&] { return driver_->status().state != P2osState::kConnected; },
      kEventDeadline));
  peer_->SetSilent(false);
  ASSERT_TRUE(WaitConnected(/*connects=*/2)) << driver_->status().last_error;
  const Clock::time_point reconnected = Clock::now();
  const int deadman_cycles =
      static_cast<int>(options.command_timeout / options.cycle + 1);
  ASSERT_TRUE(ArcosPeer::WaitFor(
      [&] { return CyclesAfter(*peer_, reconnected) >= deadman_cycles; },
      kEventDeadline));
  EXPECT_FALSE(AnyMotionAfter(*peer_, *zero_at));
  EXPECT_EQ(peer_->vel_mmps(), 0);

  Renewer command(*driver_, 0.2);  // the operator's command, renewed
  EXPECT_TRUE(ArcosPeer::WaitFor(
      [&] { return FirstVel(*peer_, 200, reconnected).has_value(); },
      kEventDeadline));
}

TEST_F(P2osBaseTest, AShortSilenceDoesNotResumeTheCommandFromBeforeIt) {
  StartPeer();
  StartDriver();
  ASSERT_TRUE(WaitConnected());
  driver_->SetVelocity(0.3, 0.0);  // one request, fresh for 0.5 s
  ASSERT_TRUE(ArcosPeer::WaitFor([&] { return peer_->vel_mmps() == 300; },
                                 kEventDeadline));

  peer_->SetSilent(true);
  const Clock::time_point fault = Clock::now();
  ASSERT_TRUE(ArcosPeer::WaitFor([&] { return driver_->status().unresponsive; },
                                 kEventDeadline));
  peer_->SetSilent(false);  // back before sip_timeout: the same link
  ASSERT_TRUE(ArcosPeer::WaitFor(
      [&] { return !driver_->status().unresponsive; }, kEventDeadline));
  std::this_thread::sleep_for(milliseconds(300));

  EXPECT_EQ(driver_->status().connects, 1u);
  EXPECT_TRUE(FirstVel(*peer_, 0, fault).has_value());
  EXPECT_FALSE(AnyMotionAfter(*peer_, fault));
  EXPECT_EQ(peer_->vel_mmps(), 0);
}

TEST_F(P2osBaseTest,
       AnUnplugMidDriveStopsAndAReplugReconnectsWithBackOffAtRest) {
  StartPeer();
  StartDriver();  // reconnect back-off 50 ms doubling to 200 ms
  ASSERT_TRUE(WaitConnected());
  std::optional<Renewer> renew(std::in_place, *driver_, 0.3);
  ASSERT_TRUE(ArcosPeer::WaitFor([&] { return peer_->vel_mmps() == 300; },
                                 kEventDeadline));
  const uint64_t attempts_before = driver_->status().open_attempts;

  peer_->HangUp();  // the pty master closes: the cable is out
  const Clock::time_point fault = Clock::now();
  ASSERT_TRUE(ArcosPeer::WaitFor(
      [&] {
        const P2osStatus s = driver_->status();
        return s.state != P2osState::kConnected &&
               s.commanded_linear_mps == 0.0;
      },
      kEventDeadline));
  EXPECT_LE(Clock::now() - fault, kFaultToZero);
  EXPECT_EQ(driver_->health().link, BaseHealth::Link::kDisconnected);
  renew.reset();  // the robot loop stops asking (its repeat pauses)
  std::this_thread::sleep_for(milliseconds(1200));  // unplugged for a while

  // Back-off: the delays 50, 100, 200, 200, ... ms between attempts bound
  // how many fit in the time unplugged (plus the one at the loss).
  const auto unplugged = Clock::now() - fault;
  int most = 1;
  for (milliseconds waited{0}, delay{50}; waited + delay <= unplugged;
       waited += delay, delay = std::min(delay * 2, milliseconds(200))) {
    ++most;
  }
  const uint64_t attempts = driver_->status().open_attempts - attempts_before;
  EXPECT_GE(attempts, 2u);
  EXPECT_LE(attempts, static_cast<uint64_t>(most));
  EXPECT_THAT(driver_->status().last_error,
              ::testing::HasSubstr("cannot open"));

  peer_->ComeBack();  // replugged
  ASSERT_TRUE(WaitConnected(/*connects=*/2)) << driver_->status().last_error;
  const Clock::time_point reconnected = Clock::now();
  std::this_thread::sleep_for(milliseconds(700));  // > the 0.5 s deadman
  EXPECT_FALSE(AnyMotionAfter(*peer_, fault));
  EXPECT_TRUE(
      FirstVel(*peer_, 0, fault).has_value());  // the new link starts at zero
  EXPECT_TRUE(driver_->health().drivable());

  Renewer command(*driver_, 0.2);  // the operator's command, renewed
  EXPECT_TRUE(ArcosPeer::WaitFor(
      [&] { return FirstVel(*peer_, 200, reconnected).has_value(); },
      kEventDeadline));
}

TEST(P2osBase, HealthSaysNeverConnectedUntilTheFirstHandshake) {
  ltnav::test::TempDir dir;
  SteadyClock clock;
  P2osOptions options;
  options.device = dir.File("no-such-tty");
  P2osBase base(options, clock);
  base.Start();

  ASSERT_TRUE(ArcosPeer::WaitFor(
      [&] { return !base.health().last_error.empty(); }, kEventDeadline));
  const BaseHealth h = base.health();
  EXPECT_EQ(h.link, BaseHealth::Link::kNeverConnected);
  EXPECT_FALSE(h.drivable());
  EXPECT_FALSE(h.battery_v.has_value());
  EXPECT_EQ(h.connects, 0u);
}

}  // namespace
}  // namespace ltnav::drivers::p2os
