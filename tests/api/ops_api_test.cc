// Teach, repeat, missions and operations against the real `ltnav serve`
//: a mission planner's day through the API alone, and the
// conflicts and bad inputs of those endpoints. The simulator runs 4x faster
// than real time (--sim-speed 4) so the day takes seconds, not minutes.
// Every body is checked against its schema in proto/schemas.

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "tests/support/json_schema.h"
#include "tests/support/serve_fixture.h"
#include "tests/support/websocket_client.h"

namespace ltnav::test {
namespace {

using nlohmann::json;
using ::testing::IsEmpty;

constexpr double kTeachSpeedMps = 0.3;
// Wall time for a repeat or mission of a few metres at 4x; generous.
constexpr seconds kRepeatDeadline{60};

// Collects every stream message on a thread of its own, so the test never
// misses an event while it talks REST.
class StreamRecorder {
 public:
  bool Start(int port) {
    if (ws_.Connect(kHost, port, "/api/v1/stream") != 101) return false;
    thread_ = std::thread([this] {
      while (!stop_) {
        std::optional<std::string> text = ws_.ReadText(milliseconds(100));
        if (!text) continue;
        json j = json::parse(*text, nullptr, false);
        std::lock_guard lock(mu_);
        messages_.push_back(std::move(j));
      }
    });
    return true;
  }
  ~StreamRecorder() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    ws_.Close();
  }
  std::vector<json> Messages() {
    std::lock_guard lock(mu_);
    return messages_;
  }
  // The first event `event` for `operation_id`, waiting up to `deadline`.
  std::optional<json> WaitEvent(const std::string& event, int64_t operation_id,
                                seconds deadline) {
    const auto end = std::chrono::steady_clock::now() + deadline;
    while (std::chrono::steady_clock::now() < end) {
      for (const json& m : Messages()) {
        if (m.value("type", "") == "event" && m.value("event", "") == event &&
            m.value("operation_id", int64_t{0}) == operation_id) {
          return m;
        }
      }
      std::this_thread::sleep_for(milliseconds(20));
    }
    return std::nullopt;
  }

 private:
  WebSocketClient ws_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::mutex mu_;
  std::vector<json> messages_;
};

class OpsApiTest : public ServeTest {
 protected:
  std::vector<std::string> ExtraFlags() const override {
    return {"--sim-speed", "4"};
  }
  void SetUp() override {
    launched_ = std::chrono::steady_clock::now();
    ServeTest::SetUp();
  }

  HttpResponse Post(const std::string& target, const json& body) {
    std::optional<HttpResponse> r = HttpRequest(
        kHost, port_, "POST", target, body.dump(), "application/json");
    EXPECT_TRUE(r.has_value()) << target;
    return r.value_or(HttpResponse{});
  }
  HttpResponse PostEmpty(const std::string& target) {
    std::optional<HttpResponse> r = HttpRequest(kHost, port_, "POST", target);
    EXPECT_TRUE(r.has_value()) << target;
    return r.value_or(HttpResponse{});
  }
  HttpResponse Delete(const std::string& target) {
    std::optional<HttpResponse> r = HttpRequest(kHost, port_, "DELETE", target);
    EXPECT_TRUE(r.has_value()) << target;
    return r.value_or(HttpResponse{});
  }
  json GetJson(const std::string& target) {
    std::optional<HttpResponse> r = Get(target);
    EXPECT_TRUE(r.has_value() && r->status == 200)
        << target << ": " << (r ? r->body : "");
    return r ? json::parse(r->body, nullptr, false) : json();
  }
  static json Body(const HttpResponse& r) {
    return json::parse(r.body, nullptr, false);
  }

  // An operation body: valid against operation.json.
  static json Operation(const HttpResponse& r, int status) {
    EXPECT_EQ(r.status, status) << r.body;
    const json body = Body(r);
    EXPECT_THAT(ValidateAgainstSchema(body, LoadSchema("operation.json")),
                IsEmpty());
    return body;
  }
  // A problem of `status` (and, when given, naming `pointer`).
  static void ExpectProblem(const HttpResponse& r, int status,
                            const std::string& pointer = "") {
    EXPECT_EQ(r.status, status) << r.body;
    EXPECT_EQ(
        r.headers.count("content-type") ? r.headers.at("content-type") : "",
        "application/problem+json");
    const json body = Body(r);
    EXPECT_THAT(ValidateAgainstSchema(body, LoadSchema("problem.json")),
                IsEmpty());
    if (!pointer.empty()) {
      ASSERT_TRUE(body.contains("errors")) << r.body;
      EXPECT_EQ(body["errors"][0]["pointer"], "#" + pointer) << r.body;
    }
  }
  // A 409 (or another status) whose problem type is "/problems/<type>".
  static void ExpectConflict(const HttpResponse& r, const std::string& type,
                             int status = 409) {
    ExpectProblem(r, status);
    EXPECT_EQ(Body(r).value("type", ""), "/problems/" + type) << r.body;
  }

