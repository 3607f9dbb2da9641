// `ltnav bench server`: starts this binary's `ltnav serve` (simulator,
// scratch data dir, auth required with a random token) and loads it the way
// issue #9 states the target: N WebSocket clients reading the stream at full
// rate (telemetry, truth, events) and a paced REST load (status, health,
// /metrics and an authenticated teleop POST, in turn) over keep-alive
// connections. Measures REST latency p50/p99 and rate, messages per client,
// the loop's rate and its period jitter (from the telemetry stamps the loop
// writes each iteration), and the stream's drops (/metrics). The clients
// are plain POSIX sockets (Beast stays in server/http/) and run at nice 19:
// they model remote machines, so they must not take the robot's cores from
// the server they measure.

#include "server/cli/bench_server.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <mutex>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

namespace ltnav::server {
namespace {

using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

constexpr char kHost[] = "127.0.0.1";
constexpr int kRestConnections = 4;
constexpr int kLoadNice = 19;

struct Args {
  bool json = false;
  double duration_s = 15.0;
  int clients = 32;
  double rps = 200.0;
};

int MillisLeft(Clock::time_point deadline) {
  return static_cast<int>(std::max<int64_t>(
      0, std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count()));
}

int Connect(int port) {
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return -1;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  inet_pton(AF_INET, kHost, &addr.sin_addr);
  if (connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    close(fd);
    return -1;
  }
  const int one = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
  return fd;
}

bool SendAll(int fd, const std::string& data) {
  size_t sent = 0;
  while (sent < data.size()) {
    const ssize_t n = send(fd, data.data() + sent, data.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) return false;
    sent += static_cast<size_t>(n);
  }
  return true;
}

// Buffered reads from a socket with a deadline.
class Reader {
 public:
  explicit Reader(int fd) : fd_(fd) {}
  // Appends until the buffer holds `n` bytes; false at the deadline or EOF.
  bool Fill(size_t n, Clock::time_point deadline) {
    while (buffer_.size() < n) {
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, MillisLeft(deadline)) <= 0) return false;
      char chunk[16384];
      const ssize_t got = recv(fd_, chunk, sizeof(chunk), 0);
      if (got <= 0) return false;
      buffer_.append(chunk, static_cast<size_t>(got));
    }
    return true;
  }
  std::optional<std::string> Take(size_t n, Clock::time_point deadline) {
    if (!Fill(n, deadline)) return std::nullopt;
    std::string out = buffer_.substr(0, n);
    buffer_.erase(0, n);
    return out;
  }
  // The HTTP head up to and without the blank line.
  std::optional<std::string> Head(Clock::time_point deadline) {
    size_t end;
    while ((end = buffer_.find("\r\n\r\n")) == std::string::npos) {
      if (!Fill(buffer_.size() + 1, deadline)) return std::nullopt;
    }
    std::string head = buffer_.substr(0, end);
    buffer_.erase(0, end + 4);
    return head;
  }

 private:
  int fd_;
  std::string buffer_;
};

// One HTTP/1.1 response on a keep-alive connection: the status, or 0.
int ReadResponse(Reader& reader, Clock::time_point deadline, std::string* body = nullptr) {
  const std::optional<std::string> head = reader.Head(deadline);
  if (!head || head->rfind("HTTP/1.1 ", 0) != 0) return 0;
  size_t length = 0;
  std::string lower = *head;
  for (char& c : lower) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  const size_t cl = lower.find("content-length:");
  if (cl != std::string::npos) length = std::strtoul(lower.c_str() + cl + 15, nullptr, 10);
  const std::optional<std::string> content = reader.Take(length, deadline);
  if (!content) return 0;
  if (body) *body = *content;
  return std::atoi(head->c_str() + 9);
}

std::optional<std::string> HttpGet(int port, const std::string& target) {
  const int fd = Connect(port);
  if (fd < 0) return std::nullopt;
  Reader reader(fd);
  std::string body;
  const bool ok = SendAll(fd, "GET " + target + " HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n") &&
                  ReadResponse(reader, Clock::now() + std::chrono::seconds(5), &body) == 200;
  close(fd);
  if (!ok) return std::nullopt;
  return body;
}

double Sample(const std::string& metrics, const std::string& series) {
  const size_t at = ("\n" + metrics).find("\n" + series + " ");
  if (at == std::string::npos) return std::nan("");
  return std::strtod(metrics.c_str() + at + series.size() + 1, nullptr);
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const size_t i = std::min(v.size() - 1, static_cast<size_t>(std::ceil(p * v.size())) - 1);
  return v[i];
}

// The child `ltnav serve` and its port.
struct Server {
  pid_t pid = -1;
  int port = -1;
};

