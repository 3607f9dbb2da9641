// Browser-borne attacks against the real server on loopback: cross-site
// requests (a page of another site POSTing to the robot) and DNS rebinding
// (an attacker's host name resolving to the robot). Each probe is sent as a
// browser would send it, with its Origin, Sec-Fetch-Site and Host headers.

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <chrono>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <thread>

#include "tests/support/serve_fixture.h"
#include "tests/support/websocket_client.h"

namespace ltnav::test {
namespace {

using nlohmann::json;

constexpr milliseconds kReply{5000};
constexpr char kEvil[] = "http://evil.example";

// The controls that take no body: a cross-site page can send them without a
// CORS preflight.
const char* const kBodylessControls[] = {
    "/api/v1/estop/release", "/api/v1/repeat/pause", "/api/v1/repeat/resume",
    "/api/v1/repeat/stop",   "/api/v1/teach/stop",   "/api/v1/teach/cancel"};

class GuardTest : public ServeTest {
 protected:
  std::vector<std::string> ExtraFlags() const override {
    return {"--allowed-origins", "https://app.foxglove.dev", "--allowed-hosts",
            "robot.local"};
  }

  std::string OwnHost() const {
    return std::string(kHost) + ":" + std::to_string(port_);
  }

  // One request with `host` as its Host header and `headers` as given.
  HttpResponse Send(const std::string& method, const std::string& target,
                    const std::string& host, std::vector<std::string> headers,
                    const std::string& body = "") {
    headers.push_back("Connection: close");
    if (!body.empty()) {
      headers.push_back("Content-Type: application/json");
      headers.push_back("Content-Length: " + std::to_string(body.size()));
    }
    const std::string raw =
        FormatHttpRequest(method, target, host, headers, body);
    return ParseHttpResponse(RawExchange(kHost, port_, raw, kReply))
        .value_or(HttpResponse{});
  }
  HttpResponse Post(const std::string& target, std::vector<std::string> headers,
                    const std::string& body = "") {
    return Send("POST", target, OwnHost(), std::move(headers), body);
  }

  json Status() { return json::parse(Get("/api/v1/status")->body); }
  // The mode once the loop has handled what was posted (commands reach it
  // through a queue), or the last one seen after a few seconds.
  std::string ModeBecomes(const std::string& wanted) {
    const auto deadline = std::chrono::steady_clock::now() + seconds(5);
    std::string mode = Status()["mode"];
    while (mode != wanted && std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(milliseconds(50));
      mode = Status()["mode"];
    }
    return mode;
  }
  // The mode after the loop had time for several cycles.
  std::string ModeAfterAWhile() {
    std::this_thread::sleep_for(milliseconds(800));
    return Status()["mode"];
  }

  // The answer to a WebSocket handshake on the stream with these headers.
  HttpResponse Handshake(const std::string& host,
                         std::vector<std::string> headers) {
    std::vector<std::string> all = WebSocketHandshakeHeaders();
    all.insert(all.end(), headers.begin(), headers.end());
    const std::string raw =
        FormatHttpRequest("GET", "/api/v1/stream", host, all);
    // A refused handshake is answered and closed; an accepted one stays
    // open, so read only until the head has come.
    return ParseHttpResponse(RawExchange(kHost, port_, raw, milliseconds(1500)))
        .value_or(HttpResponse{});
  }