  json Status() {
    const json s = GetJson("/api/v1/status");
    EXPECT_THAT(ValidateAgainstSchema(s, LoadSchema("status.json")), IsEmpty());
    return s;
  }
  static double Distance(const json& a, const json& b) {
    return std::hypot(a["x_m"].get<double>() - b["x_m"].get<double>(),
                      a["y_m"].get<double>() - b["y_m"].get<double>());
  }

  // Drives straight by teleop (renewed every 100 ms) for `distance_m`, then
  // stops as an operator releasing the stick does (a zero command: left to
  // the teleop timeout, a loaded machine let the robot run on for metres,
  // through the lab's wall) and waits until the robot stands still.
  void DriveStraight(double distance_m) {
    const json start = Status()["truth"];
    const auto end = std::chrono::steady_clock::now() + kRepeatDeadline;
    while (Distance(Status()["truth"], start) < distance_m &&
           std::chrono::steady_clock::now() < end) {
      const HttpResponse r =
          Post("/api/v1/teleop",
               {{"linear_mps", kTeachSpeedMps}, {"angular_radps", 0.0}});
      ASSERT_EQ(r.status, 200) << r.body;
      std::this_thread::sleep_for(milliseconds(100));
    }
    const HttpResponse stop =
        Post("/api/v1/teleop", {{"linear_mps", 0.0}, {"angular_radps", 0.0}});
    ASSERT_EQ(stop.status, 200) << stop.body;
    while (std::abs(Status()["speed_mps"].get<double>()) > 1e-3 &&
           std::chrono::steady_clock::now() < end) {
      std::this_thread::sleep_for(milliseconds(50));
    }
  }

  // Turns in place by teleop until the robot faces `yaw_rad` (within
  // 0.03 rad), then stops, as an operator lines the robot up before a
  // teach. A repeat ends wherever the Repeater judged the goal reached and
  // leaves the heading it arrived with: a straight teach from there could
  // run into the lab's furniture.
  void FaceHeading(double yaw_rad) {
    const auto end = std::chrono::steady_clock::now() + kRepeatDeadline;
    const auto error = [&] {
      return std::remainder(
          yaw_rad - Status()["truth"]["yaw_rad"].get<double>(), 2 * M_PI);
    };
    for (double e = error();
         std::abs(e) > 0.03 && std::chrono::steady_clock::now() < end;
         e = error()) {
      const HttpResponse r =
          Post("/api/v1/teleop",
               {{"linear_mps", 0.0},
                {"angular_radps", std::clamp(1.5 * e, -0.5, 0.5)}});
      ASSERT_EQ(r.status, 200) << r.body;
      std::this_thread::sleep_for(milliseconds(20));
    }
    const HttpResponse stop =
        Post("/api/v1/teleop", {{"linear_mps", 0.0}, {"angular_radps", 0.0}});
    ASSERT_EQ(stop.status, 200) << stop.body;
    for (double last = error() + 1; std::abs(error() - last) > 1e-3 &&
                                    std::chrono::steady_clock::now() < end;) {
      last = error();
      std::this_thread::sleep_for(milliseconds(100));
    }
  }

  // Teaches a straight route between two workspaces; returns the route id.
  int64_t Teach(const std::string& name, int64_t from, int64_t to,
                double distance_m) {
    const HttpResponse started = Post(
        "/api/v1/teach",
        {{"name", name}, {"from_workspace_id", from}, {"to_workspace_id", to}});
    const json op = Operation(started, 202);
    EXPECT_EQ(op["kind"], "teach");
    EXPECT_EQ(op["state"], "running");
    EXPECT_EQ(
        started.headers.count("location") ? started.headers.at("location") : "",
        "/api/v1/operations/" + std::to_string(op["id"].get<int64_t>()));
    DriveStraight(distance_m);
    const json s = Status();
    EXPECT_EQ(s["mode"], "teaching");
    EXPECT_EQ(s["operation_id"], op["id"]);
    EXPECT_GE(s["viewframe_count"].get<int>(), 2);

    const json stopped = Operation(PostEmpty("/api/v1/teach/stop"), 200);
    EXPECT_EQ(stopped["state"], "succeeded") << stopped.dump();
    EXPECT_GE(stopped["result"]["viewframes"].get<int>(), 2);
    return stopped["result"].value("route_id", int64_t{0});
  }

  // Repeats `route_id` and waits for goal_reached on the stream; returns
  // the finished operation.
  json Repeat(StreamRecorder& stream, int64_t route_id,
              const std::string& direction) {
    const json op =
        Operation(Post("/api/v1/repeat",
                       {{"route_id", route_id}, {"direction", direction}}),
                  202);
    const int64_t id = op["id"].get<int64_t>();
    EXPECT_TRUE(
        stream.WaitEvent("goal_reached", id, kRepeatDeadline).has_value())
        << "no goal_reached for repeat " << id;
    return WaitEnded(id);
  }

