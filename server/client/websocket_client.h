#pragma once

// A small WebSocket client (RFC 6455) on POSIX sockets, for programs that
// talk to a running `ltnav serve` from outside: `ltnav bench server` and
// the API tests. Handshake, masked frames out, unmasked frames in (a
// fragmented message is joined), the server's pings answered. One thread
// per client; every read has a deadline.

#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "server/client/http_client.h"

namespace ltnav::server::client {

// The header lines of an upgrade request (fixed key), for callers that send
// the handshake themselves.
std::vector<std::string> WebSocketHandshakeHeaders();

class WebSocketClient {
 public:
  WebSocketClient() = default;
  ~WebSocketClient();
  WebSocketClient(const WebSocketClient&) = delete;
  WebSocketClient& operator=(const WebSocketClient&) = delete;

  // Connects and performs the upgrade handshake for `target`. Returns the
  // HTTP status line's code (101 on success) or -1 when the connection
  // failed; `origin` is sent when not empty.
  int Connect(const std::string& host, int port, const std::string& target,
              const std::string& origin = "");
  // The same, with extra header lines ("Name: value") in the handshake.
  int Connect(const std::string& host, int port, const std::string& target,
              const std::string& origin,
              const std::vector<std::string>& extra_headers);

  struct Frame {
    int opcode = 0;  // 0x1 text, 0x2 binary, 0x8 close
    std::string payload;
  };
  // The next text or binary message or close frame (pings answered, pongs
  // skipped), or nullopt at the deadline or when the connection ended
  // (`closed()`). A frame cut by the deadline stays buffered: the next call
  // goes on with it.
  std::optional<Frame> ReadFrame(std::chrono::milliseconds timeout);

  bool SendText(const std::string& text);
  // The next text message, or nullopt at the deadline, on close or error.
  std::optional<std::string> ReadText(std::chrono::milliseconds timeout);
  void Close();

  // The connection ended (the peer closed it, or a read or write failed).
  bool closed() const { return fd_ < 0 || (reader_ && reader_->closed()); }

  // The handshake's response head (status line and headers).
  const std::string& handshake_response() const { return handshake_; }

 private:
  bool SendFrame(int opcode, const std::string& payload);

  int fd_ = -1;
  std::unique_ptr<SocketReader> reader_;
  std::string handshake_;
  // A data message being joined from its fragments.
  int message_opcode_ = 0;
  std::string message_;
};

}  // namespace ltnav::server::client
