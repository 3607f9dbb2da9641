#pragma once

// A small HTTP/1.1 client on POSIX sockets (IPv4), for programs that talk
// to a running `ltnav serve` from outside: `ltnav bench server` and the API
// tests. No Beast (that stays in server/http/), no TLS, no chunked bodies:
// enough for the server's own answers, which always carry Content-Length.
// Every call is blocking with a deadline; nothing here starts a thread.

#include <chrono>
#include <map>
#include <optional>
#include <string>
#include <utility>
#include <vector>

namespace ltnav::server::client {

using ClientClock = std::chrono::steady_clock;

// Milliseconds from now until `deadline`, at least 0 (for poll()).
int MillisLeft(ClientClock::time_point deadline);

// A TCP connection to host:port (IPv4, TCP_NODELAY), or -1.
int ConnectTcp(const std::string& host, int port);

// Writes all of `data`; false when the connection fails first.
bool SendAll(int fd, const std::string& data);

// Buffered reads from a socket it does not own, each with a deadline.
// Bytes read past what a call asked for stay buffered for the next.
class SocketReader {
 public:
  explicit SocketReader(int fd, std::string buffered = "")
      : fd_(fd), buffer_(std::move(buffered)) {}

  // Reads until `n` bytes are buffered; false at the deadline or when the
  // peer closes (`closed()` then tells the two apart).
  bool Fill(size_t n, ClientClock::time_point deadline);
  // The first `n` bytes, removed from the buffer; nullopt as Fill.
  std::optional<std::string> Take(size_t n, ClientClock::time_point deadline);
  // An HTTP head: everything before the first blank line, without it (the
  // blank line is consumed).
  std::optional<std::string> Head(ClientClock::time_point deadline);

  // The buffered bytes, not consumed.
  const std::string& buffered() const { return buffer_; }
  void Consume(size_t n) { buffer_.erase(0, n); }
  // True once the peer closed the connection or a read failed.
  bool closed() const { return closed_; }

 private:
  int fd_;
  std::string buffer_;
  bool closed_ = false;
};

struct HttpResponse {
  int status = 0;
  std::map<std::string, std::string> headers;  // lower-case names
  std::string body;
  std::string head;  // the status line and header lines, as received
};

// A request as bytes: the request line, "Host: <host>", each of `headers`
// ("Name: value") as given, a blank line and `body` (headers are not added).
std::string FormatHttpRequest(const std::string& method,
                              const std::string& target,
                              const std::string& host,
                              const std::vector<std::string>& headers,
                              const std::string& body = "");

// The response in `reply` (status line, headers, and everything after the
// blank line as the body); nullopt when it is not HTTP/1.1 or has no
// complete head.
std::optional<HttpResponse> ParseHttpResponse(const std::string& reply);

// The next response on a keep-alive connection: its head, then a body of
// its Content-Length (none without one). nullopt at the deadline, on close
// or when it is not HTTP/1.1.
std::optional<HttpResponse> ReadHttpResponse(SocketReader& reader,
                                             ClientClock::time_point deadline);

// Sends `raw` bytes as they are and returns everything read until the peer
// closes (or the timeout passes).
std::string RawExchange(const std::string& host, int port,
                        const std::string& raw,
                        std::chrono::milliseconds timeout);

// One request on a fresh connection ("Connection: close"), with extra
// header lines ("Name: value"). nullopt when the connection fails or the
// answer is not HTTP.
std::optional<HttpResponse> HttpRequest(
    const std::string& host, int port, const std::string& method,
    const std::string& target, const std::string& body = "",
    const std::string& content_type = "",
    const std::vector<std::string>& headers = {});

}  // namespace ltnav::server::client
