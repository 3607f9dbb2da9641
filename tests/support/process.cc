#include "tests/support/process.h"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <thread>

#include "engine/common/check.h"

namespace ltnav::test {
namespace {

using Clock = std::chrono::steady_clock;

int MillisLeft(Clock::time_point deadline) {
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
      deadline - Clock::now());
  return static_cast<int>(std::max<int64_t>(0, left.count()));
}

}  // namespace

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
  return fd;
}

ChildProcess::ChildProcess(const std::string& program,
                           const std::vector<std::string>& args,
                           const std::string& stderr_path) {
  int pipe_fds[2];
  LTNAV_CHECK(pipe2(pipe_fds, O_CLOEXEC) == 0) << "pipe";
  pid_ = fork();
  LTNAV_CHECK(pid_ >= 0) << "fork";
  if (pid_ == 0) {
    dup2(pipe_fds[1], STDOUT_FILENO);
    const int err = open(stderr_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (err >= 0) dup2(err, STDERR_FILENO);
    std::vector<char*> argv;
    argv.push_back(const_cast<char*>(program.c_str()));
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    execv(program.c_str(), argv.data());
    _exit(127);
  }
  close(pipe_fds[1]);
  stdout_fd_ = pipe_fds[0];
}

ChildProcess::~ChildProcess() {
  if (!reaped_ && pid_ > 0) {
    kill(pid_, SIGKILL);
    int status = 0;
    waitpid(pid_, &status, 0);
  }
  if (stdout_fd_ >= 0) close(stdout_fd_);
}

std::optional<std::string> ChildProcess::ReadLine(
    std::chrono::milliseconds timeout) {
  const Clock::time_point deadline = Clock::now() + timeout;
  while (true) {
    const size_t newline = buffer_.find('\n');
    if (newline != std::string::npos) {
      std::string line = buffer_.substr(0, newline);
      buffer_.erase(0, newline + 1);
      return line;
    }
    pollfd p{stdout_fd_, POLLIN, 0};
    if (poll(&p, 1, MillisLeft(deadline)) <= 0) return std::nullopt;
    char chunk[512];
    const ssize_t n = read(stdout_fd_, chunk, sizeof(chunk));
    if (n <= 0) return std::nullopt;
    buffer_.append(chunk, static_cast<size_t>(n));
  }
}

void ChildProcess::Signal(int signal_number) { kill(pid_, signal_number); }

std::optional<int> ChildProcess::Wait(std::chrono::milliseconds timeout) {
  const Clock::time_point deadline = Clock::now() + timeout;
  while (true) {
    int status = 0;
    const pid_t done = waitpid(pid_, &status, WNOHANG);
    if (done == pid_) {
      reaped_ = true;
      return status;
    }
    if (Clock::now() >= deadline) return std::nullopt;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

std::string RawExchange(const std::string& host, int port, const std::string& raw,
                        std::chrono::milliseconds timeout) {
  const int fd = ConnectTcp(host, port);
  if (fd < 0) return {};
  const Clock::time_point deadline = Clock::now() + timeout;
  size_t sent = 0;
  while (sent < raw.size()) {
    const ssize_t n = send(fd, raw.data() + sent, raw.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) break;
    sent += static_cast<size_t>(n);
  }
  std::string out;
  while (true) {
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, MillisLeft(deadline)) <= 0) break;
    char chunk[4096];
    const ssize_t n = recv(fd, chunk, sizeof(chunk), 0);
    if (n <= 0) break;
    out.append(chunk, static_cast<size_t>(n));
  }
  close(fd);
  return out;
}

std::string FormatHttpRequest(const std::string& method, const std::string& target,
                              const std::string& host,
                              const std::vector<std::string>& headers,
                              const std::string& body) {
  std::string raw = method + " " + target + " HTTP/1.1\r\nHost: " + host + "\r\n";
  for (const std::string& h : headers) raw += h + "\r\n";
  return raw + "\r\n" + body;
}

std::optional<HttpResponse> ParseHttpResponse(const std::string& reply) {
  const size_t head_end = reply.find("\r\n\r\n");
  if (reply.rfind("HTTP/1.1 ", 0) != 0 || head_end == std::string::npos) {
    return std::nullopt;
  }
  HttpResponse response;
  response.status = std::stoi(reply.substr(9, 3));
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

std::optional<HttpResponse> HttpRequest(const std::string& host, int port,
                                        const std::string& method,
                                        const std::string& target,
                                        const std::string& body,
                                        const std::string& content_type) {
  std::vector<std::string> headers = {"Connection: close"};
  if (!content_type.empty()) headers.push_back("Content-Type: " + content_type);
  if (!body.empty() || method == "POST" || method == "PUT" || method == "PATCH") {
    headers.push_back("Content-Length: " + std::to_string(body.size()));
  }
  return ParseHttpResponse(RawExchange(
      host, port, FormatHttpRequest(method, target, host, headers, body),
      std::chrono::seconds(10)));
}

int PortFromListeningLine(const std::string& line) {
  const std::string prefix = "listening on http://";
  if (line.rfind(prefix, 0) != 0) return -1;
  const size_t colon = line.rfind(':');
  if (colon == std::string::npos || colon < prefix.size()) return -1;
  try {
    return std::stoi(line.substr(colon + 1));
  } catch (const std::exception&) {
    return -1;
  }
}

std::string LtnavBinary() { return LTNAV_BINARY; }

}  // namespace ltnav::test
