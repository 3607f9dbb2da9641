// The UDP velocity base against a robot stand-in: a plain UDP socket on
// loopback. Real time (the driver's period and deadman are the behaviour).

#include "drivers/udp/udp_base.h"

#include <arpa/inet.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdio>
#include <thread>

namespace ltnav::drivers::udp {
namespace {

using std::chrono::milliseconds;

constexpr milliseconds kReceiveDeadline{2000};

// A UDP socket bound to `address`:0 standing in for the robot.
class FakeRobot {
 public:
  explicit FakeRobot(const char* address = "127.0.0.1") {
    fd_ = socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    inet_pton(AF_INET, address, &a.sin_addr);
    bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a));
    socklen_t len = sizeof(a);
    getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
  }
  ~FakeRobot() { close(fd_); }

  // The next datagram, or "" at the deadline. Remembers the sender.
  std::string Receive(milliseconds timeout = kReceiveDeadline) {
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, static_cast<int>(timeout.count())) <= 0) return {};
    char buf[512];
    socklen_t len = sizeof(peer_);
    const ssize_t n = recvfrom(fd_, buf, sizeof(buf), 0,
                               reinterpret_cast<sockaddr*>(&peer_), &len);
    return n > 0 ? std::string(buf, static_cast<size_t>(n)) : std::string();
  }
  // Receives until a datagram satisfies `want`; "" at the deadline.
  std::string ReceiveUntil(const std::function<bool(const std::string&)>& want,
                           milliseconds timeout = kReceiveDeadline) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      const std::string d = Receive(milliseconds(50));
      if (!d.empty() && want(d)) return d;
    }
    return {};
  }
  void Reply(const std::string& datagram) {
    sendto(fd_, datagram.data(), datagram.size(), 0,
           reinterpret_cast<sockaddr*>(&peer_), sizeof(peer_));
  }
  int port() const { return port_; }
  const sockaddr_in& peer() const { return peer_; }
  int fd() const { return fd_; }

 private:
  int fd_ = -1;
  int port_ = 0;
  sockaddr_in peer_{};
};

double LinearOf(const std::string& cmdvel) {
  unsigned long long seq = 0;
  double linear = 0, angular = 0;
  std::sscanf(cmdvel.c_str(), "CMDVEL %llu %lf %lf", &seq, &linear, &angular);
  return linear;
}

TEST(UdpWireFormat, FormatsCmdVel) {
  EXPECT_EQ(FormatCmdVel(7, 0.2, -0.1), "CMDVEL 7 0.200000 -0.100000\n");
}

TEST(UdpWireFormat, ParsesOdomAndRefusesGarbage) {
  const auto odom = ParseOdom("ODOM 3 1.5 -2 0.25 0.3 0.1\n");
  ASSERT_TRUE(odom.has_value());
  EXPECT_EQ(odom->seq, 3u);
  EXPECT_DOUBLE_EQ(odom->x_m, 1.5);
  EXPECT_DOUBLE_EQ(odom->y_m, -2.0);
  EXPECT_DOUBLE_EQ(odom->yaw_rad, 0.25);

  EXPECT_FALSE(ParseOdom("ODOM 3 1.5 -2").has_value());
  EXPECT_FALSE(ParseOdom("ODOM 3 1.5 -2 0.25 0.3 0.1 extra").has_value());
  EXPECT_FALSE(ParseOdom("ODOM 3 nan 0 0 0 0").has_value());
  EXPECT_FALSE(ParseOdom("CMDVEL 1 0 0").has_value());
}

TEST(UdpBaseOptions, ValidateNamesTheField) {
  UdpBaseOptions options;
  options.port = 0;

  const engine::Status s = options.Validate();

  ASSERT_FALSE(s.has_value());
  EXPECT_EQ(s.error().pointer, "/port");
}

TEST(UdpBaseOptions, ValidateNamesEachTimeoutAndLimit) {
  UdpBaseOptions period;
  period.port = 9000;
  period.period = std::chrono::milliseconds(0);
  UdpBaseOptions speed;
  speed.port = 9000;
  speed.max_yaw_rate_radps = -0.5;

  const engine::Status p = period.Validate();
  const engine::Status v = speed.Validate();

  ASSERT_FALSE(p.has_value());
  EXPECT_EQ(p.error().message, "period_ms must be > 0, got 0");
  EXPECT_EQ(p.error().pointer, "/period_ms");
  ASSERT_FALSE(v.has_value());
  EXPECT_EQ(v.error().message, "max_yaw_rate_radps must be > 0, got -0.5");
  EXPECT_EQ(v.error().pointer, "/max_yaw_rate_radps");
}

class UdpBaseTest : public ::testing::Test {
 protected:
  void StartDriver() {
    UdpBaseOptions options;
    options.port = robot_.port();
    driver_ = std::make_unique<UdpBase>(options, clock_);
    ASSERT_TRUE(driver_->Start().has_value());
  }

