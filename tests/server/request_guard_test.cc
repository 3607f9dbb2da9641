#include "server/api/request_guard.h"

#include <gtest/gtest.h>

namespace ltnav::server::api {
namespace {

Request Make(const std::string& method, const std::string& target,
             std::vector<std::pair<std::string, std::string>> headers) {
  Request r;
  r.method = method;
  r.target = target;
  r.headers = std::move(headers);
  return r;
}

TEST(NormaliseOrigin, FollowsTheSerialisationBrowsersSend) {
  EXPECT_EQ(NormaliseOrigin("HTTP://Robot.Local:80"), "http://robot.local");
  EXPECT_EQ(NormaliseOrigin("https://robot:443"), "https://robot");
  EXPECT_EQ(NormaliseOrigin("https://robot:8443"), "https://robot:8443");
  EXPECT_EQ(NormaliseOrigin("http://[::1]:8080"), "http://[::1]:8080");
  EXPECT_EQ(NormaliseOrigin("null"), std::nullopt);
  EXPECT_EQ(NormaliseOrigin("ftp://robot"), std::nullopt);
  EXPECT_EQ(NormaliseOrigin("http://robot/path"), std::nullopt);
  EXPECT_EQ(NormaliseOrigin("http://user@robot"), std::nullopt);
  EXPECT_EQ(NormaliseOrigin("http://robot:8x"), std::nullopt);
  EXPECT_EQ(NormaliseOrigin("http://"), std::nullopt);
}

TEST(HostWithoutPort, DropsThePortAndLowersTheName) {
  EXPECT_EQ(HostWithoutPort("Robot.Local:8080"), "robot.local");
  EXPECT_EQ(HostWithoutPort("[::1]:8080"), "::1");
  EXPECT_EQ(HostWithoutPort("10.0.0.5"), "10.0.0.5");
}

TEST(RequestGuard, ValidateNamesTheBadEntry) {
  RequestGuard::Options o;
  o.trusted_proxies = {"127.0.0.1", "proxy.local"};
  auto bad = RequestGuard::Validate(o);
  ASSERT_FALSE(bad.has_value());
  EXPECT_EQ(bad.error().pointer, "/trusted_proxies/1");

  o = {};
  o.allowed_hosts = {"robot:8080"};
  EXPECT_EQ(RequestGuard::Validate(o).error().pointer, "/allowed_hosts/0");
  o = {};
  o.public_origin = "https://robot.example/dashboard";
  EXPECT_EQ(RequestGuard::Validate(o).error().pointer, "/public_origin");
  o = {};
  o.allowed_origins = {"https://app.foxglove.dev", "app.foxglove.dev"};
  EXPECT_EQ(RequestGuard::Validate(o).error().pointer, "/allowed_origins/1");
  EXPECT_TRUE(RequestGuard::Validate({}).has_value());
}

TEST(RequestGuard, ForwardingHeadersCountOnlyFromATrustedProxy) {
  RequestGuard::Options options;
  options.allowed_hosts = {"robot.example"};
  options.trusted_proxies = {"10.1.1.1"};
  const RequestGuard guard(options);
  const Request req = Make("POST", "/api/v1/estop/release",
                           {{"Host", "robot.example"},
                            {"Origin", "https://robot.example"},
                            {"X-Forwarded-Proto", "https"}});

  EXPECT_EQ(guard.Check(req, "10.1.1.1"), std::nullopt);
  EXPECT_EQ(guard.Check(req, "::ffff:10.1.1.1"), std::nullopt);
  const auto refused = guard.Check(req, "10.1.1.2");
  ASSERT_TRUE(refused.has_value());
  EXPECT_EQ(refused->reason, RequestGuard::Refusal::kOrigin);
  EXPECT_EQ(refused->response.status, 403);
}

TEST(RequestGuard, ReadsAreNeverRefusedForTheirOriginButAlwaysForTheirHost) {
  const RequestGuard guard({});
  EXPECT_EQ(guard.Check(Make("GET", "/api/v1/status",
                             {{"Host", "127.0.0.1:8080"},
                              {"Origin", "http://evil.example"}}),
                        "127.0.0.1"),
            std::nullopt);
  const auto refused = guard.Check(
      Make("GET", "/api/v1/status", {{"Host", "evil.example:8080"}}),
      "127.0.0.1");
  ASSERT_TRUE(refused.has_value());
  EXPECT_EQ(refused->reason, RequestGuard::Refusal::kHost);
  EXPECT_EQ(refused->response.status, 421);
}

}  // namespace
}  // namespace ltnav::server::api
