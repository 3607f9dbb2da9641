#pragma once

// A minimal WebSocket client (RFC 6455) on POSIX sockets for API tests:
// handshake, masked text frames out, unmasked frames in. Not for production.

#include <chrono>
#include <optional>
#include <string>
#include <vector>

namespace ltnav::test {

// The header lines of an upgrade request (fixed key), for tests that send
// the handshake themselves.
std::vector<std::string> WebSocketHandshakeHeaders();

class WebSocketClient {
 public:
  ~WebSocketClient();

  // Connects and performs the upgrade handshake for `target`. Returns the
  // HTTP status line's code (101 on success) or -1 when the connection
  // failed; `origin` is sent when not empty.
  int Connect(const std::string& host, int port, const std::string& target,
              const std::string& origin = "");
  // The same, with extra header lines ("Name: value") in the handshake.
  int Connect(const std::string& host, int port, const std::string& target,
              const std::string& origin, const std::vector<std::string>& extra_headers);

  struct Frame {
    int opcode = 0;  // 0x1 text, 0x2 binary, 0x8 close
    std::string payload;
  };
  // The next text, binary or close frame (ping/pong skipped), or nullopt at
  // the deadline or on error.
  std::optional<Frame> ReadFrame(std::chrono::milliseconds timeout);

  bool SendText(const std::string& text);
  // The next text message, or nullopt at the deadline, on close or error.
  std::optional<std::string> ReadText(std::chrono::milliseconds timeout);
  void Close();

  // The handshake's response head (status line and headers).
  const std::string& handshake_response() const { return handshake_; }

 private:
  bool ReadExact(size_t n, std::string& out, std::chrono::steady_clock::time_point deadline);

  int fd_ = -1;
  std::string pending_;  // bytes read past the handshake
  std::string handshake_;
};

}  // namespace ltnav::test