  FakeRobot robot_;
  SteadyClock clock_;
  std::unique_ptr<UdpBase> driver_;
};

TEST_F(UdpBaseTest, StreamsTheRequestedVelocityClamped) {
  StartDriver();

  driver_->SetVelocity(3.0, 0.1);

  const std::string d = robot_.ReceiveUntil(
      [](const std::string& s) { return LinearOf(s) > 0.0; });
  EXPECT_THAT(d, ::testing::MatchesRegex("CMDVEL [0-9]+ 0.750000 0.100000\n"));
}

TEST_F(UdpBaseTest, UnrenewedCommandBecomesZero) {
  StartDriver();
  driver_->SetVelocity(0.2, 0.0);
  ASSERT_FALSE(
      robot_
          .ReceiveUntil([](const std::string& s) { return LinearOf(s) > 0.1; })
          .empty());

  const std::string zero = robot_.ReceiveUntil(
      [](const std::string& s) { return LinearOf(s) == 0.0; });

  EXPECT_FALSE(zero.empty());
  EXPECT_EQ(driver_->status().command_timeouts, 1u);
}

TEST_F(UdpBaseTest, OdometryRepliesAreReported) {
  StartDriver();
  ASSERT_FALSE(robot_.Receive().empty());

  robot_.Reply("ODOM 1 0.5 0.25 0.1 0.2 0.0\n");

  ASSERT_TRUE([&] {
    for (int i = 0; i < 200 && !driver_->status().odometry; ++i) {
      std::this_thread::sleep_for(milliseconds(10));
    }
    return driver_->status().odometry.has_value();
  }());
  EXPECT_DOUBLE_EQ(driver_->status().odometry->x_m, 0.5);
}

TEST_F(UdpBaseTest, DatagramsFromAnotherHostAreCountedNotTrusted) {
  StartDriver();
  ASSERT_FALSE(robot_.Receive().empty());
  FakeRobot stranger("127.0.0.2");
  const std::string odom = "ODOM 1 9 9 0 0 0\n";

  sendto(stranger.fd(), odom.data(), odom.size(), 0,
         reinterpret_cast<const sockaddr*>(&robot_.peer()),
         sizeof(robot_.peer()));

  for (int i = 0; i < 200 && driver_->status().bad_datagrams == 0; ++i) {
    std::this_thread::sleep_for(milliseconds(10));
  }
  EXPECT_EQ(driver_->status().bad_datagrams, 1u);
  EXPECT_FALSE(driver_->status().odometry.has_value());
}

TEST_F(UdpBaseTest, EmergencyStopLatchesZero) {
  StartDriver();
  driver_->EmergencyStop();

  for (int i = 0; i < 5; ++i) {
    driver_->SetVelocity(0.3, 0.0);
    const std::string d = robot_.Receive();
    ASSERT_FALSE(d.empty());
    EXPECT_EQ(LinearOf(d), 0.0) << d;
  }
  EXPECT_TRUE(driver_->status().estopped);
}

TEST_F(UdpBaseTest, StopSendsZeroLast) {
  StartDriver();
  driver_->SetVelocity(0.3, 0.0);
  ASSERT_FALSE(
      robot_
          .ReceiveUntil([](const std::string& s) { return LinearOf(s) > 0.1; })
          .empty());

  driver_->Stop();

  std::string last;
  for (std::string d = robot_.Receive(milliseconds(300)); !d.empty();
       d = robot_.Receive(milliseconds(300))) {
    last = d;
  }
  EXPECT_EQ(LinearOf(last), 0.0) << last;
}

}  // namespace
}  // namespace ltnav::drivers::udp

namespace ltnav::drivers::udp {
namespace {

TEST_F(UdpBaseTest, ServesTheRobotBaseInterface) {
  StartDriver();
  RobotBase& base = *driver_;

  EXPECT_EQ(base.ReadOdometry().error().code, engine::ErrorCode::kUnavailable);
  EXPECT_EQ(
      base.Send({.linear_mps = INFINITY, .angular_radps = 0}).error().code,
      engine::ErrorCode::kInvalidArgument);
  ASSERT_TRUE(base.Send({.linear_mps = 0.25, .angular_radps = 0}).has_value());
  EXPECT_FALSE(robot_
                   .ReceiveUntil(
                       [](const std::string& s) { return LinearOf(s) == 0.25; })
                   .empty());
  robot_.Reply("ODOM 1 0.5 0.25 0.1 0.2 0.0\n");
  for (int i = 0; i < 200 && !base.ReadOdometry().has_value(); ++i) {
    std::this_thread::sleep_for(milliseconds(10));
  }
  ASSERT_TRUE(base.ReadOdometry().has_value());
  EXPECT_DOUBLE_EQ(base.ReadOdometry()->odom_from_body.yaw_rad, 0.1);
}

}  // namespace
}  // namespace ltnav::drivers::udp