std::optional<Server> StartServer(const std::string& data_dir, const std::string& token,
                                  int max_clients) {
  int out[2];
  if (pipe2(out, O_CLOEXEC) != 0) return std::nullopt;
  const std::string log = data_dir + "/serve.log";
  const std::string clients = std::to_string(max_clients);
  const pid_t pid = fork();
  if (pid < 0) return std::nullopt;
  if (pid == 0) {
    dup2(out[1], STDOUT_FILENO);
    const int err = open(log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    if (err >= 0) dup2(err, STDERR_FILENO);
    const std::string data = data_dir + "/data";
    execl("/proc/self/exe", "ltnav", "serve", "--port", "0", "--data", data.c_str(),
          "--log-level", "warn", "--auth-required=true", "--auth-token", token.c_str(),
          "--max-ws-clients", clients.c_str(), "--max-connections", clients.c_str(),
          static_cast<char*>(nullptr));
    _exit(127);
  }
  close(out[1]);
  std::string line;
  const auto deadline = Clock::now() + std::chrono::seconds(20);
  while (line.find('\n') == std::string::npos) {
    pollfd p{out[0], POLLIN, 0};
    if (poll(&p, 1, MillisLeft(deadline)) <= 0) break;
    char chunk[256];
    const ssize_t n = read(out[0], chunk, sizeof(chunk));
    if (n <= 0) break;
    line.append(chunk, static_cast<size_t>(n));
  }
  close(out[0]);
  const size_t colon = line.rfind(':');
  if (line.rfind("listening on http://", 0) != 0 || colon == std::string::npos) {
    kill(pid, SIGKILL);
    waitpid(pid, nullptr, 0);
    std::cerr << "ltnav bench server: the server did not start; see " << log << "\n";
    return std::nullopt;
  }
  return Server{pid, std::atoi(line.c_str() + colon + 1)};
}

std::string RandomToken() {
  std::random_device random;
  char buf[33];
  std::snprintf(buf, sizeof(buf), "%08x%08x%08x%08x", random(), random(), random(), random());
  return buf;
}

// One stream client: reads frames until `stop`, counting messages; the
// first records the telemetry stamps (t_s) for the loop's jitter.
struct WsResult {
  bool connected = false;
  uint64_t messages = 0;
  std::vector<double> telemetry_t_s;
};

void RunWsClient(int port, const std::string& token, bool record, const std::atomic<bool>& stop,
                 WsResult& result) {
  const int fd = Connect(port);
  if (fd < 0) return;
  Reader reader(fd);
  const std::string handshake =
      "GET /api/v1/stream HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\n"
      "Connection: Upgrade\r\nSec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\n"
      "Sec-WebSocket-Version: 13\r\nAuthorization: Bearer " + token + "\r\n\r\n";
  std::optional<std::string> head;
  if (SendAll(fd, handshake)) head = reader.Head(Clock::now() + std::chrono::seconds(5));
  if (!head || head->rfind("HTTP/1.1 101", 0) != 0) {
    close(fd);
    return;
  }
  result.connected = true;
  // Subscribe to everything, at full rate (a masked text frame).
  const std::string sub = R"({"op":"subscribe","topics":["telemetry","truth","events"],"decimate":1})";
  std::string frame = {static_cast<char>(0x81), static_cast<char>(0x80 | sub.size())};
  const char mask[4] = {0x11, 0x22, 0x33, 0x44};
  frame.append(mask, 4);
  for (size_t i = 0; i < sub.size(); ++i) frame.push_back(sub[i] ^ mask[i % 4]);
  SendAll(fd, frame);
  while (!stop.load()) {
    const auto deadline = Clock::now() + std::chrono::milliseconds(250);
    const std::optional<std::string> h = reader.Take(2, deadline);
    if (!h) continue;
    uint64_t length = static_cast<uint8_t>((*h)[1]) & 0x7F;
    const auto payload_deadline = Clock::now() + std::chrono::seconds(5);
    if (length == 126 || length == 127) {
      const std::optional<std::string> ext = reader.Take(length == 126 ? 2 : 8, payload_deadline);
      if (!ext) break;
      length = 0;
      for (char c : *ext) length = (length << 8) | static_cast<uint8_t>(c);
    }
    const std::optional<std::string> payload = reader.Take(length, payload_deadline);
    if (!payload) break;
    const int opcode = (*h)[0] & 0x0F;
    if (opcode == 0x8) break;
    if (opcode != 0x1) continue;
    ++result.messages;
    if (record && payload->find("\"type\":\"telemetry\"") != std::string::npos) {
      const nlohmann::json j = nlohmann::json::parse(*payload, nullptr, false);
      if (j.is_object() && j.contains("t_s") && j["t_s"].is_number()) {
        result.telemetry_t_s.push_back(j["t_s"].get<double>());
      }
    }
  }
  close(fd);
}

// One keep-alive REST connection sending at `interval`, offset by `phase`.
struct RestResult {
  std::vector<double> latency_ms;
  uint64_t failures = 0;
};

void RunRestClient(int port, const std::string& token, std::chrono::nanoseconds interval,
                   std::chrono::nanoseconds phase, Clock::time_point end, int index,
                   RestResult& result) {
  int fd = Connect(port);
  auto reader = std::make_unique<Reader>(fd);
  const std::string teleop = R"({"linear_mps":0.0,"angular_radps":0.0})";
  const std::string requests[4] = {
      "GET /api/v1/status HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n",
      "GET /api/v1/health HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n",
      "GET /metrics HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n",
      "POST /api/v1/teleop HTTP/1.1\r\nHost: 127.0.0.1\r\nAuthorization: Bearer " + token +
          "\r\nContent-Type: application/json\r\nContent-Length: " +
          std::to_string(teleop.size()) + "\r\n\r\n" + teleop};
  Clock::time_point next = Clock::now() + phase;
  for (int i = index; next < end; ++i, next += interval) {
    std::this_thread::sleep_until(next);
    if (fd < 0) {
      fd = Connect(port);
      reader = std::make_unique<Reader>(fd);
    }
    const Clock::time_point sent = Clock::now();
    const int status = SendAll(fd, requests[i % 4])
                           ? ReadResponse(*reader, sent + std::chrono::seconds(5))
                           : 0;
    const double ms = std::chrono::duration<double, std::milli>(Clock::now() - sent).count();
    if (status < 200 || status >= 300) {
      ++result.failures;
      close(fd);
      fd = -1;
      continue;
    }
    result.latency_ms.push_back(ms);
  }
  if (fd >= 0) close(fd);
}

int Usage(std::ostream& out, int code) {
  out << "usage: ltnav bench server [--json] [--duration-s S] [--clients N] [--rps R]\n"
         "Starts `ltnav serve` (simulator, scratch data, auth required) and runs\n"
         "N WebSocket stream clients at full rate (default 32) and a REST load\n"
         "of R requests/s (default 200: status, health, /metrics, teleop POST)\n"
         "for S seconds (default 15). Prints REST p50/p99 and rate, messages per\n"
         "client, the loop's rate and period jitter p99 and the stream's drops;\n"
         "--json ends with one JSON line (rest_p99_ms, rest_rps, ws_clients,\n"
         "loop_rate_hz, loop_jitter_p99_ms, ws_drops, ...).\n";
  return code;
}

}  // namespace

