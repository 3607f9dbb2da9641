#pragma once

// Counters of the server for GET /metrics (Prometheus text format 0.0.4).
// The HTTP layer counts requests and WebSocket clients here as they happen;
// the robot loop's and the hub's own counters are read when /metrics is
// scraped. Thread-safe: every method may be called from any thread.

#include <atomic>
#include <cstdint>
#include <map>
#include <string>
#include <utility>

#include "drivers/clock.h"
#include "engine/common/thread_annotations.h"
#include "server/api/http_types.h"
#include "server/api/route_table.h"
#include "server/runtime/robot_loop.h"
#include "server/runtime/telemetry_hub.h"

namespace ltnav::server::api {

class Authenticator;

// A WebSocket endpoint, as a metrics label.
enum class WsEndpoint { kStream, kFoxglove };

class ServerMetrics {
 public:
  // `clock` must outlive the metrics; uptime counts from construction.
  explicit ServerMetrics(const drivers::Clock& clock);

  // One answered HTTP request (any endpoint, including refusals the HTTP
  // layer answers itself: 400, 401, 403, 413, 431, 503).
  void CountRequest(const std::string& method, int status) LTNAV_EXCLUDES(mu_);
  void CountConnectionRefused() { connections_refused_.fetch_add(1); }
  // A request or handshake the request guard refused; `reason` is "host" or
  // "origin".
  void CountGuardRefusal(const std::string& reason) {
    guard_refusals_[reason == "host" ? 0 : 1].fetch_add(1);
  }
  uint64_t guard_refusals(const std::string& reason) const {
    return guard_refusals_[reason == "host" ? 0 : 1].load();
  }
  void ConnectionOpened() { open_connections_.fetch_add(1); }
  void ConnectionClosed() { open_connections_.fetch_sub(1); }
  void WsClientOpened(WsEndpoint e) { ws_clients_[Index(e)].fetch_add(1); }
  void WsClientClosed(WsEndpoint e) { ws_clients_[Index(e)].fetch_sub(1); }
  // Messages a slow client's bounded queue dropped.
  void CountWsDropped(WsEndpoint e, uint64_t n = 1) {
    ws_dropped_[Index(e)].fetch_add(n);
  }
  void CountWsSent(WsEndpoint e) { ws_sent_[Index(e)].fetch_add(1); }

  int64_t ws_clients(WsEndpoint e) const {
    return ws_clients_[Index(e)].load();
  }
  uint64_t ws_dropped(WsEndpoint e) const {
    return ws_dropped_[Index(e)].load();
  }
  uint64_t requests(const std::string& method, int status) const
      LTNAV_EXCLUDES(mu_);

  // The robot's name for ltnav_build_info; before the server starts.
  void set_robot_name(std::string name) { robot_name_ = std::move(name); }

  // The whole exposition. `loop`, `hub` and `auth` are optional.
  std::string Render(const runtime::RobotLoop* loop,
                     const runtime::TelemetryHub* hub,
                     const Authenticator* auth) const LTNAV_EXCLUDES(mu_);

 private:
  static size_t Index(WsEndpoint e) { return static_cast<size_t>(e); }

  const drivers::Clock& clock_;
  const engine::Timestamp started_;
  std::string robot_name_ = "ltnav";
  mutable Mutex mu_;
  std::map<std::pair<std::string, int>, uint64_t> requests_
      LTNAV_GUARDED_BY(mu_);
  std::atomic<uint64_t> connections_refused_{0};
  std::atomic<uint64_t> guard_refusals_[2] = {0, 0};  // host, origin
  std::atomic<int64_t> open_connections_{0};
  std::atomic<int64_t> ws_clients_[2] = {0, 0};
  std::atomic<uint64_t> ws_dropped_[2] = {0, 0};
  std::atomic<uint64_t> ws_sent_[2] = {0, 0};
};

// GET /metrics. Everything must outlive the routes; `loop`, `hub` and `auth`
// may be null.
void AddMetricsRoutes(RouteTable& routes, const ServerMetrics& metrics,
                      const runtime::RobotLoop* loop,
                      const runtime::TelemetryHub* hub,
                      const Authenticator* auth);

}  // namespace ltnav::server::api
