#pragma once

// Test support: run the real `ltnav` binary as a child process, read its
// stdout line by line, and talk HTTP/1.1 to it over loopback with plain
// POSIX sockets (no Beast in tests, so they build fast).

#include <sys/types.h>

#include <chrono>
#include <map>
#include <optional>
#include <string>
#include <vector>

namespace ltnav::test {

// A child process with its stdout on a pipe and stderr to a file. The
// destructor kills (SIGKILL) and reaps it if it still runs.
class ChildProcess {
 public:
  ChildProcess(const std::string& program, const std::vector<std::string>& args,
               const std::string& stderr_path);
  ~ChildProcess();
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;

  // The next stdout line (without '\n'), or nullopt on EOF or timeout.
  std::optional<std::string> ReadLine(std::chrono::milliseconds timeout);

  void Signal(int signal_number);
  // The exit status as from waitpid, or nullopt when it did not exit in time.
  std::optional<int> Wait(std::chrono::milliseconds timeout);

  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  int stdout_fd_ = -1;
  std::string buffer_;
  bool reaped_ = false;
};

struct HttpResponse {
  int status = 0;
  std::map<std::string, std::string> headers;  // lower-case names
  std::string body;
  std::string head;  // the status line and header lines, as received
};

// A TCP connection to host:port (IPv4), or -1.
int ConnectTcp(const std::string& host, int port);

// A request as bytes: the request line, "Host: <host>", each of `headers`
// ("Name: value") as given, a blank line and `body` (headers are not added).
std::string FormatHttpRequest(const std::string& method, const std::string& target,
                              const std::string& host,
                              const std::vector<std::string>& headers,
                              const std::string& body = "");

// The response in `reply` (status line, headers, and everything after the
// blank line as the body); nullopt when it is not HTTP/1.1 or has no
// complete head.
std::optional<HttpResponse> ParseHttpResponse(const std::string& reply);

// One request on a fresh connection ("Connection: close"). nullopt when the
// connection fails or the answer is not HTTP.
std::optional<HttpResponse> HttpRequest(const std::string& host, int port,
                                        const std::string& method,
                                        const std::string& target,
                                        const std::string& body = "",
                                        const std::string& content_type = "");

// Sends `raw` bytes as they are and returns everything read until the peer
// closes (or the timeout passes).
std::string RawExchange(const std::string& host, int port, const std::string& raw,
                        std::chrono::milliseconds timeout);

// Parses "listening on http://HOST:PORT" into the port; -1 when it does not
// match.
int PortFromListeningLine(const std::string& line);

// The path of the built ltnav binary (LTNAV_BINARY, set by CMake).
std::string LtnavBinary();

}  // namespace ltnav::test
