#pragma once

// The server side of every WebSocket endpoint (the stream, Foxglove): one
// place for the options they share. Included by server/http/*.cc only
// (Beast stays in server/http/, cmake/check_layering.sh).

#include <boost/beast/core.hpp>
#include <boost/beast/websocket.hpp>
#include <cstddef>

namespace ltnav::server::http {

// Suggested server timeouts with keep-alive pings, client messages up to
// `max_message_bytes` (larger: closed with 1009), one frame per message (no
// per-4-kB frame headers, and simple clients such as the bench's read whole
// messages), and "Server: ltnav" on the handshake, with `subprotocol` when
// given. Call before async_accept.
template <class WebSocketStream>
void ConfigureServerWebSocket(WebSocketStream& ws,
                              std::size_t max_message_bytes,
                              const char* subprotocol = nullptr) {
  namespace beast = boost::beast;
  namespace websocket = boost::beast::websocket;
  // A dashboard or Foxglove panel only listens: with Beast's suggested server
  // timeouts alone it would be cut off after 300 s without a message of its
  // own. With keep-alive pings the server pings an idle client at half the
  // idle timeout and keeps it while it answers (browsers answer by
  // themselves), and still drops a peer that has gone away.
  websocket::stream_base::timeout timeouts =
      websocket::stream_base::timeout::suggested(beast::role_type::server);
  timeouts.keep_alive_pings = true;
  ws.set_option(timeouts);
  ws.read_message_max(max_message_bytes);
  ws.auto_fragment(false);
  ws.set_option(websocket::stream_base::decorator(
      [subprotocol](websocket::response_type& res) {
        res.set(beast::http::field::server, "ltnav");
        if (subprotocol != nullptr)
          res.set(beast::http::field::sec_websocket_protocol, subprotocol);
      }));
}

}  // namespace ltnav::server::http
