// `ltnav bench server`: starts this binary's `ltnav serve` (simulator,
// scratch data dir, auth required with a random token) and loads it the way
// The target is stated with the robot repeating a route at 5 Hz:
// first it teaches a short straight route by teleop (at --sim-speed 4, to be
// quick), restarts the server on the same data at sim speed 1 (the loop at
// the camera rate) and starts a repeat, which a keeper thread restarts in
// the other direction each time one ends. Then an unloaded baseline (one
// stream client, no REST load) and the measured window: N WebSocket clients
// reading the stream at full rate (telemetry, truth, events) and a paced
// REST load (status, health, /metrics and an authenticated GET of the
// routes, in turn; a teleop POST would be a 409 while the repeater drives)
// over keep-alive connections. The robot's mode in each window comes from
// the telemetry modes. Measures REST latency p50/p99 and rate, messages per
// client, the loop's rate and its period jitter (from the telemetry stamps the
// loop writes each iteration), and the stream's drops (/metrics). The clients
// are plain POSIX sockets (Beast stays in server/http/) and run at nice 19:
// they model remote machines, so they must not take the robot's cores from
// the server they measure. The HTTP and WebSocket client and the child
// process are server/client/'s, which the API tests use too.

#include "server/cli/bench_server.h"

#include <signal.h>
#include <sys/resource.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "server/cli/flags.h"
#include "server/client/child_process.h"
#include "server/client/http_client.h"
#include "server/client/websocket_client.h"