  json WaitEnded(int64_t id) {
    const auto end = std::chrono::steady_clock::now() + kRepeatDeadline;
    json op;
    do {
      op = Operation(*Get("/api/v1/operations/" + std::to_string(id)), 200);
      if (op["state"] != "running" && op["state"] != "paused") return op;
      std::this_thread::sleep_for(milliseconds(50));
    } while (std::chrono::steady_clock::now() < end);
    ADD_FAILURE() << "operation " << id << " did not end: " << op.dump();
    return op;
  }

  // Just before the server started: its clocks began after this.
  std::chrono::steady_clock::time_point launched_;

  bool WaitMode(const std::string& mode) {
    const auto end = std::chrono::steady_clock::now() + seconds(5);
    while (Status()["mode"] != mode) {
      if (std::chrono::steady_clock::now() > end) return false;
      std::this_thread::sleep_for(milliseconds(20));
    }
    return true;
  }

  // Kills the server (a power cut, as far as SQLite can tell) and starts a
  // new one on the same data dir.
  void KillAndRestart(int signal_number = SIGKILL) {
    server_->Signal(signal_number);
    const std::optional<int> status = server_->Wait(
        signal_number == SIGKILL ? seconds(5) : kShutdownDeadline);
    ASSERT_TRUE(status.has_value()) << "no exit within the deadline";
    if (signal_number != SIGKILL) {
      EXPECT_TRUE(WIFEXITED(*status) && WEXITSTATUS(*status) == 0);
    }
    server_ = std::make_unique<ChildProcess>(
        LtnavBinary(),
        std::vector<std::string>{"serve", "--port", "0", "--data",
                                 dir_.File("data"), "--sim-speed", "4"},
        dir_.File("stderr2.log"));
    std::optional<std::string> line = server_->ReadLine(kStartupTimeout);
    ASSERT_TRUE(line.has_value()) << ReadFile(dir_.File("stderr2.log"));
    port_ = PortFromListeningLine(*line);
    ASSERT_GT(port_, 0);
  }

