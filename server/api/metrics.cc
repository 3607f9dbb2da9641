#include "server/api/metrics.h"

#include <sstream>

#include "engine/version.h"
#include "server/api/auth.h"

namespace ltnav::server::api {
namespace {

constexpr char kPrometheusContentType[] =
    "text/plain; version=0.0.4; charset=utf-8";
constexpr const char* kEndpointLabel[] = {"stream", "foxglove"};

// A method name as a label: the standard ones as sent, anything else
// "other" (a client must not grow the label set without bound).
std::string MethodLabel(const std::string& method) {
  for (const char* m :
       {"GET", "HEAD", "POST", "PUT", "PATCH", "DELETE", "OPTIONS"}) {
    if (method == m) return method;
  }
  return "other";
}

class Exposition {
 public:
  void Family(const char* name, const char* type, const char* help) {
    out_ << "# HELP " << name << " " << help << "\n# TYPE " << name << " "
         << type << "\n";
  }
  template <typename T>
  void Sample(const std::string& name, T value,
              const std::string& labels = "") {
    out_ << name;
    if (!labels.empty()) out_ << "{" << labels << "}";
    out_ << " " << value << "\n";
  }
  std::string str() const { return out_.str(); }

 private:
  std::ostringstream out_;
};

}  // namespace

ServerMetrics::ServerMetrics(const drivers::Clock& clock)
    : clock_(clock), started_(clock.Now()) {}

void ServerMetrics::CountRequest(const std::string& method, int status) {
  MutexLock lock(mu_);
  ++requests_[{MethodLabel(method), status}];
}

uint64_t ServerMetrics::requests(const std::string& method, int status) const {
  MutexLock lock(mu_);
  auto it = requests_.find({MethodLabel(method), status});
  return it == requests_.end() ? 0 : it->second;
}

std::string ServerMetrics::Render(const runtime::RobotLoop* loop,
                                  const runtime::TelemetryHub* hub,
                                  const Authenticator* auth) const {
  Exposition e;
  // The robot name is checked at start-up ([A-Za-z0-9._-]), so it needs no
  // escaping as a label value.
  e.Family("ltnav_build_info", "gauge",
           "1, labelled with the version and the robot's name.");
  e.Sample("ltnav_build_info", 1,
           std::string("version=\"") + kVersion + "\",robot_name=\"" +
               robot_name_ + "\"");
  e.Family("ltnav_uptime_seconds", "gauge",
           "Seconds since the server started.");
  e.Sample("ltnav_uptime_seconds", engine::ToSeconds(clock_.Now() - started_));

  e.Family("ltnav_http_requests_total", "counter",
           "HTTP requests answered, by method and status code.");
  {
    MutexLock lock(mu_);
    for (const auto& [key, count] : requests_) {
      e.Sample("ltnav_http_requests_total", count,
               "method=\"" + key.first + "\",code=\"" +
                   std::to_string(key.second) + "\"");
    }
  }
  e.Family("ltnav_http_open_connections", "gauge", "Open HTTP connections.");
  e.Sample("ltnav_http_open_connections", open_connections_.load());
  e.Family("ltnav_http_connections_refused_total", "counter",
           "Connections closed at once because max_connections were open.");
  e.Sample("ltnav_http_connections_refused_total", connections_refused_.load());
  e.Family(
      "ltnav_http_guard_refusals_total", "counter",
      "Browser-borne requests refused: a foreign Host (421) or Origin (403).");
  e.Sample("ltnav_http_guard_refusals_total", guard_refusals_[0].load(),
           "reason=\"host\"");
  e.Sample("ltnav_http_guard_refusals_total", guard_refusals_[1].load(),
           "reason=\"origin\"");
  if (auth != nullptr) {
    e.Family("ltnav_auth_required", "gauge",
             "1 when a bearer token is required.");
    e.Sample("ltnav_auth_required", auth->required() ? 1 : 0);
    e.Family("ltnav_auth_failures_total", "counter",
             "Requests and handshakes refused with 401.");
    e.Sample("ltnav_auth_failures_total", auth->failures());
  }

  e.Family("ltnav_ws_clients", "gauge",
           "Connected WebSocket clients, by endpoint.");
  for (size_t i = 0; i < 2; ++i) {
    e.Sample("ltnav_ws_clients", ws_clients_[i].load(),
             std::string("endpoint=\"") + kEndpointLabel[i] + "\"");
  }
  e.Family("ltnav_ws_sent_messages_total", "counter",
           "Messages written to WebSocket clients, by endpoint.");
  for (size_t i = 0; i < 2; ++i) {
    e.Sample("ltnav_ws_sent_messages_total", ws_sent_[i].load(),
             std::string("endpoint=\"") + kEndpointLabel[i] + "\"");
  }
  e.Family("ltnav_ws_dropped_messages_total", "counter",
           "Messages dropped by slow clients' bounded queues, by endpoint.");
  for (size_t i = 0; i < 2; ++i) {
    e.Sample("ltnav_ws_dropped_messages_total", ws_dropped_[i].load(),
             std::string("endpoint=\"") + kEndpointLabel[i] + "\"");
  }

  if (hub != nullptr) {
    e.Family("ltnav_hub_published_total", "counter",
             "Messages the robot loop published to the telemetry hub.");
    e.Sample("ltnav_hub_published_total", hub->published());
    e.Family("ltnav_hub_subscribers", "gauge",
             "Live subscribers of the telemetry hub.");
    e.Sample("ltnav_hub_subscribers", hub->subscriber_count());
  }

  if (loop != nullptr) {
    const runtime::LoopStatus s = loop->status();
    e.Family("ltnav_loop_rate_hz", "gauge",
             "Measured robot loop rate (smoothed).");
    e.Sample("ltnav_loop_rate_hz", s.loop_rate_hz);
    e.Family("ltnav_loop_overruns_total", "counter",
             "Loop iterations longer than 1.5 frame periods.");
    e.Sample("ltnav_loop_overruns_total", s.overruns);
    e.Family("ltnav_loop_frames_total", "counter",
             "Camera frames handled by the loop.");
    e.Sample("ltnav_loop_frames_total", s.frames);
    e.Family(
        "ltnav_loop_frame_timeouts_total", "counter",
        "Camera frames that did not come within frame_timeout (watchdog).");
    e.Sample("ltnav_loop_frame_timeouts_total", s.frame_timeouts);
    e.Family("ltnav_loop_camera_errors_total", "counter", "Camera failures.");
    e.Sample("ltnav_loop_camera_errors_total", s.camera_errors);
    e.Family("ltnav_landmarks", "gauge", "Landmarks in the last camera frame.");
    e.Sample("ltnav_landmarks", s.landmarks);
    e.Family("ltnav_matches", "gauge",
             "Landmarks matched in the last frame: to the last viewframe while "
             "teaching, to the target viewframe while repeating; 0 otherwise.");
    e.Sample("ltnav_matches", s.navigation ? s.navigation->matches : 0);
    e.Family("ltnav_command_queue_refused_total", "counter",
             "Commands refused because the loop's bounded queue was full.");
    e.Sample("ltnav_command_queue_refused_total", loop->queue_refused());
  }
  return e.str();
}

void AddMetricsRoutes(RouteTable& routes, const ServerMetrics& metrics,
                      const runtime::RobotLoop* loop,
                      const runtime::TelemetryHub* hub,
                      const Authenticator* auth) {
  routes.Add("GET", "/metrics",
             [&metrics, loop, hub, auth](const Request&, const PathParams&) {
               Response r;
               r.content_type = kPrometheusContentType;
               r.body = metrics.Render(loop, hub, auth);
               r.headers.emplace_back("Cache-Control", "no-store");
               return r;
             });
}

}  // namespace ltnav::server::api
