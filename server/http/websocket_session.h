#pragma once

// The telemetry stream, WebSocket /api/v1/stream (Beast). Declared without
// Beast so http_server.cc and websocket_session.cc each compile it once.
//
// Protocol (proto/schemas/stream-*.json): on connect the server sends
// {"type":"hello","version":..,"topics":[..],"subscribed":[..]}; the client
// sends {"op":"subscribe"|"unsubscribe","topics":[..]} and optionally
// "decimate": N (every Nth telemetry sample); the server answers each with
// {"type":"subscribed","topics":[..]} or {"type":"error","detail":..}.
// Messages are the hub's JSON, one per text frame. A slow client's queue
// drops its oldest message (counted in "dropped" of the next ack).

#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/http/message.hpp>
#include <boost/beast/http/string_body.hpp>
#include <memory>
#include <string>

#include "server/api/metrics.h"
#include "server/runtime/telemetry_hub.h"

namespace ltnav::server::http {

struct StreamOptions {
  size_t queue_messages = 64;             // per client, drop-oldest beyond
  size_t max_message_bytes = 4096;        // from the client
  api::ServerMetrics* metrics = nullptr;  // counts clients, sent and dropped
};

// What the server keeps of a stream session: a way to end it at shutdown.
class StreamHandle {
 public:
  virtual ~StreamHandle() = default;
  virtual void Close() = 0;  // on the session's executor (the io thread)
};

// Takes over an upgraded connection. `hub` must outlive the session; the
// session subscribes itself and ends when the peer closes or Close() is
// called through the returned handle.
std::weak_ptr<StreamHandle> StartStreamSession(
    boost::asio::ip::tcp::socket socket,
    boost::beast::http::request<boost::beast::http::string_body> request,
    boost::beast::flat_buffer buffer, runtime::TelemetryHub& hub,
    const StreamOptions& options);

// The topics a client can subscribe to.
inline constexpr const char* kStreamTopics[] = {"telemetry", "truth", "events"};

}  // namespace ltnav::server::http
