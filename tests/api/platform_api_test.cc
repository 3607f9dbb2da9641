// Security, limits, /metrics and the Foxglove endpoint against the real
// `ltnav serve` (loopback with --auth-required, so the token is needed as on
// a robot bound to its WiFi address). Each bad input gets its status and
// problem body, and the server answers health after every one.

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "tests/support/json_schema.h"
#include "tests/support/serve_fixture.h"
#include "tests/support/websocket_client.h"

namespace ltnav::test {
namespace {

using nlohmann::json;

constexpr char kToken[] = "platform-api-test-token-0123456789";
constexpr milliseconds kReply{5000};

// True when the peer closes `fd` (EOF) within `timeout`.
bool ClosedByPeer(int fd, milliseconds timeout) {
  pollfd p{fd, POLLIN, 0};
  if (poll(&p, 1, static_cast<int>(timeout.count())) <= 0) return false;
  char c;
  return recv(fd, &c, 1, 0) == 0;
}

class PlatformApiTest : public ServeTest {
 public:
  int port() const { return port_; }

  std::vector<std::string> ExtraFlags() const override {
    return {"--auth-required=true",
            "--auth-token",
            kToken,
            "--read-timeout-s",
            "1",
            "--max-connections",
            "8",
            "--max-ws-clients",
            "3"};
  }

  // The response read until the server closes, its `head` lower-cased;
  // status 0 when the reply is not HTTP.
  HttpResponse Request(const std::string& method, const std::string& target,
                       const std::vector<std::string>& headers = {},
                       const std::string& body = "", bool upgrade = false) {
    std::vector<std::string> all;
    if (!upgrade) all.push_back("Connection: close");
    all.insert(all.end(), headers.begin(), headers.end());
    if (!body.empty()) {
      all.push_back("Content-Type: application/json");
      all.push_back("Content-Length: " + std::to_string(body.size()));
    }
    const std::string raw = FormatHttpRequest(
        method, target, std::string(kHost) + ":" + std::to_string(port_), all,
        body);
    HttpResponse r = ParseHttpResponse(RawExchange(kHost, port_, raw, kReply))
                         .value_or(HttpResponse{});
    for (char& c : r.head)
      c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    return r;
  }

  // A WebSocket handshake sent raw: the answer of a refused one.
  HttpResponse Handshake(const std::string& target,
                         const std::vector<std::string>& headers) {
    std::vector<std::string> all = WebSocketHandshakeHeaders();
    all.insert(all.end(), headers.begin(), headers.end());
    return Request("GET", target, all, "", /*upgrade=*/true);
  }

  std::string Ticket() {
    const HttpResponse r =
        Request("POST", "/api/v1/auth/ticket",
                {std::string("Authorization: Bearer ") + kToken});
    EXPECT_EQ(r.status, 200) << r.body;
    return json::parse(r.body, nullptr, false).value("ticket", "");
  }

  void ExpectHealthy() {
    const std::optional<HttpResponse> health = Get("/api/v1/health");
    ASSERT_TRUE(health.has_value()) << "server gone";
    EXPECT_EQ(health->status, 200);
  }

