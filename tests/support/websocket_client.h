#pragma once

// Test support: the WebSocket client of server/client/ (the one
// `ltnav bench server` uses), under the tests' namespace.

#include "server/client/websocket_client.h"

namespace ltnav::test {

using server::client::WebSocketClient;
using server::client::WebSocketHandshakeHeaders;

}  // namespace ltnav::test
