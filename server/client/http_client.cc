#include "server/client/http_client.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstdlib>

namespace ltnav::server::client {

int MillisLeft(ClientClock::time_point deadline) {
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
      deadline - ClientClock::now());
  return static_cast<int>(std::max<int64_t>(0, left.count()));
}

int ConnectTcp(const std::string& host, int port) {
  const int fd = socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return -1;
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_port = htons(static_cast<uint16_t>(port));
  if (inet_pton(AF_INET, host.c_str(), &addr.sin_addr) != 1 ||
      connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) != 0) {
    close(fd);
    return -1;
  }
  const int one = 1;
  setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof(one));
  return fd;
}

bool SendAll(int fd, const std::string& data) {
  size_t sent = 0;
  while (sent < data.size()) {
    const ssize_t n =
        send(fd, data.data() + sent, data.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) return false;
    sent += static_cast<size_t>(n);
  }
  return true;
}

bool SocketReader::Fill(size_t n, ClientClock::time_point deadline) {
  while (buffer_.size() < n) {
    if (closed_) return false;
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, MillisLeft(deadline)) <= 0) return false;
    char chunk[16384];
    const ssize_t got = recv(fd_, chunk, sizeof(chunk), 0);
    if (got <= 0) {
      closed_ = true;
      return false;
    }
    buffer_.append(chunk, static_cast<size_t>(got));
  }
  return true;
}

std::optional<std::string> SocketReader::Take(
    size_t n, ClientClock::time_point deadline) {
  if (!Fill(n, deadline)) return std::nullopt;
  std::string out = buffer_.substr(0, n);
  buffer_.erase(0, n);
  return out;
}

std::optional<std::string> SocketReader::Head(
    ClientClock::time_point deadline) {
  size_t end;
  while ((end = buffer_.find("\r\n\r\n")) == std::string::npos) {
    if (!Fill(buffer_.size() + 1, deadline)) return std::nullopt;
  }
  std::string head = buffer_.substr(0, end);
  buffer_.erase(0, end + 4);
  return head;
}

std::string FormatHttpRequest(const std::string& method,
                              const std::string& target,
                              const std::string& host,
                              const std::vector<std::string>& headers,
                              const std::string& body) {
  std::string raw =
      method + " " + target + " HTTP/1.1\r\nHost: " + host + "\r\n";
  for (const std::string& h : headers) raw += h + "\r\n";
  return raw + "\r\n" + body;
}

std::optional<HttpResponse> ParseHttpResponse(const std::string& reply) {
  const size_t head_end = reply.find("\r\n\r\n");
  if (reply.rfind("HTTP/1.1 ", 0) != 0 || head_end == std::string::npos) {
    return std::nullopt;
  }
  HttpResponse response;
  response.status = std::atoi(reply.c_str() + 9);
  response.head = reply.substr(0, head_end);
  size_t line_start = reply.find("\r\n") + 2;
  while (line_start < head_end) {
    const size_t line_end = reply.find("\r\n", line_start);
    const std::string line = reply.substr(line_start, line_end - line_start);
    const size_t colon = line.find(':');
    if (colon != std::string::npos) {
      std::string name = line.substr(0, colon);
      std::transform(name.begin(), name.end(), name.begin(),
                     [](unsigned char c) { return std::tolower(c); });
      size_t v = colon + 1;
      while (v < line.size() && line[v] == ' ') ++v;
      response.headers[name] = line.substr(v);
    }
    line_start = line_end + 2;
  }
  response.body = reply.substr(head_end + 4);
  return response;
}

std::optional<HttpResponse> ReadHttpResponse(SocketReader& reader,
                                             ClientClock::time_point deadline) {
  const std::optional<std::string> head = reader.Head(deadline);
  if (!head) return std::nullopt;
  std::optional<HttpResponse> response = ParseHttpResponse(*head + "\r\n\r\n");
  if (!response) return std::nullopt;
  const auto length = response->headers.find("content-length");
  const size_t n = length == response->headers.end()
                       ? 0
                       : std::strtoul(length->second.c_str(), nullptr, 10);
  std::optional<std::string> body = reader.Take(n, deadline);
  if (!body) return std::nullopt;
  response->body = std::move(*body);
  return response;
}

std::string RawExchange(const std::string& host, int port,
                        const std::string& raw,
                        std::chrono::milliseconds timeout) {
  const int fd = ConnectTcp(host, port);
  if (fd < 0) return {};
  const ClientClock::time_point deadline = ClientClock::now() + timeout;
  SendAll(fd, raw);
  SocketReader reader(fd);
  while (reader.Fill(reader.buffered().size() + 1, deadline)) {
  }
  close(fd);
  return reader.buffered();
}

std::optional<HttpResponse> HttpRequest(
    const std::string& host, int port, const std::string& method,
    const std::string& target, const std::string& body,
    const std::string& content_type, const std::vector<std::string>& headers) {
  std::vector<std::string> lines = {"Connection: close"};
  if (!content_type.empty()) lines.push_back("Content-Type: " + content_type);
  if (!body.empty() || method == "POST" || method == "PUT" ||
      method == "PATCH") {
    lines.push_back("Content-Length: " + std::to_string(body.size()));
  }
  lines.insert(lines.end(), headers.begin(), headers.end());
  return ParseHttpResponse(RawExchange(
      host, port, FormatHttpRequest(method, target, host, lines, body),
      std::chrono::seconds(10)));
}

}  // namespace ltnav::server::client
