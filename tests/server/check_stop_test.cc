// A failed LTNAV_CHECK in the server stops the robot before the process
// dies: the check runs in a forked death-test child that drives a real UDP
// base; the parent is the robot (a UDP socket on loopback) and reads what the
// child put on the wire before it aborted.

#include "server/check_stop.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "drivers/clock.h"
#include "drivers/udp/udp_base.h"
#include "engine/common/check.h"

namespace ltnav::server {
namespace {

using std::chrono::milliseconds;

class RobotSocket {
 public:
  RobotSocket() {
    fd_ = socket(AF_INET, SOCK_DGRAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    inet_pton(AF_INET, "127.0.0.1", &a.sin_addr);
    bind(fd_, reinterpret_cast<sockaddr*>(&a), sizeof(a));
    socklen_t len = sizeof(a);
    getsockname(fd_, reinterpret_cast<sockaddr*>(&a), &len);
    port_ = ntohs(a.sin_port);
  }
  ~RobotSocket() { close(fd_); }
  int port() const { return port_; }

  // Every datagram that arrives until `quiet` passes without one.
  std::vector<std::string> Drain(milliseconds quiet = milliseconds(300)) {
    std::vector<std::string> got;
    pollfd p{fd_, POLLIN, 0};
    while (poll(&p, 1, static_cast<int>(quiet.count())) > 0) {
      char buf[512];
      const ssize_t n = recv(fd_, buf, sizeof(buf), 0);
      if (n > 0) got.emplace_back(buf, static_cast<size_t>(n));
    }
    return got;
  }

 private:
  int fd_ = -1;
  int port_ = 0;
};

double LinearOf(const std::string& cmdvel) {
  unsigned long long seq = 0;
  double linear = 0, angular = 0;
  std::sscanf(cmdvel.c_str(), "CMDVEL %llu %lf %lf", &seq, &linear, &angular);
  return linear;
}

// In the child: drive at 0.3 m/s until that is on the wire, then fail a check.
void DriveThenFailACheck(int port, bool install) {
  drivers::udp::UdpBaseOptions options;
  options.port = port;
  options.command_timeout =
      milliseconds(2000);  // the deadman is not what stops it
  drivers::SteadyClock clock;
  drivers::udp::UdpBase base(options, clock);
  if (!base.Start().has_value()) std::abort();
  std::optional<CheckFailureStop> stop;
  if (install) stop.emplace(base);
  (void)base.Send({0.3, 0.0});
  std::this_thread::sleep_for(
      milliseconds(400));  // CMDVELs at 0.3, 10 a second
  LTNAV_CHECK(false) << "an invariant broke";
}

TEST(CheckFailureStopDeathTest, AFailedCheckPutsZeroOnTheWireBeforeAborting) {
  GTEST_FLAG_SET(death_test_style, "fast");  // the child must share the socket
  RobotSocket robot;
  EXPECT_DEATH(DriveThenFailACheck(robot.port(), true),
               "an invariant broke.*emergency stop engaged");
  const std::vector<std::string> wire = robot.Drain();
  ASSERT_GE(wire.size(), 2u);
  EXPECT_TRUE(std::any_of(wire.begin(), wire.end(), [](const std::string& d) {
    return LinearOf(d) != 0.0;
  }));
  EXPECT_EQ(LinearOf(wire.back()), 0.0) << wire.back();
}

TEST(CheckFailureStopDeathTest, WithoutItTheLastCommandOnTheWireIsStillMotion) {
  GTEST_FLAG_SET(death_test_style, "fast");
  RobotSocket robot;
  EXPECT_DEATH(DriveThenFailACheck(robot.port(), false), "an invariant broke");
  const std::vector<std::string> wire = robot.Drain();
  ASSERT_FALSE(wire.empty());
  EXPECT_NE(LinearOf(wire.back()), 0.0) << wire.back();
}

}  // namespace
}  // namespace ltnav::server
