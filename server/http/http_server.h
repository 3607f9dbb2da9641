#pragma once

// The HTTP server on Boost.Beast (asynchronous, one io thread for now). This
// header keeps Beast out of its includers (server/README.md): only
// http_server.cc sees it.

#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "engine/common/result.h"
#include "server/api/metrics.h"
#include "server/api/request_guard.h"
#include "server/api/router.h"
#include "server/runtime/telemetry_hub.h"

namespace ltnav::server::http {

class HttpServer {
 public:
  struct Options {
    std::string address = "127.0.0.1";
    int port = 8080;  // 0 picks a free port
    int64_t body_limit_bytes = 1 << 20;
    int64_t header_limit_bytes = 8192;  // request line + headers; 431 beyond
    int64_t ws_message_limit_bytes = 4096;  // a client's WebSocket message
    int max_ws_clients = 64;  // stream + Foxglove clients; 503 beyond
    std::chrono::milliseconds read_timeout{30000};
    int max_connections = 64;
    std::chrono::milliseconds shutdown_timeout{1000};
    // Which browser-borne requests and handshakes are refused before they
    // reach the router (foreign Origin: 403, foreign Host: 421); see
    // server/api/request_guard.h.
    api::RequestGuard::Options guard;
    // Counts requests and clients when set; must outlive the server.
    api::ServerMetrics* metrics = nullptr;
  };

  // `router` (and `hub`, when given: it serves WebSocket /api/v1/stream and
  // the Foxglove protocol on /api/v1/foxglove) must outlive the server.
  // When the router has an authenticator, stream handshakes need its bearer
  // token or a ticket.
  HttpServer(const Options& options, const api::Router& router,
             runtime::TelemetryHub* hub = nullptr);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // Binds and listens. Fails with kUnavailable when the address is in use or
  // cannot be bound, naming the address and the reason.
  engine::Status Listen();

  // "http://ADDR:PORT" with the bound port; valid after Listen().
  std::string url() const;
  int bound_port() const;

  // From now on SIGINT/SIGTERM begin the graceful shutdown (a signal that
  // arrives before Run() is kept for it). Call before announcing the server.
  void CatchSignals();

  // Serves until Stop() or a caught signal. Then stops accepting, lets
  // requests in flight finish, closes idle connections and returns within
  // the shutdown timeout.
  void Run();

  // Thread-safe; may be called before or during Run().
  void Stop();

  // Runs `task` on the io thread, after what is queued there (thread-safe).
  // The service watchdog's proof that the io thread is alive.
  void Post(std::function<void()> task);

  struct Impl;  // opaque: defined in http_server.cc

 private:
  std::shared_ptr<Impl> impl_;
};

}  // namespace ltnav::server::http