  std::string Metrics() {
    const std::optional<HttpResponse> r = Get("/metrics");
    return r ? r->body : "";
  }
};

// The metric sample `name{labels}` as a number, or -1.
double Sample(const std::string& text, const std::string& series) {
  const size_t at = ("\n" + text).find("\n" + series + " ");
  if (at == std::string::npos) return -1;
  return std::stod(text.substr(at + series.size() + 1));
}

struct BadInput {
  const char* name;
  std::function<HttpResponse(PlatformApiTest&)> send;
  int status;
  const char* problem_type;
};

TEST_F(PlatformApiTest,
       BadInputTableEachGetsItsProblemAndTheServerStaysHealthy) {
  const std::string bearer = std::string("Authorization: Bearer ") + kToken;
  const std::vector<BadInput> table = {
      {"mutating request without a token",
       [](PlatformApiTest& t) {
         return t.Request("POST", "/api/v1/estop/release");
       },
       401, "/problems/unauthorized"},
      {"wrong token",
       [](PlatformApiTest& t) {
         return t.Request("POST", "/api/v1/estop/release",
                          {"Authorization: Bearer not-the-token-000000"});
       },
       401, "/problems/unauthorized"},
      {"token under another scheme",
       [](PlatformApiTest& t) {
         return t.Request("POST", "/api/v1/teleop",
                          {std::string("Authorization: Basic ") + kToken},
                          R"({"linear_mps":0,"angular_radps":0})");
       },
       401, "/problems/unauthorized"},
      {"DELETE without a token, even of nothing",
       [](PlatformApiTest& t) {
         return t.Request("DELETE", "/api/v1/routes/999");
       },
       401, "/problems/unauthorized"},
      {"ticket without a token",
       [](PlatformApiTest& t) {
         return t.Request("POST", "/api/v1/auth/ticket");
       },
       401, "/problems/unauthorized"},
      {"stream without token or ticket",
       [](PlatformApiTest& t) { return t.Handshake("/api/v1/stream", {}); },
       401, "/problems/unauthorized"},
      {"stream with a wrong bearer",
       [](PlatformApiTest& t) {
         return t.Handshake("/api/v1/stream",
                            {"Authorization: Bearer not-the-token-000000"});
       },
       401, "/problems/unauthorized"},
      {"stream with an unknown ticket",
       [](PlatformApiTest& t) {
         return t.Handshake(
             "/api/v1/stream?ticket=00000000000000000000000000000000", {});
       },
       401, "/problems/unauthorized"},
      {"stream with a used ticket",
       [](PlatformApiTest& t) {
         const std::string ticket = t.Ticket();
         WebSocketClient first;
         EXPECT_EQ(
             first.Connect(kHost, t.port(), "/api/v1/stream?ticket=" + ticket),
             101);
         return t.Handshake("/api/v1/stream?ticket=" + ticket, {});
       },
       401, "/problems/unauthorized"},
      {"foxglove without a ticket",
       [](PlatformApiTest& t) {
         return t.Handshake("/api/v1/foxglove",
                            {"Sec-WebSocket-Protocol: foxglove.websocket.v1"});
       },
       401, "/problems/unauthorized"},
      {"stream from a foreign origin, authenticated",
       [bearer](PlatformApiTest& t) {
         return t.Handshake("/api/v1/stream",
                            {bearer, "Origin: http://evil.example"});
       },
       403, "/problems/forbidden-origin"},
      {"foxglove without its subprotocol",
       [bearer](PlatformApiTest& t) {
         return t.Handshake("/api/v1/foxglove", {bearer});
       },
       400, "/problems/subprotocol-required"},
      {"oversized header",
       [](PlatformApiTest& t) {
         return t.Request("GET", "/api/v1/health",
                          {std::string("X-Padding: ").append(10000, 'a')});
       },
       431, "/problems/header-too-large"},
      {"oversized body, authenticated",
       [bearer](PlatformApiTest& t) {
         return t.Request("POST", "/api/v1/teleop", {bearer},
                          std::string(2 << 20, ' '));
       },
       413, "/problems/payload-too-large"},
      {"a path that is not UTF-8",
       [](PlatformApiTest& t) { return t.Request("GET", "/api/v1/\xfb\xff"); },
       404, "/problems/not-found"},
  };
  for (const BadInput& bad : table) {
    SCOPED_TRACE(bad.name);

    const HttpResponse r = bad.send(*this);

    EXPECT_EQ(r.status, bad.status) << r.head << "\n" << r.body;
    EXPECT_THAT(r.head,
                ::testing::HasSubstr("content-type: application/problem+json"));
    const json problem = json::parse(r.body, nullptr, false);
    ASSERT_TRUE(problem.is_object()) << r.body;
    EXPECT_EQ(problem.value("type", ""), bad.problem_type);
    EXPECT_EQ(problem.value("status", 0), bad.status);
    EXPECT_FALSE(problem.value("detail", "").empty());
    EXPECT_EQ(r.body.find(kToken), std::string::npos) << "the token leaked";
    if (bad.status == 401) {
      EXPECT_THAT(r.head, ::testing::HasSubstr("www-authenticate: bearer"));
    }
    ExpectHealthy();
  }
  EXPECT_EQ(ReadFile(dir_.File("stderr.log")).find(kToken), std::string::npos)
      << "the token appears in the log";
}

TEST_F(PlatformApiTest, AuthReportsRequiredAndTheTokenUnlocksMutations) {
  const std::optional<HttpResponse> info = Get("/api/v1/auth");

  ASSERT_TRUE(info.has_value());
  EXPECT_EQ(json::parse(info->body)["required"], true);
  EXPECT_THAT(
      ValidateAgainstSchema(json::parse(info->body), LoadSchema("auth.json")),
      ::testing::IsEmpty());
  const HttpResponse ticket =
      Request("POST", "/api/v1/auth/ticket",
              {std::string("Authorization: Bearer ") + kToken});
  EXPECT_THAT(ValidateAgainstSchema(json::parse(ticket.body),
                                    LoadSchema("auth-ticket.json")),
              ::testing::IsEmpty());
  const HttpResponse estop =
      Request("POST", "/api/v1/estop",
              {std::string("Authorization: Bearer ") + kToken});
  EXPECT_EQ(estop.status, 200) << estop.body;
  const HttpResponse release =
      Request("POST", "/api/v1/estop/release",
              {std::string("Authorization: Bearer ") + kToken});
  EXPECT_EQ(release.status, 200) << release.body;
  // Reads stay open: the dashboard shows status before anyone logs in.
  EXPECT_EQ(Get("/api/v1/status")->status, 200);
}

TEST_F(PlatformApiTest, TicketOpensTheStreamOnce) {
  const std::string ticket = Ticket();
  WebSocketClient ws;

  ASSERT_EQ(ws.Connect(kHost, port_, "/api/v1/stream?ticket=" + ticket), 101);
  const std::optional<std::string> hello = ws.ReadText(kReply);

  ASSERT_TRUE(hello.has_value());
  EXPECT_EQ(json::parse(*hello)["type"], "hello");
  WebSocketClient again;
  EXPECT_EQ(again.Connect(kHost, port_, "/api/v1/stream?ticket=" + ticket),
            401);
}

TEST_F(PlatformApiTest, OversizedWebSocketMessageEndsOnlyThatSession) {
  WebSocketClient big;
  WebSocketClient other;
  ASSERT_EQ(big.Connect(kHost, port_, "/api/v1/stream?ticket=" + Ticket()),
            101);
  ASSERT_EQ(other.Connect(kHost, port_, "/api/v1/stream?ticket=" + Ticket()),
            101);
  ASSERT_TRUE(big.ReadText(kReply).has_value());  // hello

  ASSERT_TRUE(big.SendText(std::string(R"({"op":"subscribe","topics":[")")
                               .append(5000, 'x')
                               .append(R"("]})")));

  // The server closes with 1009 (message too big); the other client goes on.
  std::optional<WebSocketClient::Frame> frame;
  do {
    frame = big.ReadFrame(kReply);
  } while (frame && frame->opcode != 0x8);
  ASSERT_TRUE(frame.has_value()) << "no close frame";
  ASSERT_GE(frame->payload.size(), 2u);
  EXPECT_EQ((static_cast<uint8_t>(frame->payload[0]) << 8) |
                static_cast<uint8_t>(frame->payload[1]),
            1009);
  ASSERT_TRUE(other.ReadText(kReply).has_value());
  ASSERT_TRUE(other.SendText(R"({"op":"subscribe","topics":["truth"]})"));
  std::optional<std::string> ack;
  do {
    ack = other.ReadText(kReply);
  } while (ack && json::parse(*ack)["type"] != "subscribed");
  EXPECT_TRUE(ack.has_value());
  ExpectHealthy();
}

TEST_F(PlatformApiTest, IdleConnectionIsClosedAfterTheReadTimeout) {
  const int fd = ConnectTcp(kHost, port_);
  ASSERT_GE(fd, 0);

  const bool closed = ClosedByPeer(fd, milliseconds(4000));  // read_timeout_s 1

  close(fd);
  EXPECT_TRUE(closed);
  ExpectHealthy();
}

TEST_F(PlatformApiTest, ConnectionsBeyondTheMaximumAreRefusedAndCounted) {
  std::vector<int> idle;
  for (int i = 0; i < 8; ++i) idle.push_back(ConnectTcp(kHost, port_));
  // The server has accepted all eight once a ninth is turned away at once.
  const int extra = ConnectTcp(kHost, port_);
  ASSERT_GE(extra, 0);

  EXPECT_TRUE(ClosedByPeer(extra, milliseconds(900)));

  close(extra);
  for (int fd : idle) close(fd);
  // The slots free up when the idle ones close.
  const auto deadline = std::chrono::steady_clock::now() + kReply;
  std::optional<HttpResponse> health;
  while (!(health = Get("/api/v1/health")) &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(milliseconds(20));
  }
  ASSERT_TRUE(health.has_value());
  EXPECT_GE(Sample(Metrics(), "ltnav_http_connections_refused_total"), 1);
}

TEST_F(PlatformApiTest, WebSocketClientsBeyondTheMaximumGet503) {
  std::vector<std::unique_ptr<WebSocketClient>> clients;
  for (int i = 0; i < 3; ++i) {
    clients.push_back(std::make_unique<WebSocketClient>());
    ASSERT_EQ(clients.back()->Connect(kHost, port_,
                                      "/api/v1/stream?ticket=" + Ticket()),
              101);
  }

  const HttpResponse r = Handshake(
      "/api/v1/stream", {std::string("Authorization: Bearer ") + kToken});

  EXPECT_EQ(r.status, 503) << r.body;
  EXPECT_EQ(json::parse(r.body, nullptr, false).value("type", ""),
            "/problems/too-many-clients");
  ExpectHealthy();
}

TEST_F(PlatformApiTest, MetricsCountRequestsClientsAndReadTheLoop) {
  for (int i = 0; i < 3; ++i) Request("POST", "/api/v1/estop/release");  // 401s
  WebSocketClient ws;
  ASSERT_EQ(ws.Connect(kHost, port_, "/api/v1/stream?ticket=" + Ticket()), 101);
  ASSERT_TRUE(ws.ReadText(kReply).has_value());
  // Telemetry flows at 5 Hz: a few frames have been handled and sent.
  for (int i = 0; i < 3; ++i) ASSERT_TRUE(ws.ReadText(kReply).has_value());

  const std::optional<HttpResponse> r = Get("/metrics");

  ASSERT_TRUE(r.has_value());
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->headers.at("content-type"),
            "text/plain; version=0.0.4; charset=utf-8");
  const std::string& m = r->body;
  EXPECT_GE(Sample(m, R"(ltnav_http_requests_total{method="POST",code="401"})"),
            3)
      << m;
  EXPECT_GE(Sample(m, R"(ltnav_http_requests_total{method="POST",code="200"})"),
            1);
  EXPECT_GE(Sample(m, R"(ltnav_http_requests_total{method="GET",code="101"})"),
            1);
  EXPECT_EQ(Sample(m, R"(ltnav_ws_clients{endpoint="stream"})"), 1);
  EXPECT_GE(Sample(m, R"(ltnav_ws_sent_messages_total{endpoint="stream"})"), 4);
  EXPECT_GE(Sample(m, "ltnav_auth_failures_total"), 3);
  EXPECT_GE(Sample(m, "ltnav_loop_frames_total"), 3);
  EXPECT_GT(Sample(m, "ltnav_loop_rate_hz"), 1);
  EXPECT_GT(Sample(m, "ltnav_landmarks"), 100);
  EXPECT_EQ(Sample(m, "ltnav_matches"), 0);  // idle: nothing to match against
  EXPECT_GE(Sample(m, "ltnav_hub_published_total"), 3);
  EXPECT_GE(Sample(m, "ltnav_loop_overruns_total"), 0);
  EXPECT_GE(Sample(m, "ltnav_loop_frame_timeouts_total"), 0);
  EXPECT_GE(Sample(m, "ltnav_command_queue_refused_total"), 0);
  EXPECT_GE(Sample(m, R"(ltnav_ws_dropped_messages_total{endpoint="stream"})"),
            0);
  EXPECT_GT(Sample(m, "ltnav_uptime_seconds"), 0);
}

uint64_t Le(const std::string& s, size_t at, int bytes) {
  uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i)
    v = (v << 8) | static_cast<uint8_t>(s[at + i]);
  return v;
}