int BenchServer(const std::vector<std::string>& argv) {
  Args args;
  for (size_t i = 0; i < argv.size(); ++i) {
    const std::string& a = argv[i];
    auto value = [&](double& out) {
      if (i + 1 >= argv.size()) return false;
      char* end = nullptr;
      out = std::strtod(argv[++i].c_str(), &end);
      return end != nullptr && *end == '\0' && out > 0 && std::isfinite(out);
    };
    double v = 0;
    if (a == "--json") {
      args.json = true;
    } else if (a == "--help" || a == "-h") {
      return Usage(std::cout, 0);
    } else if (a == "--duration-s" && value(v)) {
      args.duration_s = v;
    } else if (a == "--clients" && value(v) && v <= 1000) {
      args.clients = static_cast<int>(v);
    } else if (a == "--rps" && value(v) && v <= 100000) {
      args.rps = v;
    } else {
      std::cerr << "ltnav bench server: bad argument '" << a << "'\n";
      return Usage(std::cerr, 2);
    }
  }
  char pattern[] = "/tmp/ltnav-bench-server-XXXXXX";
  if (mkdtemp(pattern) == nullptr) {
    std::cerr << "ltnav bench server: cannot create a scratch folder\n";
    return 1;
  }
  const std::string dir = pattern;
  const std::string token = RandomToken();
  const std::optional<Server> server = StartServer(dir, token, args.clients + 16);
  if (!server) return 1;
  // The load stands in for operators' machines on the WiFi: on the robot's
  // own cores it yields to the server (Linux: the nice value is per thread
  // and inherited by the threads created below).
  setpriority(PRIO_PROCESS, 0, kLoadNice);

  std::atomic<bool> stop{false};
  std::vector<WsResult> ws(static_cast<size_t>(args.clients));
  std::vector<std::thread> ws_threads;
  for (int c = 0; c < args.clients; ++c) {
    ws_threads.emplace_back(RunWsClient, server->port, token, c == 0, std::cref(stop),
                            std::ref(ws[static_cast<size_t>(c)]));
  }
  const std::string before = HttpGet(server->port, "/metrics").value_or("");
  const auto start = Clock::now();
  const auto end = start + std::chrono::duration_cast<Clock::duration>(
                               std::chrono::duration<double>(args.duration_s));
  const auto interval = std::chrono::duration_cast<std::chrono::nanoseconds>(
      std::chrono::duration<double>(kRestConnections / args.rps));
  std::vector<RestResult> rest(kRestConnections);
  std::vector<std::thread> rest_threads;
  for (int k = 0; k < kRestConnections; ++k) {
    rest_threads.emplace_back(RunRestClient, server->port, token, interval,
                              interval * k / kRestConnections, end, k,
                              std::ref(rest[static_cast<size_t>(k)]));
  }
  for (std::thread& t : rest_threads) t.join();
  const double elapsed_s = std::chrono::duration<double>(Clock::now() - start).count();
  const std::string after = HttpGet(server->port, "/metrics").value_or("");
  stop = true;
  for (std::thread& t : ws_threads) t.join();
  kill(server->pid, SIGTERM);
  int wstatus = 0;
  waitpid(server->pid, &wstatus, 0);
  std::error_code ec;
  fs::remove_all(dir, ec);

  std::vector<double> latency;
  uint64_t failures = 0;
  for (const RestResult& r : rest) {
    latency.insert(latency.end(), r.latency_ms.begin(), r.latency_ms.end());
    failures += r.failures;
  }
  int connected = 0;
  uint64_t min_messages = UINT64_MAX, max_messages = 0;
  for (const WsResult& w : ws) {
    if (!w.connected) continue;
    ++connected;
    min_messages = std::min(min_messages, w.messages);
    max_messages = std::max(max_messages, w.messages);
  }
  if (connected == 0) min_messages = 0;
  // The loop's period jitter: each iteration's period against the median.
  std::vector<double> periods_ms;
  const std::vector<double>& t_s = ws.empty() ? std::vector<double>() : ws[0].telemetry_t_s;
  for (size_t i = 1; i < t_s.size(); ++i) periods_ms.push_back((t_s[i] - t_s[i - 1]) * 1e3);
  const double median_ms = Percentile(periods_ms, 0.5);
  std::vector<double> jitter_ms;
  for (double p : periods_ms) jitter_ms.push_back(std::abs(p - median_ms));
  const double rest_p50 = Percentile(latency, 0.5);
  const double rest_p99 = Percentile(latency, 0.99);
  const double rest_rps = static_cast<double>(latency.size()) / elapsed_s;
  const double jitter_p99 = Percentile(jitter_ms, 0.99);
  const double loop_rate_hz = Sample(after, "ltnav_loop_rate_hz");
  const double drops = Sample(after, R"(ltnav_ws_dropped_messages_total{endpoint="stream"})") -
                       Sample(before, R"(ltnav_ws_dropped_messages_total{endpoint="stream"})");
  const double overruns = Sample(after, "ltnav_loop_overruns_total") -
                          Sample(before, "ltnav_loop_overruns_total");

  std::printf("server       simulator (indoor-lab), loop at the camera rate, auth required\n");
  std::printf("duration     %.1f s\n", elapsed_s);
  std::printf("rest         %zu ok, %llu failed, %.1f req/s, p50 %.3f ms, p99 %.3f ms, max %.3f ms\n",
              latency.size(), static_cast<unsigned long long>(failures), rest_rps, rest_p50,
              rest_p99, Percentile(latency, 1.0));
  std::printf("websocket    %d/%d clients, messages per client min %llu max %llu, drops %.0f\n",
              connected, args.clients, static_cast<unsigned long long>(min_messages),
              static_cast<unsigned long long>(max_messages), drops);
  std::printf("loop         %.3f Hz, period median %.3f ms, jitter p99 %.3f ms (%zu periods), "
              "overruns %.0f\n",
              loop_rate_hz, median_ms, jitter_p99, periods_ms.size(), overruns);
  if (args.json) {
    std::printf(
        "{\"rest_p99_ms\": %.3f, \"rest_rps\": %.1f, \"ws_clients\": %d, \"loop_rate_hz\": %.3f, "
        "\"loop_jitter_p99_ms\": %.3f, \"ws_drops\": %.0f, \"rest_p50_ms\": %.3f, "
        "\"rest_failures\": %llu, \"ws_min_messages\": %llu, \"ws_max_messages\": %llu, "
        "\"loop_overruns\": %.0f, \"duration_s\": %.1f}\n",
        rest_p99, rest_rps, connected, loop_rate_hz, jitter_p99, drops, rest_p50,
        static_cast<unsigned long long>(failures), static_cast<unsigned long long>(min_messages),
        static_cast<unsigned long long>(max_messages), overruns, elapsed_s);
  }
  const bool exited = WIFEXITED(wstatus) && WEXITSTATUS(wstatus) == 0;
  if (!exited) std::cerr << "ltnav bench server: the server did not exit cleanly\n";
  return connected == args.clients && failures == 0 && exited ? 0 : 1;
}

}  // namespace ltnav::server