  double Refusals(const std::string& reason) {
    const std::string text = Get("/metrics")->body;
    const std::string series =
        "ltnav_http_guard_refusals_total{reason=\"" + reason + "\"} ";
    const size_t at = text.find(series);
    return at == std::string::npos ? -1
                                   : std::stod(text.substr(at + series.size()));
  }
};

std::string ProblemType(const HttpResponse& r) {
  return json::parse(r.body, nullptr, false).value("type", "");
}

TEST_F(GuardTest, CrossSiteBodylessControlsAreRefusedBeforeTheyHaveAnyEffect) {
  ASSERT_EQ(Post("/api/v1/estop", {}).status, 200);
  ASSERT_EQ(ModeBecomes("estopped"), "estopped");

  for (const char* target : kBodylessControls) {
    SCOPED_TRACE(target);
    const HttpResponse r = Post(target, {std::string("Origin: ") + kEvil});
    EXPECT_EQ(r.status, 403) << r.body;
    EXPECT_EQ(r.headers.at("content-type"), "application/problem+json");
    EXPECT_EQ(ProblemType(r), "/problems/forbidden-origin");
  }
  // Still latched: the release never reached the robot.
  EXPECT_EQ(ModeAfterAWhile(), "estopped");
}

TEST_F(GuardTest, ANullOriginAndACrossSiteFetchAreForeign) {
  ASSERT_EQ(Post("/api/v1/estop", {}).status, 200);
  ASSERT_EQ(ModeBecomes("estopped"), "estopped");

  EXPECT_EQ(Post("/api/v1/estop/release", {"Origin: null"}).status, 403);
  EXPECT_EQ(
      Post("/api/v1/estop/release", {"Sec-Fetch-Site: cross-site"}).status,
      403);
  EXPECT_EQ(Post("/api/v1/estop/release", {"Sec-Fetch-Site: same-site"}).status,
            403);
  EXPECT_EQ(ModeAfterAWhile(), "estopped");
  // A same-origin fetch is the dashboard's own.
  EXPECT_EQ(
      Post("/api/v1/estop/release", {"Sec-Fetch-Site: same-origin"}).status,
      200);
  EXPECT_EQ(ModeBecomes("idle"), "idle");
}

TEST_F(GuardTest, EngagingTheEstopIsOpenToEveryOrigin) {
  const HttpResponse r =
      Post("/api/v1/estop", {std::string("Origin: ") + kEvil});

  EXPECT_EQ(r.status, 200) << r.body;
  EXPECT_EQ(ModeBecomes("estopped"), "estopped");
}

TEST_F(GuardTest, TheDashboardsOwnOriginAnAllowedOneAndScriptsPass) {
  const std::vector<std::pair<std::string, std::vector<std::string>>> senders =
      {
          {"own origin", {"Origin: http://" + OwnHost()}},
          {"own origin, default-port form", {"Origin: HTTP://" + OwnHost()}},
          {"allowed origin", {"Origin: https://app.foxglove.dev"}},
          {"allowed origin with its default port",
           {"Origin: https://app.foxglove.dev:443"}},
          {"a script (no Origin)", {}},
      };
  for (const auto& [name, headers] : senders) {
    SCOPED_TRACE(name);
    ASSERT_EQ(Post("/api/v1/estop", {}).status, 200);
    ASSERT_EQ(ModeBecomes("estopped"), "estopped");
    const HttpResponse r = Post("/api/v1/estop/release", headers);
    EXPECT_EQ(r.status, 200) << r.body;
    EXPECT_EQ(ModeBecomes("idle"), "idle");
  }
  // localhost is the robot's own name too.
  ASSERT_EQ(Post("/api/v1/estop", {}).status, 200);
  const std::string localhost = "localhost:" + std::to_string(port_);
  EXPECT_EQ(Send("POST", "/api/v1/estop/release", localhost,
                 {"Origin: http://" + localhost})
                .status,
            200);
}

TEST_F(GuardTest, AForeignHostNameIsMisdirectedForEveryRequestAndHandshake) {
  const std::string evil_host = "evil.example:" + std::to_string(port_);

  const HttpResponse teleop =
      Send("POST", "/api/v1/teleop", evil_host, {},
           R"({"linear_mps": 0.3, "angular_radps": 0.0})");
  EXPECT_EQ(teleop.status, 421) << teleop.body;
  EXPECT_EQ(ProblemType(teleop), "/problems/misdirected-host");
  EXPECT_EQ(Send("GET", "/api/v1/status", evil_host, {}).status, 421);
  EXPECT_EQ(Send("GET", "/", evil_host, {}).status, 421);
  EXPECT_EQ(Handshake(evil_host, {}).status, 421);
  // The refused teleop never reached the robot.
  std::this_thread::sleep_for(milliseconds(300));
  EXPECT_DOUBLE_EQ(Status()["commanded"]["linear_mps"].get<double>(), 0.0);

  // IP literals, localhost and allowed_hosts names are the robot's own.
  for (const std::string& host :
       {OwnHost(), "[::1]:" + std::to_string(port_),
        "localhost:" + std::to_string(port_),
        "ROBOT.local:" + std::to_string(port_), std::string("robot.local")}) {
    SCOPED_TRACE(host);
    EXPECT_EQ(Send("GET", "/api/v1/status", host, {}).status, 200);
  }
}

TEST_F(GuardTest, TheStreamTakesItsOwnAndAllowedOriginsOnly) {
  EXPECT_EQ(Handshake(OwnHost(), {"Origin: http://" + OwnHost()}).status, 101);
  EXPECT_EQ(Handshake(OwnHost(), {"Origin: https://app.foxglove.dev"}).status,
            101);
  EXPECT_EQ(Handshake(OwnHost(), {std::string("Origin: ") + kEvil}).status,
            403);
  EXPECT_EQ(Handshake(OwnHost(), {"Origin: null"}).status, 403);
  // Forwarding headers from a proxy that is not trusted change nothing.
  EXPECT_EQ(Handshake("robot.local", {"Origin: https://robot.local",
                                      "X-Forwarded-Proto: https"})
                .status,
            403);
}

TEST_F(GuardTest, RefusalsAreCountedInMetricsByReason) {
  const double host_before = Refusals("host");
  const double origin_before = Refusals("origin");
  ASSERT_GE(host_before, 0);
  ASSERT_GE(origin_before, 0);

  Send("GET", "/api/v1/status", "evil.example", {});
  Post("/api/v1/estop/release", {std::string("Origin: ") + kEvil});
  Post("/api/v1/estop/release", {"Origin: null"});

  EXPECT_EQ(Refusals("host"), host_before + 1);
  EXPECT_EQ(Refusals("origin"), origin_before + 2);
}

// The policy as directive -> its sources ("default-src 'none'" ->
// {"default-src", {"'none'"}}).
std::map<std::string, std::set<std::string>> ParsePolicy(
    const std::string& policy) {
  std::map<std::string, std::set<std::string>> directives;
  std::istringstream in(policy);
  std::string directive;
  while (std::getline(in, directive, ';')) {
    std::istringstream words(directive);
    std::string name, source;
    if (!(words >> name)) continue;
    std::set<std::string>& sources = directives[name];
    while (words >> source) sources.insert(source);
  }
  return directives;
}

TEST_F(GuardTest, EveryAnswerCarriesTheBrowserSecurityHeaders) {
  struct Probe {
    std::string what;
    HttpResponse answer;
  };
  const std::vector<Probe> probes = {
      {"the page", Send("GET", "/", OwnHost(), {})},
      {"a module", Send("GET", "/app.js", OwnHost(), {})},
      {"the stylesheet", Send("GET", "/style.css", OwnHost(), {})},
      {"an API body", Send("GET", "/api/v1/health", OwnHost(), {})},
      {"a 404 problem", Send("GET", "/api/v1/no-such-thing", OwnHost(), {})},
      {"a HEAD", Send("HEAD", "/", OwnHost(), {})},
      {"a refused cross-site POST",
       Post("/api/v1/estop/release", {std::string("Origin: ") + kEvil})},
      {"a refused foreign host", Send("GET", "/", "evil.example", {})},
  };
  const std::map<std::string, std::set<std::string>> expected = {
      {"default-src", {"'none'"}}, {"script-src", {"'self'"}},
      {"style-src", {"'self'"}},   {"img-src", {"'self'", "blob:"}},
      {"connect-src", {"'self'"}}, {"base-uri", {"'none'"}},
      {"form-action", {"'self'"}}, {"frame-ancestors", {"'none'"}},
  };
  for (const Probe& p : probes) {
    SCOPED_TRACE(p.what);
    ASSERT_GT(p.answer.status, 0) << "no answer";
    const auto& h = p.answer.headers;
    ASSERT_EQ(h.count("content-security-policy"), 1u) << p.answer.head;
    EXPECT_EQ(ParsePolicy(h.at("content-security-policy")), expected);
    EXPECT_EQ(
        h.count("x-content-type-options") ? h.at("x-content-type-options") : "",
        "nosniff");
    EXPECT_EQ(h.count("x-frame-options") ? h.at("x-frame-options") : "",
              "DENY");
    EXPECT_EQ(h.count("referrer-policy") ? h.at("referrer-policy") : "",
              "no-referrer");
  }
  EXPECT_EQ(probes[0].answer.status, 200);
  EXPECT_EQ(probes[6].answer.status, 403);
  EXPECT_EQ(probes[7].answer.status, 421);
}

// The policy allows the page as served: its scripts are same-origin module
// files, it has no inline script, style or event handler attribute.
TEST_F(GuardTest, TheDashboardNeedsNothingThePolicyRefuses) {
  const HttpResponse page = Send("GET", "/", OwnHost(), {});
  ASSERT_EQ(page.status, 200);
  const std::string& html = page.body;
  ASSERT_THAT(html, ::testing::HasSubstr("<script"));
  size_t at = 0;
  int scripts = 0;
  while ((at = html.find("<script", at)) != std::string::npos) {
    const std::string tag = html.substr(at, html.find('>', at) - at + 1);
    EXPECT_THAT(tag, ::testing::ContainsRegex("src=\"[a-z_]+\\.js\""))
        << "an inline or foreign script: " << tag;
    ++scripts;
    at += tag.size();
  }
  EXPECT_GE(scripts, 1);
  EXPECT_THAT(html, ::testing::Not(::testing::HasSubstr("<style")));
  EXPECT_THAT(html, ::testing::Not(::testing::ContainsRegex(" style=")));
  EXPECT_THAT(html, ::testing::Not(::testing::ContainsRegex(" on[a-z]+=")));
  EXPECT_THAT(html, ::testing::Not(
                        ::testing::ContainsRegex("(src|href)=\"(https?:)?//")));
}

// Behind a TLS proxy on this machine: the browser's origin is
// https://robot.example.
class ProxiedGuardTest : public GuardTest {
 protected:
  std::vector<std::string> ExtraFlags() const override {
    return {"--trusted-proxies", "127.0.0.1", "--allowed-hosts",
            "robot.example"};
  }
};

TEST_F(ProxiedGuardTest, ATrustedProxysSchemeMakesTheHttpsOriginTheServersOwn) {
  EXPECT_EQ(Handshake("robot.example", {"Origin: https://robot.example",
                                        "X-Forwarded-Proto: https"})
                .status,
            101);
  EXPECT_EQ(
      Handshake("127.0.0.1:8080",
                {"Origin: https://robot.example",
                 "Forwarded: for=192.0.2.7;proto=https;host=robot.example"})
          .status,
      101);
  ASSERT_EQ(Post("/api/v1/estop", {}).status, 200);
  EXPECT_EQ(Send("POST", "/api/v1/estop/release", "robot.example",
                 {"Origin: https://robot.example", "X-Forwarded-Proto: https"})
                .status,
            200);
  // The proxy says http: an https origin is then a different one.
  EXPECT_EQ(Handshake("robot.example", {"Origin: https://robot.example",
                                        "X-Forwarded-Proto: http"})
                .status,
            403);
  EXPECT_EQ(Handshake("robot.example", {std::string("Origin: ") + kEvil,
                                        "X-Forwarded-Proto: https"})
                .status,
            403);
}

class PublicOriginGuardTest : public GuardTest {
 protected:
  std::vector<std::string> ExtraFlags() const override {
    return {"--public-origin", "https://robot.example"};
  }
};

TEST_F(PublicOriginGuardTest,
       ThePublicOriginIsTheServersOwnAndItsHostIsAllowed) {
  EXPECT_EQ(
      Handshake("robot.example", {"Origin: https://robot.example"}).status,
      101);
  ASSERT_EQ(Post("/api/v1/estop", {}).status, 200);
  EXPECT_EQ(Send("POST", "/api/v1/estop/release", "robot.example",
                 {"Origin: https://robot.example"})
                .status,
            200);
  EXPECT_EQ(Send("GET", "/api/v1/health", "other.example", {}).status, 421);
}

}  // namespace
}  // namespace ltnav::test