TEST_F(PlatformApiTest, FoxgloveClientGetsServerInfoAdvertiseAndMessageData) {
  WebSocketClient fox;
  ASSERT_EQ(fox.Connect(kHost, port_, "/api/v1/foxglove?ticket=" + Ticket(), "",
                        {"Sec-WebSocket-Protocol: foxglove.websocket.v1"}),
            101);
  EXPECT_THAT(
      fox.handshake_response(),
      ::testing::HasSubstr("Sec-WebSocket-Protocol: foxglove.websocket.v1"));

  const json info = json::parse(fox.ReadText(kReply).value_or("null"));
  const json advertise = json::parse(fox.ReadText(kReply).value_or("null"));
  ASSERT_EQ(info.value("op", ""), "serverInfo");
  ASSERT_EQ(advertise.value("op", ""), "advertise");
  uint32_t telemetry_channel = 0;
  for (const json& c : advertise["channels"]) {
    if (c["topic"] == "/ltnav/telemetry")
      telemetry_channel = c["id"].get<uint32_t>();
  }
  ASSERT_NE(telemetry_channel, 0u);
  ASSERT_TRUE(fox.SendText(json{
      {"op", "subscribe"},
      {"subscriptions",
       {{{"id", 42}, {"channelId", telemetry_channel}},
        {{"id", 43},
         {"channelId", 999}}}}}.dump()));

  bool saw_error_status = false;
  std::optional<WebSocketClient::Frame> data;
  for (int i = 0; i < 20 && !data; ++i) {
    std::optional<WebSocketClient::Frame> f = fox.ReadFrame(kReply);
    ASSERT_TRUE(f.has_value());
    if (f->opcode == 0x2) data = f;
    if (f->opcode == 0x1 && json::parse(f->payload).value("level", -1) == 2)
      saw_error_status = true;
  }
  ASSERT_TRUE(data.has_value());
  EXPECT_TRUE(saw_error_status) << "channel 999 was not refused";
  ASSERT_GT(data->payload.size(), 13u);
  EXPECT_EQ(data->payload[0], 0x01);
  EXPECT_EQ(Le(data->payload, 1, 4), 42u);
  const int64_t now_ns =
      std::chrono::duration_cast<std::chrono::nanoseconds>(
          std::chrono::system_clock::now().time_since_epoch())
          .count();
  EXPECT_NEAR(static_cast<double>(Le(data->payload, 5, 8)),
              static_cast<double>(now_ns), 10e9);
  EXPECT_EQ(json::parse(data->payload.substr(13)).value("type", ""),
            "telemetry");
  EXPECT_EQ(Sample(Metrics(), R"(ltnav_ws_clients{endpoint="foxglove"})"), 1);
}