namespace ltnav::server {
namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

constexpr char kHost[] = "127.0.0.1";
constexpr int kRestConnections = 4;
constexpr int kLoadNice = 19;
// How long a stopped server may take to exit cleanly.
constexpr std::chrono::seconds kStopTimeout{60};

struct Args {
  bool json = false;
  double duration_s = 15.0;
  int clients = 32;
  double rps = 200.0;
  double baseline_s = -1;  // < 0: duration_s / 2, clamped to [2, 10]
};

constexpr double kTeachSpeedMps = 0.3;
constexpr double kTeachDistanceM = 3.0;
constexpr double kTeachSimSpeed = 4.0;

std::optional<std::string> HttpGet(int port, const std::string& target) {
  const std::optional<client::HttpResponse> r =
      client::HttpRequest(kHost, port, "GET", target);
  if (!r || r->status != 200) return std::nullopt;
  return r->body;
}

double Sample(const std::string& metrics, const std::string& series) {
  const size_t at = ("\n" + metrics).find("\n" + series + " ");
  if (at == std::string::npos) return std::nan("");
  return std::strtod(metrics.c_str() + at + series.size() + 1, nullptr);
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const size_t i =
      std::min(v.size() - 1, static_cast<size_t>(std::ceil(p * v.size())) - 1);
  return v[i];
}

// A JSON number with `digits` decimals, or null when not finite.
std::string JsonNumber(double v, int digits) {
  if (!std::isfinite(v)) return "null";
  char buf[64];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}

// What the kernel reports of a process: resident memory and open file
// descriptors (-1 when it cannot be read).
struct ProcessUsage {
  int64_t rss_kb = -1;
  int fds = -1;
};

ProcessUsage ReadProcessUsage(pid_t pid) {
  ProcessUsage usage;
  const std::string proc = "/proc/" + std::to_string(pid);
  std::ifstream status(proc + "/status");
  for (std::string line; std::getline(status, line);) {
    if (line.rfind("VmRSS:", 0) == 0)
      usage.rss_kb = std::atoll(line.c_str() + 6);
  }
  std::error_code ec;
  int fds = 0;
  for (fs::directory_iterator it(proc + "/fd", ec), stop; !ec && it != stop;
       it.increment(ec)) {
    ++fds;
  }
  if (!ec) usage.fds = fds;
  return usage;
}

// The child `ltnav serve` and its port.
struct Server {
  std::unique_ptr<client::ChildProcess> process;
  int port = -1;
  pid_t pid() const { return process->pid(); }
};

std::optional<Server> StartServer(const std::string& data_dir,
                                  const std::string& token, int max_clients,
                                  double sim_speed,
                                  const std::string& log_name) {
  const std::string log = data_dir + "/" + log_name;
  const std::string clients = std::to_string(max_clients);
  char speed[32];
  std::snprintf(speed, sizeof(speed), "%g", sim_speed);
  auto process = std::make_unique<client::ChildProcess>(
      "/proc/self/exe",
      std::vector<std::string>{"serve", "--port", "0", "--data",
                               data_dir + "/data", "--log-level", "warn",
                               "--auth-required=true", "--auth-token", token,
                               "--max-ws-clients", clients, "--max-connections",
                               clients, "--sim-speed", speed},
      log);
  const std::optional<std::string> line =
      process->ReadLine(std::chrono::seconds(20));
  const int port = line ? client::PortFromListeningLine(*line) : -1;
  if (port <= 0) {
    // The destructor kills and reaps it.
    std::cerr << "ltnav bench server: the server did not start; see " << log
              << "\n";
    return std::nullopt;
  }
  return Server{std::move(process), port};
}

std::string RandomToken() {
  std::random_device random;
  char buf[33];
  std::snprintf(buf, sizeof(buf), "%08x%08x%08x%08x", random(), random(),
                random(), random());
  return buf;
}

// SIGTERM and wait: true when it exited 0 within kStopTimeout.
bool StopServer(const Server& server) {
  server.process->Signal(SIGTERM);
  const std::optional<int> wstatus = server.process->Wait(kStopTimeout);
  return wstatus && WIFEXITED(*wstatus) && WEXITSTATUS(*wstatus) == 0;
}

struct HttpResult {
  int status = 0;
  nlohmann::json body;
};

// One request on a connection of its own, authenticated; the JSON body (or
// null when it is not JSON).
HttpResult HttpCall(int port, const std::string& token,
                    const std::string& method, const std::string& target,
                    const std::string& body = "") {
  HttpResult result;
  const std::optional<client::HttpResponse> r =
      client::HttpRequest(kHost, port, method, target, body,
                          method == "POST" ? "application/json" : "",
                          {"Authorization: Bearer " + token});
  if (!r) return result;
  result.status = r->status;
  result.body = nlohmann::json::parse(r->body, nullptr, false);
  return result;
}

std::string StatusMode(int port, const std::string& token) {
  const HttpResult r = HttpCall(port, token, "GET", "/api/v1/status");
  if (r.status != 200 || !r.body.is_object() || !r.body.contains("mode"))
    return "";
  return r.body["mode"].is_string() ? r.body["mode"].get<std::string>() : "";
}

bool WaitMode(int port, const std::string& token, const std::string& mode,
              std::chrono::seconds timeout) {
  const auto end = Clock::now() + timeout;
  while (Clock::now() < end) {
    if (StatusMode(port, token) == mode) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  return false;
}

// Teaches a straight route of kTeachDistanceM by teleop (renewed every
// 100 ms, as an operator's joystick would); the route id, or 0.
int64_t TeachRoute(int port, const std::string& token) {
  if (HttpCall(port, token, "POST", "/api/v1/teach",
               R"({"name":"bench-server"})")
              .status != 202 ||
      !WaitMode(port, token, "teaching", std::chrono::seconds(10))) {
    return 0;
  }
  auto truth = [&]() -> std::optional<std::pair<double, double>> {
    const HttpResult r = HttpCall(port, token, "GET", "/api/v1/status");
    if (r.status != 200 || !r.body.contains("truth") ||
        !r.body["truth"].is_object()) {
      return std::nullopt;
    }
    return std::make_pair(r.body["truth"].value("x_m", 0.0),
                          r.body["truth"].value("y_m", 0.0));
  };
  const auto start = truth();
  if (!start) return 0;
  const std::string drive = R"({"linear_mps":)" +
                            std::to_string(kTeachSpeedMps) +
                            R"(,"angular_radps":0.0})";
  const auto end = Clock::now() + std::chrono::seconds(60);
  while (Clock::now() < end) {
    const auto at = truth();
    if (!at) return 0;
    if (std::hypot(at->first - start->first, at->second - start->second) >=
        kTeachDistanceM)
      break;
    if (HttpCall(port, token, "POST", "/api/v1/teleop", drive).status != 200)
      return 0;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  // Stand still before the route ends.
  while (Clock::now() < end) {
    const HttpResult r = HttpCall(port, token, "GET", "/api/v1/status");
    if (r.status == 200 && std::abs(r.body.value("speed_mps", 1.0)) < 1e-3)
      break;
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  const HttpResult stopped =
      HttpCall(port, token, "POST", "/api/v1/teach/stop");
  if (stopped.status != 200 || !stopped.body.is_object() ||
      !stopped.body.contains("result")) {
    return 0;
  }
  return stopped.body["result"].value("route_id", int64_t{0});
}

// Keeps a repeat of `route_id` driving until `stop`: forward first (the
// simulator starts where the route starts), then, each time the loop is
// back to idle, the other direction. Polls the status at 4 Hz.
struct Keeper {
  std::atomic<int> repeats{0};
  std::atomic<int> refused{0};
};

void KeepRepeating(int port, const std::string& token, int64_t route_id,
                   const std::atomic<bool>& stop, Keeper& keeper) {
  bool forward = true;
  while (!stop.load()) {
    const std::string mode = StatusMode(port, token);
    if (mode == "idle") {
      const std::string body = R"({"route_id":)" + std::to_string(route_id) +
                               R"(,"direction":")" +
                               (forward ? "forward" : "reverse") + "\"}";
      if (HttpCall(port, token, "POST", "/api/v1/repeat", body).status == 202) {
        ++keeper.repeats;
        forward = !forward;
        // The loop takes it at its next frame; wait for that, not a re-post.
        WaitMode(port, token, "repeating", std::chrono::seconds(2));
        continue;
      }
      ++keeper.refused;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
  }
}

// One stream client: reads frames until `stop`, counting messages; the
// first records the telemetry stamps (t_s) for the loop's jitter and the
// telemetry modes (how much of the window the robot was repeating).
struct WsResult {
  bool connected = false;
  bool cut_off = false;  // the connection ended before the bench stopped it
  uint64_t messages = 0;
  std::vector<double> telemetry_t_s;
  std::map<std::string, uint64_t> telemetry_modes;
};

// The loop's period jitter from telemetry stamps: each iteration's period
// against the median period.
struct Jitter {
  double median_ms = std::nan("");
  double p99_ms = std::nan("");
  size_t periods = 0;
  double repeating_fraction = 0;
  std::string mode = "none";  // the most frequent telemetry mode
};

Jitter LoopJitter(const WsResult& w) {
  Jitter out;
  std::vector<double> periods_ms;
  const std::vector<double>& t_s = w.telemetry_t_s;
  for (size_t i = 1; i < t_s.size(); ++i)
    periods_ms.push_back((t_s[i] - t_s[i - 1]) * 1e3);
  out.median_ms = Percentile(periods_ms, 0.5);
  std::vector<double> jitter_ms;
  for (double p : periods_ms) jitter_ms.push_back(std::abs(p - out.median_ms));
  out.p99_ms = Percentile(jitter_ms, 0.99);
  out.periods = periods_ms.size();
  uint64_t most = 0;
  for (const auto& [mode, n] : w.telemetry_modes) {
    if (n > most) {
      most = n;
      out.mode = mode;
    }
  }
  if (!t_s.empty()) {
    const auto it = w.telemetry_modes.find("repeating");
    out.repeating_fraction =
        it == w.telemetry_modes.end()
            ? 0.0
            : static_cast<double>(it->second) / static_cast<double>(t_s.size());
  }
  return out;
}

void RunWsClient(int port, const std::string& token, bool record,
                 const std::atomic<bool>& stop, WsResult& result) {
  client::WebSocketClient ws;
  if (ws.Connect(kHost, port, "/api/v1/stream", "",
                 {"Authorization: Bearer " + token}) != 101) {
    return;
  }
  result.connected = true;
  // Subscribe to everything, at full rate.
  ws.SendText(
      R"({"op":"subscribe","topics":["telemetry","truth","events"],"decimate":1})");
  while (!stop.load()) {
    const std::optional<client::WebSocketClient::Frame> frame =
        ws.ReadFrame(std::chrono::milliseconds(250));
    if (!frame) {
      if (!ws.closed()) continue;  // nothing within 250 ms: look at `stop`
      result.cut_off = true;
      break;
    }
    if (frame->opcode == 0x8) {
      result.cut_off = true;
      break;
    }
    if (frame->opcode != 0x1) continue;
    ++result.messages;
    const std::string& payload = frame->payload;
    if (record && payload.find("\"type\":\"telemetry\"") != std::string::npos) {
      const nlohmann::json j = nlohmann::json::parse(payload, nullptr, false);
      if (j.is_object() && j.contains("t_s") && j["t_s"].is_number()) {
        result.telemetry_t_s.push_back(j["t_s"].get<double>());
        ++result.telemetry_modes[j.value("mode", "")];
      }
    }
  }
}

// One keep-alive REST connection sending at `interval`, offset by `phase`.
struct RestResult {
  std::vector<double> latency_ms;
  uint64_t failures = 0;
};

void RunRestClient(int port, const std::string& token,
                   std::chrono::nanoseconds interval,
                   std::chrono::nanoseconds phase, Clock::time_point end,
                   int index, RestResult& result) {
  const std::string requests[4] = {
      client::FormatHttpRequest("GET", "/api/v1/status", kHost, {}),
      client::FormatHttpRequest("GET", "/api/v1/health", kHost, {}),
      client::FormatHttpRequest("GET", "/metrics", kHost, {}),
      client::FormatHttpRequest("GET", "/api/v1/routes", kHost,
                                {"Authorization: Bearer " + token})};
  int fd = -1;
  std::unique_ptr<client::SocketReader> reader;
  Clock::time_point next = Clock::now() + phase;
  for (int i = index; next < end; ++i, next += interval) {
    std::this_thread::sleep_until(next);
    if (fd < 0) {
      fd = client::ConnectTcp(kHost, port);
      reader = std::make_unique<client::SocketReader>(fd);
    }
    const Clock::time_point sent = Clock::now();
    std::optional<client::HttpResponse> response;
    if (fd >= 0 && client::SendAll(fd, requests[i % 4])) {
      response =
          client::ReadHttpResponse(*reader, sent + std::chrono::seconds(5));
    }
    const double ms =
        std::chrono::duration<double, std::milli>(Clock::now() - sent).count();
    if (!response || response->status < 200 || response->status >= 300) {
      ++result.failures;
      if (fd >= 0) close(fd);
      fd = -1;
      continue;
    }
    result.latency_ms.push_back(ms);
  }
  if (fd >= 0) close(fd);
}

std::string Usage() {
  return "usage: ltnav bench server [--json] [--duration-s S] [--clients N] "
         "[--rps R]\n"
         "                          [--baseline-s B]\n"
         "Starts `ltnav serve` (simulator, scratch data, auth required), "
         "teaches a\n"
         "3 m route by teleop, restarts it at sim speed 1 and keeps a repeat "
         "of\n"
         "that route driving (forward, reverse, ...). Measures B seconds "
         "unloaded\n"
         "(one stream client; default S/2 in [2, 10], 0 skips), then runs N\n"
         "WebSocket stream clients at full rate (default 32) and a REST load "
         "of\n"
         "R requests/s (default 200: status, health, /metrics, routes) for S\n"
         "seconds (default 15). Prints REST p50/p99 and rate, messages per\n"
         "client, the loop's rate and period jitter p99 (loaded and "
         "baseline),\n"
         "the fraction of the window the robot was repeating and the stream's\n"
         "drops; --json prints one JSON object on stdout instead "
         "(rest_p99_ms,\n"
         "rest_rps, ws_clients, loop_rate_hz, loop_jitter_p99_ms, ws_drops,\n"
         "repeating_fraction, baseline_jitter_p99_ms, ...), the text on "
         "stderr.\n";
}

}  // namespace

int BenchServer(const std::vector<std::string>& argv) {
  Args args;
  Flags flags("ltnav bench server", Usage());
  flags.Switch("--json", args.json);
  flags.Number("--duration-s", args.duration_s, 0.0, 86400.0, /*above=*/true);
  flags.Integer("--clients", args.clients, 1, 1000);
  flags.Number("--rps", args.rps, 0.0, 100000.0, /*above=*/true);
  flags.Number("--baseline-s", args.baseline_s, 0.0, 600.0);
  if (const std::optional<int> code = flags.Parse(argv)) return *code;
  char pattern[] = "/tmp/ltnav-bench-server-XXXXXX";
  if (mkdtemp(pattern) == nullptr) {
    std::cerr << "ltnav bench server: cannot create a scratch folder\n";
    return 1;
  }
  const std::string dir = pattern;
  const std::string token = RandomToken();
  // The Server's destructor kills and reaps the process.
  auto fail = [&](const char* what) {
    std::cerr << "ltnav bench server: " << what << "; see the logs in " << dir
              << "\n";
    return 1;
  };
  // Teach at kTeachSimSpeed (the loop runs that much faster too), then the
  // measured server on the same data at sim speed 1: the loop at 5 Hz.
  const std::optional<Server> teacher =
      StartServer(dir, token, args.clients + 16, kTeachSimSpeed, "teach.log");
  if (!teacher) return 1;
  const int64_t route_id = TeachRoute(teacher->port, token);
  if (route_id <= 0) return fail("teaching the route failed");
  if (!StopServer(*teacher)) {
    std::cerr
        << "ltnav bench server: the teaching server did not exit cleanly\n";
    return 1;
  }
  const std::optional<Server> server =
      StartServer(dir, token, args.clients + 16, 1.0, "serve.log");
  if (!server) return 1;
  // The load stands in for operators' machines on the WiFi: on the robot's
  // own cores it yields to the server (Linux: the nice value is per thread
  // and inherited by the threads created below).
  setpriority(PRIO_PROCESS, 0, kLoadNice);

  std::atomic<bool> stop_keeper{false};
  Keeper keeper;
  std::thread keeper_thread(KeepRepeating, server->port, token, route_id,
                            std::cref(stop_keeper), std::ref(keeper));
  auto stop_all = [&] {
    stop_keeper = true;
    keeper_thread.join();
  };
  if (!WaitMode(server->port, token, "repeating", std::chrono::seconds(10))) {
    stop_all();
    return fail("the repeat did not start");
  }

  // Unloaded baseline: the repeat drives, one stream client, no REST load.
  const double baseline_s = args.baseline_s >= 0
                                ? args.baseline_s
                                : std::clamp(args.duration_s / 2, 2.0, 10.0);
  WsResult baseline;
  if (baseline_s > 0) {
    std::atomic<bool> stop_baseline{false};
    std::thread t(RunWsClient, server->port, token, true,
                  std::cref(stop_baseline), std::ref(baseline));
    std::this_thread::sleep_for(std::chrono::duration<double>(baseline_s));
    stop_baseline = true;
    t.join();
  }
  const Jitter base = LoopJitter(baseline);
  const int repeats_before = keeper.repeats.load();

  std::atomic<bool> stop{false};
  std::vector<WsResult> ws(static_cast<size_t>(args.clients));
  std::vector<std::thread> ws_threads;
  for (int c = 0; c < args.clients; ++c) {
    ws_threads.emplace_back(RunWsClient, server->port, token, c == 0,
                            std::cref(stop),
                            std::ref(ws[static_cast<size_t>(c)]));
  }
  const std::string before = HttpGet(server->port, "/metrics").value_or("");
  const auto start = Clock::now();
  const auto end = start + std::chrono::duration_cast<Clock::duration>(
                               std::chrono::duration<double>(args.duration_s));
  const auto interval = std::chrono::duration_cast<std::chrono::nanoseconds>(
      std::chrono::duration<double>(kRestConnections / args.rps));
  // Growth of the served process: its resident memory and open descriptors
  // one fifth into the window (minute 2 of a 10-minute soak), when caches and
  // pools have filled, against the last moment of the window, both while
  // every client is still connected (so the same sockets are open).
  ProcessUsage early, late;
  std::thread sampler([&] {
    std::this_thread::sleep_until(start + (end - start) / 5);
    early = ReadProcessUsage(server->pid());
    std::this_thread::sleep_until(
        end -
        std::min<Clock::duration>((end - start) / 20, std::chrono::seconds(1)));
    late = ReadProcessUsage(server->pid());
  });
  std::vector<RestResult> rest(kRestConnections);
  std::vector<std::thread> rest_threads;
  for (int k = 0; k < kRestConnections; ++k) {
    rest_threads.emplace_back(RunRestClient, server->port, token, interval,
                              interval * k / kRestConnections, end, k,
                              std::ref(rest[static_cast<size_t>(k)]));
  }
  for (std::thread& t : rest_threads) t.join();
  sampler.join();
  const double elapsed_s =
      std::chrono::duration<double>(Clock::now() - start).count();
  const std::string after = HttpGet(server->port, "/metrics").value_or("");
  stop = true;
  for (std::thread& t : ws_threads) t.join();
  const int repeats_started = keeper.repeats.load();
  stop_all();
  const bool exited = StopServer(*server);
  std::error_code ec;
  fs::remove_all(dir, ec);

  std::vector<double> latency;
  uint64_t failures = 0;
  for (const RestResult& r : rest) {
    latency.insert(latency.end(), r.latency_ms.begin(), r.latency_ms.end());
    failures += r.failures;
  }
  int connected = 0;
  int cut_off = 0;
  uint64_t min_messages = UINT64_MAX, max_messages = 0;
  for (const WsResult& w : ws) {
    if (!w.connected) continue;
    ++connected;
    if (w.cut_off) ++cut_off;
    min_messages = std::min(min_messages, w.messages);
    max_messages = std::max(max_messages, w.messages);
  }
  if (connected == 0) min_messages = 0;
  const Jitter loaded = ws.empty() ? Jitter{} : LoopJitter(ws[0]);
  const double rest_p50 = Percentile(latency, 0.5);
  const double rest_p99 = Percentile(latency, 0.99);
  const double rest_rps = static_cast<double>(latency.size()) / elapsed_s;
  const double loop_rate_hz = Sample(after, "ltnav_loop_rate_hz");
  const double drops =
      Sample(after, R"(ltnav_ws_dropped_messages_total{endpoint="stream"})") -
      Sample(before, R"(ltnav_ws_dropped_messages_total{endpoint="stream"})");
  const double overruns = Sample(after, "ltnav_loop_overruns_total") -
                          Sample(before, "ltnav_loop_overruns_total");
  // Repeats the keeper started during the window (the one driving at its
  // start not counted).
  const int window_repeats = repeats_started - repeats_before;

  // With --json, stdout holds the JSON object only.
  std::FILE* out = args.json ? stderr : stdout;
  std::fprintf(out,
               "server       simulator (indoor-lab), loop at the camera rate, "
               "auth required\n");
  std::fprintf(out,
               "robot        mostly %s; repeat of a %.1f m taught route (route "
               "%lld), %d repeat(s) started in "
               "the window, repeating %.1f%% of the window's telemetry\n",
               loaded.mode.c_str(), kTeachDistanceM,
               static_cast<long long>(route_id), window_repeats,
               100.0 * loaded.repeating_fraction);
  std::fprintf(out, "duration     %.1f s (after a %.1f s unloaded baseline)\n",
               elapsed_s, baseline_s);
  std::fprintf(out,
               "rest         %zu ok, %llu failed, %.1f req/s, p50 %.3f ms, p99 "
               "%.3f ms, max %.3f ms\n",
               latency.size(), static_cast<unsigned long long>(failures),
               rest_rps, rest_p50, rest_p99, Percentile(latency, 1.0));
  std::fprintf(out,
               "websocket    %d/%d clients, %d cut off before the end, "
               "messages per client min %llu "
               "max %llu, drops %.0f\n",
               connected, args.clients, cut_off,
               static_cast<unsigned long long>(min_messages),
               static_cast<unsigned long long>(max_messages), drops);
  std::fprintf(out,
               "loop         %.3f Hz, period median %.3f ms, jitter p99 %.3f "
               "ms (%zu periods), "
               "overruns %.0f\n",
               loop_rate_hz, loaded.median_ms, loaded.p99_ms, loaded.periods,
               overruns);
  const double rss_growth_pct =
      early.rss_kb > 0 && late.rss_kb > 0
          ? 100.0 * static_cast<double>(late.rss_kb - early.rss_kb) /
                static_cast<double>(early.rss_kb)
          : std::nan("");
  const double fd_growth = early.fds >= 0 && late.fds >= 0
                               ? static_cast<double>(late.fds - early.fds)
                               : std::nan("");
  std::fprintf(out,
               "process      rss %lld kB at %.0f s, %lld kB at the end "
               "(%+.2f%%); open fds %d then "
               "%d (%+.0f)\n",
               static_cast<long long>(early.rss_kb), args.duration_s / 5,
               static_cast<long long>(late.rss_kb), rss_growth_pct, early.fds,
               late.fds, fd_growth);
  std::fprintf(out,
               "baseline     unloaded (1 client, no REST), period median %.3f "
               "ms, jitter p99 "
               "%.3f ms (%zu periods), repeating %.1f%%\n",
               base.median_ms, base.p99_ms, base.periods,
               100.0 * base.repeating_fraction);
  if (args.json) {
    std::printf(
        "{\"rest_p99_ms\": %s, \"rest_rps\": %.1f, \"ws_clients\": %d, "
        "\"loop_rate_hz\": %s, "
        "\"loop_jitter_p99_ms\": %s, \"ws_drops\": %s, \"rest_p50_ms\": %s, "
        "\"rest_failures\": %llu, \"ws_min_messages\": %llu, "
        "\"ws_max_messages\": %llu, "
        "\"loop_overruns\": %s, \"duration_s\": %.1f, \"robot_mode\": \"%s\", "
        "\"repeating_fraction\": %.3f, \"repeats_started\": %d, "
        "\"loop_period_median_ms\": %s, "
        "\"baseline_s\": %.1f, \"baseline_jitter_p99_ms\": %s, "
        "\"baseline_period_median_ms\": %s, \"baseline_repeating_fraction\": "
        "%.3f, "
        "\"rss_growth_pct\": %s, \"fd_growth\": %s, \"ws_cut_off\": %d}\n",
        JsonNumber(rest_p99, 3).c_str(), rest_rps, connected,
        JsonNumber(loop_rate_hz, 3).c_str(),
        JsonNumber(loaded.p99_ms, 3).c_str(), JsonNumber(drops, 0).c_str(),
        JsonNumber(rest_p50, 3).c_str(),
        static_cast<unsigned long long>(failures),
        static_cast<unsigned long long>(min_messages),
        static_cast<unsigned long long>(max_messages),
        JsonNumber(overruns, 0).c_str(), elapsed_s, loaded.mode.c_str(),
        loaded.repeating_fraction, window_repeats,
        JsonNumber(loaded.median_ms, 3).c_str(), baseline_s,
        JsonNumber(base.p99_ms, 3).c_str(),
        JsonNumber(base.median_ms, 3).c_str(), base.repeating_fraction,
        JsonNumber(rss_growth_pct, 2).c_str(), JsonNumber(fd_growth, 0).c_str(),
        cut_off);
  }
  if (!exited)
    std::cerr << "ltnav bench server: the server did not exit cleanly\n";
  return connected == args.clients && cut_off == 0 && failures == 0 && exited
             ? 0
             : 1;
}

}  // namespace ltnav::server
