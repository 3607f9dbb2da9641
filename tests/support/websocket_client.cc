#include "tests/support/websocket_client.h"

#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <random>

#include "tests/support/process.h"

namespace ltnav::test {
namespace {

using Clock = std::chrono::steady_clock;

int MillisLeft(Clock::time_point deadline) {
  return static_cast<int>(std::max<int64_t>(
      0, std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now())
             .count()));
}

}  // namespace

std::vector<std::string> WebSocketHandshakeHeaders() {
  return {"Upgrade: websocket", "Connection: Upgrade",
          "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==", "Sec-WebSocket-Version: 13"};
}

WebSocketClient::~WebSocketClient() { Close(); }

void WebSocketClient::Close() {
  if (fd_ >= 0) close(fd_);
  fd_ = -1;
}

int WebSocketClient::Connect(const std::string& host, int port, const std::string& target,
                             const std::string& origin) {
  return Connect(host, port, target, origin, {});
}

int WebSocketClient::Connect(const std::string& host, int port, const std::string& target,
                             const std::string& origin,
                             const std::vector<std::string>& extra_headers) {
  fd_ = ConnectTcp(host, port);
  if (fd_ < 0) return -1;
  std::vector<std::string> headers = WebSocketHandshakeHeaders();
  if (!origin.empty()) headers.push_back("Origin: " + origin);
  headers.insert(headers.end(), extra_headers.begin(), extra_headers.end());
  const std::string request =
      FormatHttpRequest("GET", target, host + ":" + std::to_string(port), headers);
  if (send(fd_, request.data(), request.size(), MSG_NOSIGNAL) !=
      static_cast<ssize_t>(request.size())) {
    return -1;
  }
  const auto deadline = Clock::now() + std::chrono::seconds(5);
  std::string head;
  while (head.find("\r\n\r\n") == std::string::npos) {
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, MillisLeft(deadline)) <= 0) return -1;
    char buf[1024];
    const ssize_t n = recv(fd_, buf, sizeof(buf), 0);
    if (n <= 0) break;
    head.append(buf, static_cast<size_t>(n));
  }
  std::optional<HttpResponse> response = ParseHttpResponse(head);
  if (!response) return -1;
  handshake_ = response->head;
  pending_ = response->body;
  return response->status;
}

bool WebSocketClient::SendText(const std::string& text) {
  std::string frame;
  frame.push_back(static_cast<char>(0x81));  // FIN + text
  const size_t n = text.size();
  if (n < 126) {
    frame.push_back(static_cast<char>(0x80 | n));
  } else {
    frame.push_back(static_cast<char>(0x80 | 126));
    frame.push_back(static_cast<char>((n >> 8) & 0xFF));
    frame.push_back(static_cast<char>(n & 0xFF));
  }
  std::mt19937 rng(static_cast<unsigned>(n));
  char mask[4];
  for (char& m : mask) m = static_cast<char>(rng() & 0xFF);
  frame.append(mask, 4);
  for (size_t i = 0; i < n; ++i) frame.push_back(text[i] ^ mask[i % 4]);
  return send(fd_, frame.data(), frame.size(), MSG_NOSIGNAL) ==
         static_cast<ssize_t>(frame.size());
}

bool WebSocketClient::ReadExact(size_t n, std::string& out, Clock::time_point deadline) {
  while (pending_.size() < n) {
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, MillisLeft(deadline)) <= 0) return false;
    char buf[4096];
    const ssize_t got = recv(fd_, buf, sizeof(buf), 0);
    if (got <= 0) return false;
    pending_.append(buf, static_cast<size_t>(got));
  }
  out = pending_.substr(0, n);
  pending_.erase(0, n);
  return true;
}

std::optional<std::string> WebSocketClient::ReadText(std::chrono::milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  while (true) {
    std::optional<Frame> frame = ReadFrame(
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()));
    if (!frame || frame->opcode == 0x8) return std::nullopt;
    if (frame->opcode == 0x1) return frame->payload;
    // binary: skip
  }
}

std::optional<WebSocketClient::Frame> WebSocketClient::ReadFrame(
    std::chrono::milliseconds timeout) {
  const auto deadline = Clock::now() + timeout;
  // A data message may come in fragments (the server's writes are
  // auto-fragmented): a first frame without FIN, then continuations
  // (opcode 0), control frames possibly in between.
  int message_opcode = 0;
  std::string message;
  while (true) {
    std::string head;
    if (!ReadExact(2, head, deadline)) return std::nullopt;
    const bool fin = (static_cast<uint8_t>(head[0]) & 0x80) != 0;
    const int opcode = head[0] & 0x0F;
    uint64_t length = static_cast<uint8_t>(head[1]) & 0x7F;
    std::string ext;
    if (length == 126) {
      if (!ReadExact(2, ext, deadline)) return std::nullopt;
      length = (static_cast<uint8_t>(ext[0]) << 8) | static_cast<uint8_t>(ext[1]);
    } else if (length == 127) {
      if (!ReadExact(8, ext, deadline)) return std::nullopt;
      length = 0;
      for (char c : ext) length = (length << 8) | static_cast<uint8_t>(c);
    }
    std::string payload;
    if (!ReadExact(static_cast<size_t>(length), payload, deadline)) return std::nullopt;
    if (opcode == 0x8) return Frame{opcode, payload};
    if (opcode == 0x1 || opcode == 0x2 || (opcode == 0x0 && message_opcode != 0)) {
      if (opcode != 0x0) message_opcode = opcode;
      message += payload;
      if (fin) return Frame{message_opcode, std::move(message)};
    }
    // ping/pong: skip
  }
}

}  // namespace ltnav::test