  int64_t CreateWorkspace(const std::string& name) {
    const HttpResponse r = Post("/api/v1/workspaces", {{"name", name}});
    EXPECT_EQ(r.status, 201) << r.body;
    return Body(r).value("id", int64_t{0});
  }
};

TEST_F(OpsApiTest, AMissionPlannersDay) {
  StreamRecorder stream;
  ASSERT_TRUE(stream.Start(port_));
  const int64_t a = CreateWorkspace("dock");
  const int64_t b = CreateWorkspace("bench");
  const int64_t c = CreateWorkspace("door");
  const json home = Status()["truth"];

  // Teach dock → bench by teleop; stop saves it.
  const int64_t ab = Teach("dock-bench", a, b, 2.0);
  ASSERT_GT(ab, 0);
  const json route = GetJson("/api/v1/routes/" + std::to_string(ab));
  EXPECT_EQ(route["name"], "dock-bench");
  EXPECT_EQ(route["complete"], true);

  // Back to the dock in reverse, then forward to the bench again.
  const json back = Repeat(stream, ab, "reverse");
  EXPECT_EQ(back["state"], "succeeded") << back.dump();
  EXPECT_EQ(back["result"]["outcome"], "reached");
  EXPECT_LT(Distance(Status()["truth"], home), 0.4);
  const json there = Repeat(stream, ab, "forward");
  EXPECT_EQ(there["state"], "succeeded") << there.dump();

  // Both runs are logged with their outcome.
  const json runs = GetJson("/api/v1/routes/" + std::to_string(ab) + "/runs");
  ASSERT_EQ(runs["runs"].size(), 2u) << runs.dump();
  for (const json& run : runs["runs"]) EXPECT_EQ(run["outcome"], "reached");
  // A repeat's result has its fields (proto/schemas/operation.json) and the
  // metrics its run log holds, key for key.
  const auto keys = [](const json& object) {
    std::vector<std::string> names;
    for (const auto& [name, value] : object.items()) names.push_back(name);
    return names;
  };
  for (const json* repeat : {&back, &there}) {
    const json& result = (*repeat)["result"];
    EXPECT_THAT(keys(result), ::testing::ElementsAre(
                                  "metrics", "outcome", "route_id", "run_id",
                                  "viewframe_count", "viewframes_reached"))
        << result.dump();
    EXPECT_THAT(
        keys(result["metrics"]),
        ::testing::ElementsAre("distance_m", "duration_s", "frames",
                               "lost_frames", "mean_matches", "switches",
                               "viewframe_count", "viewframes_reached"));
    EXPECT_EQ(result["route_id"], ab);
    const json* logged = nullptr;
    for (const json& run : runs["runs"]) {
      if (run["id"] == result["run_id"]) logged = &run;
    }
    ASSERT_NE(logged, nullptr) << result.dump();
    EXPECT_EQ(result["metrics"], (*logged)["metrics"]);
  }

  // Teach bench → door, on along the dock → bench line, then a mission
  // door → dock over both routes.
  FaceHeading(home["yaw_rad"].get<double>());
  const int64_t bc = Teach("bench-door", b, c, 1.5);
  ASSERT_GT(bc, 0);
  const HttpResponse started = Post(
      "/api/v1/missions", {{"from_workspace_id", c}, {"to_workspace_id", a}});
  const json mission = Operation(started, 202);
  ASSERT_EQ(mission["legs"].size(), 2u);
  EXPECT_EQ(mission["legs"][0]["route_id"], bc);
  EXPECT_EQ(mission["legs"][0]["reverse"], true);
  EXPECT_EQ(mission["legs"][1]["route_id"], ab);
  EXPECT_EQ(mission["legs"][1]["reverse"], true);
  const json done = WaitEnded(mission["id"].get<int64_t>());
  EXPECT_EQ(done["state"], "succeeded") << done.dump();
  EXPECT_EQ(done["progress"], 1.0);
  EXPECT_LT(Distance(Status()["truth"], home), 0.4);

  // The stream told the story, every message in its schema.
  std::set<std::string> events;
  bool saw_repeat_telemetry = false;
  size_t rotation_landmarks = 0, flow_vectors = 0, flow_away = 0;
  for (const json& m : stream.Messages()) {
    const std::string type = m.value("type", "");
    if (type == "event") {
      EXPECT_THAT(ValidateAgainstSchema(m, LoadSchema("stream-event.json")),
                  IsEmpty())
          << m.dump();
      events.insert(m["event"].get<std::string>());
    } else if (type == "telemetry") {
      EXPECT_THAT(ValidateAgainstSchema(m, LoadSchema("stream-telemetry.json")),
                  IsEmpty())
          << m.dump();
      saw_repeat_telemetry =
          saw_repeat_telemetry ||
          (m["mode"] == "repeating" && m.contains("homing_azimuth_rad"));
      if (m["mode"] == "repeating" && m.contains("flow")) {
        rotation_landmarks += m["rotation_landmarks"].size();
        // Driving towards the viewframe, a landmark's flow leads away from
        // the homing direction.
        const double h_az = m["homing_azimuth_rad"],
                     h_el = m["homing_elevation_rad"];
        const auto cos_to_h = [&](double az, double el) {  // of the angle to h
          return std::cos(el) * std::cos(h_el) * std::cos(az - h_az) +
                 std::sin(el) * std::sin(h_el);
        };
        for (const json& f : m["flow"]) {
          const double az = f[0], el = f[1], daz = f[2], del = f[3];
          ++flow_vectors;
          flow_away += cos_to_h(az + daz, el + del) < cos_to_h(az, el);
        }
      }
    }
  }
  EXPECT_TRUE(saw_repeat_telemetry);
  EXPECT_GT(rotation_landmarks, 0u);
  EXPECT_GT(flow_vectors, 0u);
  EXPECT_GE(flow_away, flow_vectors * 8 / 10)
      << flow_away << " of " << flow_vectors;
  for (const char* e : {"mode", "viewframe_switch", "goal_reached",
                        "mission_progress", "operation"}) {
    EXPECT_TRUE(events.count(e)) << "no " << e << " event";
  }
  const json list = GetJson("/api/v1/operations");
  EXPECT_THAT(ValidateAgainstSchema(list, LoadSchema("operations.json")),
              IsEmpty());
  EXPECT_EQ(list["operations"][0]["id"], mission["id"]);  // newest first
}

TEST_F(OpsApiTest, ARepeatsTraceTheRouteGeometryAndThePlotComeOut) {
  StreamRecorder stream;
  ASSERT_TRUE(stream.Start(port_));
  const json home = Status()["truth"];
  const int64_t route =
      Teach("traced", CreateWorkspace("a"), CreateWorkspace("b"), 1.5);
  ASSERT_GT(route, 0);
  // How far the teach went (the robot coasts on past 1.5 m until teleop
  // lapses).
  const double taught_m = Distance(Status()["truth"], home);
  const auto repeat_posted = std::chrono::steady_clock::now();
  const json back = Repeat(stream, route, "reverse");
  const auto repeat_seen_ended = std::chrono::steady_clock::now();
  ASSERT_EQ(back["result"]["outcome"], "reached") << back.dump();
  const std::string base = "/api/v1/routes/" + std::to_string(route);

  const json runs = GetJson(base + "/runs");
  ASSERT_EQ(runs["runs"].size(), 1u);
  EXPECT_GT(runs["runs"][0]["trace_bytes"].get<int64_t>(), 0);
  const json trace =
      GetJson(base + "/runs/" +
              std::to_string(runs["runs"][0]["id"].get<int64_t>()) + "/trace");
  EXPECT_THAT(ValidateAgainstSchema(trace, LoadSchema("run-trace.json")),
              IsEmpty());
  const json& samples = trace["samples"];
  ASSERT_GE(samples.size(), 5u) << trace.dump();
  const int viewframes = GetJson(base)["statistics"]["viewframes"].get<int>();
  std::set<std::string> modes;
  for (size_t i = 0; i < samples.size(); ++i) {
    const json& s = samples[i];
    modes.insert(s["mode"].get<std::string>());
    EXPECT_GE(s["viewframe"].get<int>(), 0);
    EXPECT_LT(s["viewframe"].get<int>(), viewframes);
    EXPECT_FALSE(s["odom_x_m"].is_null());
    EXPECT_FALSE(s["truth_x_m"].is_null());
    if (i > 0) {
      EXPECT_GT(s["t_s"].get<double>(), samples[i - 1]["t_s"].get<double>());
      EXPECT_GT(s["sim_time_s"].get<double>(),
                samples[i - 1]["sim_time_s"].get<double>());
    }
  }
  EXPECT_TRUE(modes.count("following"));
  // t_s is the loop's (wall) clock: the samples span no more wall time than
  // the test waited for the repeat. sim_time_s is the simulator's, which the
  // pacer holds to at most --sim-speed 4 times the wall time since the server
  // started (plus its first frame, 0.2 s). That is all it promises: a loaded
  // machine runs it slower, and after a stall it catches up faster (7.4
  // times the loop's clock over one repeat, seen at load 18 on 2 cores), so
  // their ratio over a repeat is no fixed 4.
  const double sim_span = samples.back()["sim_time_s"].get<double>() -
                          samples.front()["sim_time_s"].get<double>();
  const double loop_span = samples.back()["t_s"].get<double>() -
                           samples.front()["t_s"].get<double>();
  const auto wall_s = [](auto from, auto to) {
    return std::chrono::duration<double>(to - from).count();
  };
  EXPECT_GT(sim_span, 0.0);
  EXPECT_GT(loop_span, 0.0);
  EXPECT_LE(loop_span, wall_s(repeat_posted, repeat_seen_ended));
  EXPECT_LE(samples.back()["sim_time_s"].get<double>(),
            4.0 * wall_s(launched_, std::chrono::steady_clock::now()) + 0.2);
  // Reversed: the trace ends where the teach began (true pose, world frame).
  EXPECT_LT(std::hypot(samples.back()["truth_x_m"].get<double>() -
                           home["x_m"].get<double>(),
                       samples.back()["truth_y_m"].get<double>() -
                           home["y_m"].get<double>()),
            0.5);
  const std::optional<HttpResponse> csv = Get(
      base + "/runs/" + std::to_string(runs["runs"][0]["id"].get<int64_t>()) +
      "/trace?format=csv");
  ASSERT_TRUE(csv.has_value());
  EXPECT_EQ(csv->status, 200);
  EXPECT_EQ(
      static_cast<size_t>(std::count(csv->body.begin(), csv->body.end(), '\n')),
      samples.size() + 1);

  // The taught route's geometry, from the wheel odometry while teaching.
  const json geometry = GetJson(base + "/geometry");
  EXPECT_THAT(
      ValidateAgainstSchema(geometry, LoadSchema("route-geometry.json")),
      IsEmpty());
  EXPECT_EQ(geometry["positioned_viewframes"], viewframes);
  ASSERT_EQ(geometry["path_m"].size(), static_cast<size_t>(viewframes));
  EXPECT_NEAR(geometry["path_m"][0][0].get<double>(), 0.0, 0.1);
  // Straight ahead, as far as the robot went (wheel odometry errs by a few %).
  EXPECT_NEAR(geometry["path_m"].back()[0].get<double>(), taught_m,
              0.1 * taught_m + 0.1);
  EXPECT_NEAR(geometry["path_m"].back()[1].get<double>(), 0.0, 0.2);
  const std::optional<HttpResponse> plot = Get(base + "/plot.png");
  ASSERT_TRUE(plot.has_value());
  EXPECT_EQ(plot->status, 200);
  EXPECT_EQ(plot->body.rfind("\x89PNG", 0), 0u);

  // The stream's loop messages carry the simulator's clock; it only grows.
  double last_sim_s = -1.0;
  size_t telemetry = 0, loop_events = 0;
  for (const json& m : stream.Messages()) {
    if (m.value("type", "") == "telemetry") {
      ASSERT_TRUE(m.contains("sim_time_s")) << m.dump();
      EXPECT_GE(m["sim_time_s"].get<double>(), last_sim_s);
      last_sim_s = m["sim_time_s"].get<double>();
      ++telemetry;
    } else if (m.value("event", "") == "viewframe_switch") {
      EXPECT_TRUE(m.contains("sim_time_s")) << m.dump();
      EXPECT_THAT(ValidateAgainstSchema(m, LoadSchema("stream-event.json")),
                  IsEmpty());
      ++loop_events;
    }
  }
  EXPECT_GT(telemetry, 10u);
  EXPECT_GT(loop_events, 0u);
}

TEST_F(OpsApiTest, ConflictsAndBadInputsAreProblems) {
  ExpectConflict(PostEmpty("/api/v1/teach/stop"), "mode-conflict");
  ExpectConflict(PostEmpty("/api/v1/repeat/pause"), "mode-conflict");
  ExpectConflict(PostEmpty("/api/v1/repeat/resume"), "mode-conflict");
  // A body that is not JSON is refused for its media type, before it is read.
  ExpectConflict(*HttpRequest(kHost, port_, "POST", "/api/v1/teach",
                              R"({"name": "x"})", "text/plain"),
                 "unsupported-media-type", 415);
  ExpectConflict(*HttpRequest(kHost, port_, "POST", "/api/v1/teach",
                              R"({"name": "x"})", ""),
                 "unsupported-media-type", 415);
  ExpectProblem(Post("/api/v1/teach", json::object()), 400, "/name");
  ExpectProblem(Post("/api/v1/teach", {{"name", "x"}, {"budget_bytes", -1}}),
                400, "/budget_bytes");
  ExpectProblem(Post("/api/v1/teach", {{"name", "x"}, {"colour", "red"}}), 400,
                "/colour");
  ExpectProblem(
      Post("/api/v1/teach", {{"name", "x"}, {"from_workspace_id", 77}}), 404);
  ExpectProblem(Post("/api/v1/repeat", {{"route_id", "one"}}), 400,
                "/route_id");
  ExpectProblem(
      Post("/api/v1/repeat", {{"route_id", 5}, {"direction", "sideways"}}), 400,
      "/direction");
  ExpectProblem(Post("/api/v1/repeat", {{"route_id", 999}}), 404);
  ExpectProblem(Post("/api/v1/missions",
                     {{"from_workspace_id", 1}, {"to_workspace_id", 1}}),
                400, "/to_workspace_id");
  ExpectProblem(Post("/api/v1/missions",
                     {{"from_workspace_id", 1}, {"to_workspace_id", 2}}),
                404);
  for (const json& bad : {json(0), json(100.5), json("40")}) {
    ExpectProblem(Post("/api/v1/missions", {{"from_workspace_id", 1},
                                            {"to_workspace_id", 2},
                                            {"budget_pct", bad}}),
                  400, "/budget_pct");
  }
  ExpectProblem(*Get("/api/v1/operations/12345"), 404);

  // One teach at a time; nothing else while it runs.
  const json teach = Operation(Post("/api/v1/teach", {{"name", "t"}}), 202);
  ExpectConflict(Post("/api/v1/teach", {{"name", "again"}}), "mode-conflict");
  ExpectConflict(Post("/api/v1/repeat", {{"route_id", 1}}), "mode-conflict");
  ExpectConflict(Post("/api/v1/missions",
                      {{"from_workspace_id", 1}, {"to_workspace_id", 2}}),
                 "mode-conflict");
  EXPECT_TRUE(WaitMode("teaching"));  // the loop applies it at its next frame
  // Naming another operation, or this one on a repeat's endpoint, changes
  // nothing.
  const int64_t teach_id = teach["id"].get<int64_t>();
  ExpectConflict(Post("/api/v1/teach/stop", {{"operation_id", teach_id + 100}}),
                 "operation-mismatch");
  ExpectConflict(Post("/api/v1/repeat/stop", {{"operation_id", teach_id}}),
                 "operation-mismatch");
  ExpectProblem(Post("/api/v1/teach/stop", {{"operation_id", "mine"}}), 400,
                "/operation_id");
  ExpectProblem(Post("/api/v1/teach/stop", {{"colour", 1}}), 400, "/colour");
  EXPECT_EQ(GetJson("/api/v1/operations/" + std::to_string(teach_id))["state"],
            "running");
  EXPECT_THAT(ValidateAgainstSchema(GetJson("/api/v1/teach/interrupted"),
                                    LoadSchema("interrupted-teaches.json")),
              IsEmpty());
  EXPECT_TRUE(GetJson("/api/v1/teach/interrupted")["teaches"]
                  .empty());  // running, not interrupted

  const std::string location =
      "/api/v1/operations/" + std::to_string(teach["id"].get<int64_t>());
  const json cancelled = Operation(Delete(location), 200);
  EXPECT_EQ(cancelled["state"], "cancelled");
  ExpectConflict(Delete(location), "operation-ended");
  EXPECT_TRUE(GetJson("/api/v1/routes")["routes"].empty());

  // E-stopped: no teach until released.
  ASSERT_EQ(PostEmpty("/api/v1/estop").status, 200);
  ExpectConflict(Post("/api/v1/teach", {{"name", "t"}}), "estop-latched");
  ExpectConflict(
      Post("/api/v1/teleop", {{"linear_mps", 0.1}, {"angular_radps", 0.0}}),
      "estop-latched");
  ASSERT_EQ(PostEmpty("/api/v1/estop/release").status, 200);
  const json t2 = Operation(Post("/api/v1/teach", {{"name", "t2"}}), 202);
  ExpectConflict(Post("/api/v1/teach/cancel", {{"operation_id", teach_id}}),
                 "operation-mismatch");
  EXPECT_EQ(
      Operation(Post("/api/v1/teach/cancel", {{"operation_id", t2["id"]}}),
                200)["state"],
      "cancelled");
  EXPECT_EQ(GetJson("/api/v1/health")["status"], "ok");

  // Two operations, newest first, one per page.
  const std::optional<HttpResponse> first = Get("/api/v1/operations?limit=1");
  ASSERT_TRUE(first.has_value());
  const json page1 = Body(*first);
  EXPECT_THAT(ValidateAgainstSchema(page1, LoadSchema("operations.json")),
              IsEmpty());
  ASSERT_EQ(page1["operations"].size(), 1u);
  EXPECT_EQ(page1["operations"][0]["id"], t2["id"]);
  ASSERT_TRUE(page1["next"].is_string()) << page1.dump();
  EXPECT_EQ(first->headers.at("link"),
            "<" + page1["next"].get<std::string>() + ">; rel=\"next\"");
  const json page2 = GetJson(page1["next"].get<std::string>());
  ASSERT_EQ(page2["operations"].size(), 1u);
  EXPECT_EQ(page2["operations"][0]["id"], teach_id);
  EXPECT_TRUE(page2["next"].is_null());
  EXPECT_EQ(GetJson("/api/v1/operations")["operations"].size(), 2u);
  ExpectProblem(*Get("/api/v1/operations?limit=0"), 400, "/limit");
  ExpectProblem(*Get("/api/v1/operations?limit=1001"), 400, "/limit");
  ExpectProblem(*Get("/api/v1/operations?cursor=2"), 400, "/cursor");
}

// `serve --camera render`: the simulator's world drawn as ring images and
// run through the vision pipeline, teach and repeat end to end.
class RenderedOpsApiTest : public OpsApiTest {
 protected:
  std::vector<std::string> ExtraFlags() const override {
    return {"--sim-speed", "2", "--camera", "render"};
  }
};

TEST_F(RenderedOpsApiTest, TeachAndRepeatHomeThroughImages) {
  StreamRecorder stream;
  ASSERT_TRUE(stream.Start(port_));
  // The true pose comes with the first camera frame, and a rendered frame
  // takes a while.
  const auto end = std::chrono::steady_clock::now() + kRepeatDeadline;
  json home = Status()["truth"];
  while (home.is_null() && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(milliseconds(50));
    home = Status()["truth"];
  }
  ASSERT_TRUE(home.is_object())
      << "no camera frame within " << kRepeatDeadline.count() << " s";
  const int64_t route =
      Teach("rendered", CreateWorkspace("a"), CreateWorkspace("b"), 1.5);
  ASSERT_GT(route, 0);

  const json back = Repeat(stream, route, "reverse");
  EXPECT_EQ(back["state"], "succeeded") << back.dump();
  EXPECT_EQ(back["result"]["outcome"], "reached");
  EXPECT_LT(Distance(Status()["truth"], home), 0.3);
}

TEST_F(OpsApiTest, SigtermDuringARepeatStopsTheRobotAndLogsTheRunAborted) {
  const int64_t a = CreateWorkspace("a");
  const int64_t b = CreateWorkspace("b");
  const int64_t route_id = Teach("short", a, b, 1.5);
  ASSERT_GT(route_id, 0);
  Operation(Post("/api/v1/repeat",
                 {{"route_id", route_id}, {"direction", "reverse"}}),
            202);
  ASSERT_TRUE(WaitMode("repeating"));
  // The repeater drives: teleop is refused, not silently dropped.
  ExpectConflict(
      Post("/api/v1/teleop", {{"linear_mps", 0.2}, {"angular_radps", 0.0}}),
      "mode-conflict");
  // /metrics reads the repeater's matches while it drives.
  bool matched = false;
  for (int i = 0; i < 50 && !matched; ++i) {
    const std::optional<HttpResponse> m = Get("/metrics");
    ASSERT_TRUE(m.has_value());
    const size_t at = m->body.find("\nltnav_matches ");
    ASSERT_NE(at, std::string::npos) << m->body;
    matched = std::atof(m->body.c_str() + at + 15) > 0;
    if (!matched) std::this_thread::sleep_for(milliseconds(100));
  }
  EXPECT_TRUE(matched) << "ltnav_matches stayed 0 during the repeat";

  KillAndRestart(SIGTERM);  // exits 0 within the shutdown deadline

  const json runs =
      GetJson("/api/v1/routes/" + std::to_string(route_id) + "/runs");
  ASSERT_EQ(runs["runs"].size(), 1u) << runs.dump();
  EXPECT_EQ(runs["runs"][0]["outcome"], "aborted");
  EXPECT_EQ(Status()["mode"], "idle");
}

TEST_F(OpsApiTest, ATeachCutByAPowerLossIsOfferedAndFinishedAfterRestart) {
  const json teach =
      Operation(Post("/api/v1/teach", {{"name", "cut-short"}}), 202);
  ASSERT_TRUE(WaitMode("teaching"));
  DriveStraight(1.5);
  const int viewframes = Status()["viewframe_count"].get<int>();
  ASSERT_GE(viewframes, 2);

  KillAndRestart();

  const json interrupted = GetJson("/api/v1/teach/interrupted");
  EXPECT_THAT(ValidateAgainstSchema(interrupted,
                                    LoadSchema("interrupted-teaches.json")),
              IsEmpty());
  ASSERT_EQ(interrupted["teaches"].size(), 1u) << interrupted.dump();
  const json& t = interrupted["teaches"][0];
  EXPECT_EQ(t["name"], "cut-short");
  // Every viewframe was checkpointed: at most the last one is lost.
  EXPECT_GE(t["viewframes"].get<int>(), viewframes - 1);
  const std::string base =
      "/api/v1/teach/interrupted/" + std::to_string(t["id"].get<int64_t>());
  const HttpResponse finished = PostEmpty(base + "/finish");
  ASSERT_EQ(finished.status, 201) << finished.body;
  const int64_t route_id = Body(finished)["route_id"].get<int64_t>();
  EXPECT_EQ(GetJson("/api/v1/routes/" + std::to_string(route_id))["complete"],
            true);
  EXPECT_TRUE(GetJson("/api/v1/teach/interrupted")["teaches"].empty());
  ExpectProblem(PostEmpty(base + "/finish"), 404);
  ExpectProblem(Delete(base), 404);
}

TEST_F(OpsApiTest, SigkillDuringARepeatRestartsIdleWithTheRunLoggedAborted) {
  const int64_t a = CreateWorkspace("a");
  const int64_t b = CreateWorkspace("b");
  const int64_t route_id = Teach("killed", a, b, 1.5);
  ASSERT_GT(route_id, 0);
  const std::string runs_path =
      "/api/v1/routes/" + std::to_string(route_id) + "/runs";
  const json before = GetJson(runs_path);
  Operation(Post("/api/v1/repeat",
                 {{"route_id", route_id}, {"direction", "reverse"}}),
            202);
  ASSERT_TRUE(WaitMode("repeating"));
  // The run is in the library while the robot drives.
  const json during = GetJson(runs_path);
  EXPECT_THAT(ValidateAgainstSchema(during, LoadSchema("route-runs.json")),
              IsEmpty());
  ASSERT_EQ(during["runs"].size(), before["runs"].size() + 1) << during.dump();
  EXPECT_EQ(during["runs"].back()["outcome"], "running");
  EXPECT_TRUE(during["runs"].back()["ended_unix_ms"].is_null());
  const auto end = std::chrono::steady_clock::now() + seconds(10);
  while (std::abs(Status()["speed_mps"].get<double>()) < 0.05 &&
         std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(milliseconds(20));
  }
  ASSERT_GT(std::abs(Status()["speed_mps"].get<double>()), 0.05)
      << "the repeat never drove";

  KillAndRestart();  // SIGKILL: no shutdown path runs

  // Idle, nothing commanded, nothing running; the route and its run kept.
  const json s = Status();
  EXPECT_EQ(s["mode"], "idle");
  EXPECT_EQ(s["commanded"]["linear_mps"], 0.0);
  EXPECT_EQ(s["commanded"]["angular_radps"], 0.0);
  EXPECT_TRUE(s["operation_id"].is_null());
  const json route = GetJson("/api/v1/routes/" + std::to_string(route_id));
  EXPECT_EQ(route["name"], "killed");
  EXPECT_EQ(route["complete"], true);
  const json after = GetJson(runs_path);
  EXPECT_THAT(ValidateAgainstSchema(after, LoadSchema("route-runs.json")),
              IsEmpty());
  ASSERT_EQ(after["runs"].size(), during["runs"].size()) << after.dump();
  const json& run = after["runs"].back();
  EXPECT_EQ(run["id"], during["runs"].back()["id"]);
  EXPECT_EQ(run["outcome"], "aborted");
  EXPECT_TRUE(
      run["ended_unix_ms"].is_null());  // the server did not live to end it
  EXPECT_EQ(run["reverse"], true);
  // A fresh repeat works at once, and its run is a new row.
  const json again =
      Operation(Post("/api/v1/repeat",
                     {{"route_id", route_id}, {"direction", "forward"}}),
                202);
  EXPECT_EQ(again["state"], "running");
  ASSERT_TRUE(WaitMode("repeating"));
  EXPECT_EQ(Operation(PostEmpty("/api/v1/repeat/stop"), 200)["state"],
            "cancelled");
  EXPECT_EQ(GetJson(runs_path)["runs"].size(), after["runs"].size() + 1);
}

}  // namespace
}  // namespace ltnav::test
