#pragma once

// The Foxglove WebSocket endpoint, /api/v1/foxglove (subprotocol
// foxglove.websocket.v1, JSON encoding; foxglove_protocol.h has the
// messages). On connect the server sends serverInfo and advertises its
// channels; a client subscribes with its own subscription ids and receives
// Message Data binary frames. Each client has a bounded queue that drops
// its oldest data message, as the telemetry stream does; unsupported ops
// get a status message (level 2). At shutdown the server unadvertises its
// channels before it closes. Declared without Beast for http_server.cc.

#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/http/message.hpp>
#include <boost/beast/http/string_body.hpp>
#include <memory>

#include "server/api/metrics.h"
#include "server/api/router.h"
#include "server/http/websocket_session.h"
#include "server/runtime/telemetry_hub.h"

namespace ltnav::server::http {

struct FoxgloveOptions {
  size_t queue_messages = 64;       // per client, drop-oldest beyond
  size_t max_message_bytes = 4096;  // from the client
  api::ServerMetrics* metrics = nullptr;
};

// Takes over an upgraded connection whose request offered the subprotocol.
// `hub` and `router` (asked for GET /api/v1/status once a second) must
// outlive the session.
std::weak_ptr<StreamHandle> StartFoxgloveSession(
    boost::asio::ip::tcp::socket socket,
    boost::beast::http::request<boost::beast::http::string_body> request,
    boost::beast::flat_buffer buffer, runtime::TelemetryHub& hub,
    const api::Router& router, const FoxgloveOptions& options);

}  // namespace ltnav::server::http
