#include "server/client/websocket_client.h"

#include <sys/socket.h>
#include <unistd.h>

#include <cstdint>
#include <random>
#include <utility>

namespace ltnav::server::client {

std::vector<std::string> WebSocketHandshakeHeaders() {
  return {"Upgrade: websocket", "Connection: Upgrade",
          "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==",
          "Sec-WebSocket-Version: 13"};
}

WebSocketClient::~WebSocketClient() { Close(); }

void WebSocketClient::Close() {
  if (fd_ >= 0) close(fd_);
  fd_ = -1;
  reader_.reset();
}

int WebSocketClient::Connect(const std::string& host, int port,
                             const std::string& target,
                             const std::string& origin) {
  return Connect(host, port, target, origin, {});
}

int WebSocketClient::Connect(const std::string& host, int port,
                             const std::string& target,
                             const std::string& origin,
                             const std::vector<std::string>& extra_headers) {
  Close();
  fd_ = ConnectTcp(host, port);
  if (fd_ < 0) return -1;
  std::vector<std::string> headers = WebSocketHandshakeHeaders();
  if (!origin.empty()) headers.push_back("Origin: " + origin);
  headers.insert(headers.end(), extra_headers.begin(), extra_headers.end());
  if (!SendAll(fd_,
               FormatHttpRequest("GET", target,
                                 host + ":" + std::to_string(port), headers))) {
    return -1;
  }
  reader_ = std::make_unique<SocketReader>(fd_);
  const std::optional<std::string> head =
      reader_->Head(ClientClock::now() + std::chrono::seconds(5));
  if (!head) return -1;
  const std::optional<HttpResponse> response =
      ParseHttpResponse(*head + "\r\n\r\n");
  if (!response) return -1;
  handshake_ = response->head;
  return response->status;
}

bool WebSocketClient::SendFrame(int opcode, const std::string& payload) {
  if (fd_ < 0) return false;
  std::string frame;
  frame.push_back(static_cast<char>(0x80 | opcode));  // FIN
  const size_t n = payload.size();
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
  for (size_t i = 0; i < n; ++i) frame.push_back(payload[i] ^ mask[i % 4]);
  return SendAll(fd_, frame);
}

bool WebSocketClient::SendText(const std::string& text) {
  return SendFrame(0x1, text);
}

std::optional<std::string> WebSocketClient::ReadText(
    std::chrono::milliseconds timeout) {
  const auto deadline = ClientClock::now() + timeout;
  while (true) {
    std::optional<Frame> frame =
        ReadFrame(std::chrono::duration_cast<std::chrono::milliseconds>(
            deadline - ClientClock::now()));
    if (!frame || frame->opcode == 0x8) return std::nullopt;
    if (frame->opcode == 0x1) return frame->payload;
    // binary: skip
  }
}

std::optional<WebSocketClient::Frame> WebSocketClient::ReadFrame(
    std::chrono::milliseconds timeout) {
  if (!reader_) return std::nullopt;
  const auto deadline = ClientClock::now() + timeout;
  // A data message may come in fragments (the server's writes are
  // auto-fragmented): a first frame without FIN, then continuations
  // (opcode 0), control frames possibly in between. A frame is consumed
  // only once it is all here.
  while (true) {
    if (!reader_->Fill(2, deadline)) return std::nullopt;
    const std::string& b = reader_->buffered();
    const bool fin = (static_cast<uint8_t>(b[0]) & 0x80) != 0;
    const int opcode = b[0] & 0x0F;
    uint64_t length = static_cast<uint8_t>(b[1]) & 0x7F;
    size_t header = 2;
    if (length == 126 || length == 127) {
      const size_t ext = length == 126 ? 2 : 8;
      if (!reader_->Fill(2 + ext, deadline)) return std::nullopt;
      length = 0;
      for (size_t i = 0; i < ext; ++i) {
        length =
            (length << 8) | static_cast<uint8_t>(reader_->buffered()[2 + i]);
      }
      header += ext;
    }
    if (!reader_->Fill(header + length, deadline)) return std::nullopt;
    std::string payload = reader_->buffered().substr(header, length);
    reader_->Consume(header + length);
    if (opcode == 0x8) return Frame{opcode, std::move(payload)};
    if (opcode == 0x9) {
      // Answer the server's keep-alive ping, as every client must.
      SendFrame(0xA, payload);
      continue;
    }
    if (opcode == 0x1 || opcode == 0x2 ||
        (opcode == 0x0 && message_opcode_ != 0)) {
      if (opcode != 0x0) {
        message_opcode_ = opcode;
        message_.clear();
      }
      message_ += payload;
      if (fin) {
        Frame frame{message_opcode_, std::move(message_)};
        message_opcode_ = 0;
        message_.clear();
        return frame;
      }
    }
    // pong: skip
  }
}

}  // namespace ltnav::server::client
