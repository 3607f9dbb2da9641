// The robot endpoints and the telemetry stream, against the real server
// running the simulated robot in real time (5 Hz camera).

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>

#include <nlohmann/json.hpp>

#include "tests/support/json_schema.h"
#include "tests/support/serve_fixture.h"
#include "tests/support/websocket_client.h"

namespace ltnav::test {
namespace {

using nlohmann::json;
using ::testing::IsEmpty;

// Several camera frames at 5 Hz, with room for a loaded machine.
constexpr milliseconds kFewFrames{3000};

class RobotApiTest : public ServeTest {
 protected:
  std::optional<HttpResponse> Post(const std::string& target,
                                   const std::string& body) {
    return HttpRequest(kHost, port_, "POST", target, body, "application/json");
  }
  json Status() { return json::parse(Get("/api/v1/status")->body); }
  // The status once the loop has handled `frames` camera frames.
  json StatusAfterFrames(int frames) {
    const auto deadline = std::chrono::steady_clock::now() + kFewFrames;
    json s = Status();
    while (s["frames"].get<int>() < frames &&
           std::chrono::steady_clock::now() < deadline) {
      std::this_thread::sleep_for(milliseconds(50));
      s = Status();
    }
    return s;
  }
  // Reads stream messages until one has type `type`.
  std::optional<json> ReadUntilType(WebSocketClient& ws,
                                    const std::string& type) {
    const auto deadline = std::chrono::steady_clock::now() + kFewFrames;
    while (std::chrono::steady_clock::now() < deadline) {
      std::optional<std::string> text = ws.ReadText(kFewFrames);
      if (!text) return std::nullopt;
      json j = json::parse(*text, nullptr, false);
      if (j.is_object() && j.value("type", "") == type) return j;
    }
    return std::nullopt;
  }
};

TEST_F(RobotApiTest, StatusShowsTheSimulatedRobotRunning) {
  ASSERT_GE(StatusAfterFrames(2)["frames"].get<int>(), 2);

  const std::optional<HttpResponse> r = Get("/api/v1/status");

  ASSERT_TRUE(r.has_value());
  ASSERT_EQ(r->status, 200);
  const json body = json::parse(r->body);
  EXPECT_THAT(ValidateAgainstSchema(body, LoadSchema("status.json")),
              IsEmpty());
  EXPECT_EQ(body["mode"], "idle");
  EXPECT_GT(body["frames"].get<int>(), 0);
  // The paper's range: a few hundred landmarks per frame.
  EXPECT_GT(body["landmarks"].get<int>(), 100);
  EXPECT_TRUE(body.contains("truth"));
}

TEST_F(RobotApiTest, TeleopMovesTheRobotAndExpires) {
  const json before = StatusAfterFrames(1);

  for (int i = 0; i < 8; ++i) {
    const auto r =
        Post("/api/v1/teleop", R"({"linear_mps": 0.3, "angular_radps": 0.0})");
    ASSERT_TRUE(r.has_value());
    ASSERT_EQ(r->status, 200) << r->body;
    std::this_thread::sleep_for(milliseconds(200));
  }
  std::this_thread::sleep_for(milliseconds(1200));  // let the command expire
  const json after = Status();

  ASSERT_TRUE(before.contains("truth") && after.contains("truth"))
      << before.dump() << "\n"
      << after.dump();
  const double moved = std::hypot(after["truth"]["x_m"].get<double>() -
                                      before["truth"]["x_m"].get<double>(),
                                  after["truth"]["y_m"].get<double>() -
                                      before["truth"]["y_m"].get<double>());
  EXPECT_GT(moved, 0.2);
  EXPECT_EQ(after["mode"], "idle");
  EXPECT_EQ(after["commanded"]["linear_mps"], 0.0);
}

TEST_F(RobotApiTest, BadTeleopBodiesAreProblemsNamingTheField) {
  struct Case {
    std::string body;
    int status;
    std::string pointer;  // "" when the problem names no field
  };
  for (const Case& c : std::vector<Case>{
           {R"({"linear_mps": "fast", "angular_radps": 0})", 400,
            "#/linear_mps"},
           {R"({"linear_mps": 9, "angular_radps": 0})", 400, "#/linear_mps"},
           {R"({"linear_mps": 0.1})", 400, "#/angular_radps"},
           {R"({"linear_mps": 0.1, "angular_radps": 0, "turbo": true})", 400,
            "#/turbo"},
           {R"({"linear_mps": 1e999, "angular_radps": 0})", 400, ""},
           {"not json", 400, ""},
           {"[1, 2]", 400, ""}}) {
    const auto r = Post("/api/v1/teleop", c.body);
    ASSERT_TRUE(r.has_value()) << c.body;
    EXPECT_EQ(r->status, c.status) << c.body;
    EXPECT_EQ(r->headers.at("content-type"), "application/problem+json")
        << c.body;
    const json problem = json::parse(r->body);
    EXPECT_THAT(ValidateAgainstSchema(problem, LoadSchema("problem.json")),
                IsEmpty());
    if (!c.pointer.empty()) {
      EXPECT_EQ(problem["errors"][0]["pointer"], c.pointer) << c.body;
    }
  }
  const auto wrong_type =
      HttpRequest(kHost, port_, "POST", "/api/v1/teleop",
                  R"({"linear_mps":0,"angular_radps":0})", "text/plain");
  EXPECT_EQ(wrong_type->status, 415);
  EXPECT_EQ(json::parse(wrong_type->body)["type"],
            "/problems/unsupported-media-type");
  EXPECT_EQ(wrong_type->headers.at("accept-post"), "application/json");
  EXPECT_EQ(Get("/api/v1/teleop")->status, 405);
  EXPECT_EQ(Get("/api/v1/health")->status, 200);  // still healthy
}

TEST_F(RobotApiTest, EmergencyStopLatchesUntilReleased) {
  ASSERT_EQ(Post("/api/v1/estop", "")->status, 200);

  const auto refused =
      Post("/api/v1/teleop", R"({"linear_mps": 0.3, "angular_radps": 0})");
  std::this_thread::sleep_for(milliseconds(600));

  EXPECT_EQ(refused->status, 409);
  EXPECT_EQ(Status()["mode"], "estopped");
  EXPECT_EQ(Status()["estop_latched"], true);
  ASSERT_EQ(Post("/api/v1/estop/release", "")->status, 200);
  EXPECT_EQ(Post("/api/v1/teleop", R"({"linear_mps": 0.1, "angular_radps": 0})")
                ->status,
            200);
}

TEST_F(RobotApiTest, StreamSaysHelloAndSendsTelemetryAtTheCameraRate) {
  WebSocketClient ws;
  ASSERT_EQ(ws.Connect(kHost, port_, "/api/v1/stream"), 101)
      << ws.handshake_response();

  const std::optional<json> hello = ReadUntilType(ws, "hello");
  ASSERT_TRUE(hello.has_value());
  EXPECT_THAT(ValidateAgainstSchema(*hello, LoadSchema("stream-hello.json")),
              IsEmpty());
  // At the camera rate, judged on the samples' own clock (wall-clock gaps
  // depend on how loaded the machine is: a loop that fell behind catches up
  // in a burst): each sample is a new camera frame, and simulated time
  // advances by at least one frame period (5 Hz) between samples.
  std::optional<int64_t> last_frames;
  std::optional<double> last_sim_s;
  for (int telemetry = 0; telemetry < 5; ++telemetry) {
    const std::optional<json> t = ReadUntilType(ws, "telemetry");
    ASSERT_TRUE(t.has_value()) << "after " << telemetry << " samples";
    EXPECT_THAT(ValidateAgainstSchema(*t, LoadSchema("stream-telemetry.json")),
                IsEmpty());
    const int64_t frames = (*t)["frames"].get<int64_t>();
    if (last_frames) {
      EXPECT_GT(frames, *last_frames) << "a repeated sample";
    }
    last_frames = frames;
    ASSERT_TRUE(t->contains("sim_time_s")) << t->dump();
    const double sim_s = (*t)["sim_time_s"].get<double>();
    if (last_sim_s) {
      EXPECT_GE(sim_s - *last_sim_s, 0.2 - 1e-6);
    }
    last_sim_s = sim_s;
  }
}

TEST_F(RobotApiTest, StreamSubscribesToTruthAndRejectsBadMessages) {
  WebSocketClient ws;
  ASSERT_EQ(ws.Connect(kHost, port_, "/api/v1/stream"), 101);
  ASSERT_TRUE(ReadUntilType(ws, "hello").has_value());

  ASSERT_TRUE(ws.SendText(
      R"({"op": "subscribe", "topics": ["truth"], "decimate": 2})"));
  const std::optional<json> ack = ReadUntilType(ws, "subscribed");
  ASSERT_TRUE(ack.has_value());
  EXPECT_THAT((*ack)["topics"], ::testing::Contains("truth"));
  EXPECT_EQ((*ack)["decimate"], 2);
  const std::optional<json> truth = ReadUntilType(ws, "truth");
  ASSERT_TRUE(truth.has_value());
  EXPECT_TRUE((*truth)["world_from_body"].contains("x_m"));

  for (const char* bad :
       {"not json", R"({"op": "fly"})",
        R"({"op": "subscribe", "topics": ["secrets"]})",
        R"({"op": "subscribe", "topics": ["truth"], "decimate": 0})"}) {
    ASSERT_TRUE(ws.SendText(bad));
    const std::optional<json> error = ReadUntilType(ws, "error");
    ASSERT_TRUE(error.has_value()) << bad;
    EXPECT_FALSE((*error)["detail"].get<std::string>().empty());
  }
  EXPECT_TRUE(ReadUntilType(ws, "telemetry").has_value());  // still streaming
}

TEST_F(RobotApiTest, StreamRefusesAForeignOriginAndUnknownPaths) {
  WebSocketClient foreign;
  EXPECT_EQ(
      foreign.Connect(kHost, port_, "/api/v1/stream", "http://evil.example"),
      403);
  WebSocketClient same;
  EXPECT_EQ(same.Connect(kHost, port_, "/api/v1/stream",
                         "http://127.0.0.1:" + std::to_string(port_)),
            101);
  WebSocketClient elsewhere;
  EXPECT_EQ(elsewhere.Connect(kHost, port_, "/api/v1/other"), 404);
}

TEST_F(RobotApiTest, AClientThatNeverReadsDoesNotSlowTheLoop) {
  WebSocketClient stalled;  // connects and never reads
  ASSERT_EQ(stalled.Connect(kHost, port_, "/api/v1/stream"), 101);
  ASSERT_TRUE(stalled.SendText(R"({"op": "subscribe", "topics": ["truth"]})"));
  WebSocketClient reader;
  ASSERT_EQ(reader.Connect(kHost, port_, "/api/v1/stream"), 101);

  std::this_thread::sleep_for(milliseconds(2000));
  int samples = 0;
  while (ReadUntilType(reader, "telemetry").has_value() && samples < 3)
    ++samples;

  EXPECT_EQ(samples, 3);
  const double rate = Status()["loop_rate_hz"].get<double>();
  // Not slowed: at least 4 of the camera's 5 Hz. (It reads above 5 Hz while
  // the paced simulator catches up after the machine stalled the process:
  // 6.2 and 8.5 Hz seen on a loaded 2-core machine, so no upper bound.)
  EXPECT_GT(rate, 4.0);
}

TEST_F(RobotApiTest, SigtermWithOpenStreamsExitsCleanlyWithinOneSecond) {
  WebSocketClient ws;
  ASSERT_EQ(ws.Connect(kHost, port_, "/api/v1/stream"), 101);
  ASSERT_TRUE(ReadUntilType(ws, "telemetry").has_value());

  server_->Signal(SIGTERM);
  const std::optional<int> status = server_->Wait(kShutdownDeadline);

  ASSERT_TRUE(status.has_value()) << "still running after SIGTERM";
  EXPECT_TRUE(WIFEXITED(*status) && WEXITSTATUS(*status) == 0);
}

}  // namespace
}  // namespace ltnav::test
