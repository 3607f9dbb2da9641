// API smoke test: the real `ltnav serve` binary on a loopback port 0, a real
// SQLite file in a temporary data dir, spoken to over real HTTP.

#include <arpa/inet.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "engine/version.h"
#include "tests/support/json_schema.h"
#include "tests/support/process.h"
#include "tests/support/serve_fixture.h"
#include "tests/support/temp_dir.h"
#include "tests/support/websocket_client.h"

namespace ltnav::test {
namespace {

using std::chrono::milliseconds;
using std::chrono::seconds;

TEST_F(ServeTest, HealthAnswersOkWithVersionAndUptime) {
  const std::optional<HttpResponse> r = Get("/api/v1/health");

  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->headers.at("content-type"), "application/json");
  const nlohmann::json body = nlohmann::json::parse(r->body);
  EXPECT_EQ(body["status"], "ok");
  EXPECT_EQ(body["version"], kVersion);
  ASSERT_TRUE(body["uptime_s"].is_number());
  EXPECT_GE(body["uptime_s"].get<double>(), 0.0);
  EXPECT_EQ(body["robot_loop"], true);  // the simulator
  EXPECT_THAT(ValidateAgainstSchema(body, LoadSchema("health.json")),
              ::testing::IsEmpty());
}

// The configured robot_name names the robot in health, /metrics and the
// Foxglove server name.
class NamedRobotTest : public ServeTest {
 protected:
  std::vector<std::string> ExtraFlags() const override {
    return {"--robot-name", "pioneer-7"};
  }
};

TEST_F(NamedRobotTest, HealthMetricsAndFoxgloveNameTheRobot) {
  const std::optional<HttpResponse> health = Get("/api/v1/health");
  const std::optional<HttpResponse> metrics = Get("/metrics");
  WebSocketClient fox;
  ASSERT_EQ(fox.Connect(kHost, port_, "/api/v1/foxglove", "",
                        {"Sec-WebSocket-Protocol: foxglove.websocket.v1"}),
            101);
  const nlohmann::json info =
      nlohmann::json::parse(fox.ReadText(milliseconds(5000)).value_or("null"));

  ASSERT_TRUE(health.has_value());
  EXPECT_EQ(health->status, 200);
  const nlohmann::json h = nlohmann::json::parse(health->body);
  EXPECT_EQ(h["robot_name"], "pioneer-7");
  EXPECT_EQ(h["status"], "ok");
  EXPECT_TRUE(h["reasons"].empty())
      << health->body;  // the simulator, a fresh library
  ASSERT_TRUE(metrics.has_value());
  EXPECT_THAT(
      metrics->body,
      ::testing::HasSubstr(std::string("\nltnav_build_info{version=\"") +
                           kVersion + "\",robot_name=\"pioneer-7\"} 1\n"));
  EXPECT_EQ(info.value("name", ""),
            std::string("pioneer-7 (ltnav ") + kVersion + ")");
}

TEST_F(ServeTest, UnknownPathIsProblemJson404) {
  const std::optional<HttpResponse> r = Get("/api/v1/no-such-thing");

  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->status, 404);
  EXPECT_EQ(r->headers.at("content-type"), "application/problem+json");
  const nlohmann::json body = nlohmann::json::parse(r->body);
  EXPECT_EQ(body["type"], "/problems/not-found");
  EXPECT_EQ(body["title"], "Not found");
  EXPECT_EQ(body["status"], 404);
  EXPECT_EQ(body["detail"], "no resource at /api/v1/no-such-thing");
  EXPECT_THAT(ValidateAgainstSchema(body, LoadSchema("problem.json")),
              ::testing::IsEmpty());
}

TEST_F(ServeTest, ServesTheFirstPage) {
  const std::optional<HttpResponse> r = Get("/");

  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->headers.at("content-type"), "text/html; charset=utf-8");
  EXPECT_NE(r->body.find("ltnav"), std::string::npos);
  EXPECT_NE(r->body.find("app.js"), std::string::npos);
}

TEST_F(ServeTest, CreatesTheSqliteLibraryInTheDataDir) {
  EXPECT_TRUE(std::filesystem::exists(dir_.File("data/ltnav.db")));
}

TEST_F(ServeTest, OversizedBodyIs413Problem) {
  const std::string body(2 << 20, 'x');  // above the 1 MiB default limit

  const std::optional<HttpResponse> r =
      HttpRequest(kHost, port_, "POST", "/api/v1/health", body, "text/plain");

  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->status, 413);
  EXPECT_EQ(r->headers.at("content-type"), "application/problem+json");
  EXPECT_THAT(ValidateAgainstSchema(nlohmann::json::parse(r->body),
                                    LoadSchema("problem.json")),
              ::testing::IsEmpty());
}

TEST_F(ServeTest, GarbageRequestIs400AndServerStaysUp) {
  const std::string reply =
      RawExchange(kHost, port_, "NOT HTTP AT ALL\r\n\r\n", seconds(5));

  EXPECT_EQ(reply.rfind("HTTP/1.1 400", 0), 0u) << reply;
  const std::optional<HttpResponse> r = Get("/api/v1/health");
  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->status, 200);
}

TEST_F(ServeTest, KeepAliveServesSeveralRequestsOnOneConnection) {
  const std::string two =
      "GET /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"
      "GET /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: "
      "close\r\n\r\n";

  const std::string reply = RawExchange(kHost, port_, two, seconds(5));

  size_t count = 0;
  for (size_t at = reply.find("HTTP/1.1 200"); at != std::string::npos;
       at = reply.find("HTTP/1.1 200", at + 1)) {
    ++count;
  }
  EXPECT_EQ(count, 2u) << reply;
}

