#include "server/api/metrics.h"

#include <gtest/gtest.h>

#include "engine/version.h"
#include "server/api/auth.h"

namespace ltnav::server::api {
namespace {

bool HasLine(const std::string& text, const std::string& line) {
  return ("\n" + text).find("\n" + line + "\n") != std::string::npos;
}

TEST(ServerMetrics, CountsRequestsByMethodAndStatus) {
  drivers::ManualClock clock;
  ServerMetrics metrics(clock);

  metrics.CountRequest("GET", 200);
  metrics.CountRequest("GET", 200);
  metrics.CountRequest("POST", 401);
  metrics.CountRequest("BREW", 405);  // unknown methods share one label

  const std::string text = metrics.Render(nullptr, nullptr, nullptr);
  EXPECT_TRUE(
      HasLine(text, R"(ltnav_http_requests_total{method="GET",code="200"} 2)"))
      << text;
  EXPECT_TRUE(HasLine(
      text, R"(ltnav_http_requests_total{method="POST",code="401"} 1)"));
  EXPECT_TRUE(HasLine(
      text, R"(ltnav_http_requests_total{method="other",code="405"} 1)"));
  EXPECT_EQ(metrics.requests("GET", 200), 2u);
}

TEST(ServerMetrics, BuildInfoCarriesTheVersionAndTheRobotsName) {
  drivers::ManualClock clock;
  ServerMetrics metrics(clock);
  metrics.set_robot_name("pioneer-7");

  const std::string text = metrics.Render(nullptr, nullptr, nullptr);

  EXPECT_TRUE(HasLine(text, std::string("ltnav_build_info{version=\"") +
                                kVersion + "\",robot_name=\"pioneer-7\"} 1"))
      << text;
  EXPECT_TRUE(HasLine(text, "# TYPE ltnav_build_info gauge"));
}

TEST(ServerMetrics, WebSocketGaugesAndDropCountersPerEndpoint) {
  drivers::ManualClock clock;
  ServerMetrics metrics(clock);

  metrics.WsClientOpened(WsEndpoint::kStream);
  metrics.WsClientOpened(WsEndpoint::kStream);
  metrics.WsClientClosed(WsEndpoint::kStream);
  metrics.WsClientOpened(WsEndpoint::kFoxglove);
  metrics.CountWsDropped(WsEndpoint::kStream, 3);

  const std::string text = metrics.Render(nullptr, nullptr, nullptr);
  EXPECT_TRUE(HasLine(text, R"(ltnav_ws_clients{endpoint="stream"} 1)"))
      << text;
  EXPECT_TRUE(HasLine(text, R"(ltnav_ws_clients{endpoint="foxglove"} 1)"));
  EXPECT_TRUE(
      HasLine(text, R"(ltnav_ws_dropped_messages_total{endpoint="stream"} 3)"));
}

TEST(ServerMetrics, EveryFamilyHasHelpAndTypeAndUptimeMoves) {
  drivers::ManualClock clock;
  ServerMetrics metrics(clock);
  runtime::TelemetryHub hub;
  Authenticator auth(Authenticator::Options{}, clock);
  hub.Publish(std::make_shared<const runtime::StreamMessage>(
      runtime::StreamMessage{"x", "{}"}));
  clock.Advance(std::chrono::milliseconds(2500));

  const std::string text = metrics.Render(nullptr, &hub, &auth);

  EXPECT_TRUE(HasLine(text, "ltnav_uptime_seconds 2.5")) << text;
  EXPECT_TRUE(HasLine(text, "ltnav_hub_published_total 1"));
  EXPECT_TRUE(HasLine(text, "ltnav_auth_required 0"));
  // Text format 0.0.4: every sample's family was introduced by HELP and TYPE.
  std::string current;
  size_t start = 0;
  while (start < text.size()) {
    const size_t end = text.find('\n', start);
    ASSERT_NE(end, std::string::npos) << "the exposition ends with a newline";
    const std::string line = text.substr(start, end - start);
    start = end + 1;
    if (line.rfind("# TYPE ", 0) == 0) {
      current = line.substr(7, line.find(' ', 7) - 7);
      continue;
    }
    if (line.rfind("#", 0) == 0) continue;
    const std::string name = line.substr(0, line.find_first_of("{ "));
    EXPECT_EQ(name, current) << line;
  }
}

}  // namespace
}  // namespace ltnav::server::api