TEST(BenchServer, LastLineIsJsonWithTheIssuesKeys) {
  TempDir dir;
  ChildProcess bench(LtnavBinary(),
                     {"bench", "server", "--json", "--duration-s", "2",
                      "--clients", "4", "--rps", "40"},
                     dir.File("stderr.log"));
  std::string last;
  while (std::optional<std::string> line = bench.ReadLine(seconds(60)))
    last = *line;
  const std::optional<int> status = bench.Wait(seconds(10));

  ASSERT_TRUE(status.has_value());
  EXPECT_TRUE(WIFEXITED(*status) && WEXITSTATUS(*status) == 0)
      << ReadFile(dir.File("stderr.log"));
  const json summary = json::parse(last, nullptr, false);
  ASSERT_TRUE(summary.is_object()) << last;
  for (const char* key : {"rest_p99_ms", "rest_rps", "ws_clients",
                          "loop_rate_hz", "loop_jitter_p99_ms", "ws_drops"}) {
    EXPECT_TRUE(summary.contains(key) && summary[key].is_number())
        << key << " in " << last;
  }
  EXPECT_EQ(summary.value("ws_clients", 0), 4);
  // Answered requests per second of the window: some, and no more than the
  // 80 that the 4 connections schedule at 40/s in 2 s, the last 1.975 s in
  // (a bench that ignored --rps would send its default 200/s). How close to
  // 40 it gets is the machine's speed: 17.2 at load 20 on 2 cores.
  EXPECT_GT(summary.value("rest_rps", 0.0), 0.0);
  EXPECT_LE(summary.value("rest_rps", 0.0), 80 / 1.975);
  EXPECT_EQ(summary.value("rest_failures", -1), 0);
  EXPECT_GT(summary.value("loop_rate_hz", 0.0), 1.0);
  // The window is measured with the repeater driving the taught route.
  EXPECT_EQ(summary.value("robot_mode", ""), "repeating");
  EXPECT_GT(summary.value("repeating_fraction", 0.0), 0.5) << last;
  EXPECT_TRUE(summary.contains("baseline_jitter_p99_ms") &&
              summary["baseline_jitter_p99_ms"].is_number())
      << last;
}

}  // namespace
}  // namespace ltnav::test