TEST_F(ServeTest, SigtermExitsCleanlyWithinOneSecond) {
  server_->Signal(SIGTERM);

  const std::optional<int> status = server_->Wait(kShutdownDeadline);

  ASSERT_TRUE(status.has_value()) << "still running after SIGTERM";
  ASSERT_TRUE(WIFEXITED(*status));
  EXPECT_EQ(WEXITSTATUS(*status), 0);
}

TEST_F(ServeTest, SigintWithAnIdleKeepAliveClientStillExitsInTime) {
  // An idle keep-alive connection must not hold the shutdown up.
  const std::string reply = RawExchange(
      kHost, port_, "GET /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n",
      milliseconds(300));
  ASSERT_EQ(reply.rfind("HTTP/1.1 200", 0), 0u);

  server_->Signal(SIGINT);
  const std::optional<int> status = server_->Wait(kShutdownDeadline);

  ASSERT_TRUE(status.has_value()) << "still running after SIGINT";
  EXPECT_TRUE(WIFEXITED(*status) && WEXITSTATUS(*status) == 0);
}

// The command line, without a running server.
class CliTest : public ::testing::Test {
 protected:
  // Runs ltnav with `args`; returns the exit code and fills stdout/stderr.
  int Run(const std::vector<std::string>& args) {
    ChildProcess p(LtnavBinary(), args, dir_.File("stderr.log"));
    out_.clear();
    while (std::optional<std::string> line = p.ReadLine(seconds(10))) {
      out_ += *line + "\n";
    }
    const std::optional<int> status = p.Wait(seconds(10));
    err_ = ReadFile(dir_.File("stderr.log"));
    return status && WIFEXITED(*status) ? WEXITSTATUS(*status) : -1;
  }

  TempDir dir_;
  std::string out_;
  std::string err_;
};

TEST_F(CliTest, VersionPrintsTheVersion) {
  EXPECT_EQ(Run({"--version"}), 0);
  EXPECT_EQ(out_, std::string("ltnav ") + kVersion + "\n");
}

TEST_F(CliTest, HelpListsServe) {
  EXPECT_EQ(Run({"--help"}), 0);
  EXPECT_NE(out_.find("serve"), std::string::npos);
}

TEST_F(CliTest, UnknownCommandExitsTwoNamingIt) {
  EXPECT_EQ(Run({"fly"}), 2);
  EXPECT_NE(err_.find("unknown command 'fly'"), std::string::npos) << err_;
}

TEST_F(CliTest, BadFlagValueExitsTwoNamingTheField) {
  EXPECT_EQ(Run({"serve", "--port", "-5"}), 2);
  EXPECT_NE(err_.find("port must be in [0, 65535], got -5"), std::string::npos)
      << err_;
}

TEST_F(CliTest, BadConfigFileExitsTwoNamingTheKey) {
  const std::string config = dir_.File("bad.json");
  std::ofstream(config) << R"({"log_level": "loud"})";

  EXPECT_EQ(Run({"serve", "--config", config}), 2);
  EXPECT_NE(err_.find("log level must be one of"), std::string::npos) << err_;
  EXPECT_NE(err_.find("loud"), std::string::npos) << err_;
}

TEST_F(CliTest, PortInUseExitsOneNamingTheAddress) {
  ChildProcess first(LtnavBinary(),
                     {"serve", "--port", "0", "--data", dir_.File("a")},
                     dir_.File("first.log"));
  std::optional<std::string> line = first.ReadLine(kStartupTimeout);
  ASSERT_TRUE(line.has_value());
  const int port = PortFromListeningLine(*line);

  EXPECT_EQ(
      Run({"serve", "--port", std::to_string(port), "--data", dir_.File("b")}),
      1);
  EXPECT_NE(err_.find("cannot listen on 127.0.0.1:" + std::to_string(port)),
            std::string::npos)
      << err_;
}

}  // namespace
}  // namespace ltnav::test

namespace ltnav::test {
namespace {

// A UDP robot base selected by configuration alone: the server streams
// zero-velocity CMDVEL datagrams to it (nothing drives it yet).
TEST(ServeWithUdpBase, StreamsZeroVelocityToTheConfiguredRobot) {
  TempDir dir;
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof(a)), 0);
  socklen_t len = sizeof(a);
  getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len);
  const std::string base = "udp:127.0.0.1:" + std::to_string(ntohs(a.sin_port));

  ChildProcess server(LtnavBinary(),
                      {"serve", "--port", "0", "--data", dir.File("data"),
                       "--base", base, "--camera", "none"},
                      dir.File("stderr.log"));
  ASSERT_TRUE(server.ReadLine(kStartupTimeout).has_value());

  pollfd p{fd, POLLIN, 0};
  ASSERT_EQ(poll(&p, 1, 5000), 1) << "no datagram from the server";
  char buf[128];
  const ssize_t n = recv(fd, buf, sizeof(buf), 0);
  close(fd);
  ASSERT_GT(n, 0);
  EXPECT_THAT(std::string(buf, static_cast<size_t>(n)),
              ::testing::MatchesRegex("CMDVEL [0-9]+ 0.000000 0.000000\n"));
}

}  // namespace
}  // namespace ltnav::test
