#pragma once

// Test support: a datagram socket that stands in for systemd's notify socket
// ($NOTIFY_SOCKET), so tests see what a service tells systemd without one.

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <optional>
#include <string>

#include "engine/common/check.h"
#include "tests/support/scoped_env.h"

namespace ltnav::test {

class NotifySocket {
 public:
  // `name`: a file system path, or "@name" for the abstract namespace.
  explicit NotifySocket(std::string name) : name_(std::move(name)) {
    fd_ = socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    LTNAV_CHECK(fd_ >= 0) << "socket";
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    LTNAV_CHECK(name_.size() < sizeof(addr.sun_path)) << name_;
    std::memcpy(addr.sun_path, name_.data(), name_.size());
    const bool abstract = name_[0] == '@';
    if (abstract) addr.sun_path[0] = '\0';
    const socklen_t length = static_cast<socklen_t>(
        offsetof(sockaddr_un, sun_path) + name_.size() + (abstract ? 0 : 1));
    LTNAV_CHECK(bind(fd_, reinterpret_cast<sockaddr*>(&addr), length) == 0)
        << "bind " << name_ << ": " << std::strerror(errno);
  }
  ~NotifySocket() {
    close(fd_);
    if (name_[0] == '/') unlink(name_.c_str());
  }
  NotifySocket(const NotifySocket&) = delete;
  NotifySocket& operator=(const NotifySocket&) = delete;

  const std::string& name() const { return name_; }

  // The next datagram, or nullopt when none arrives within `timeout`.
  std::optional<std::string> Receive(std::chrono::milliseconds timeout) {
    pollfd p{fd_, POLLIN, 0};
    if (poll(&p, 1, static_cast<int>(timeout.count())) != 1)
      return std::nullopt;
    char buffer[4096];
    const ssize_t n = recv(fd_, buffer, sizeof(buffer), 0);
    if (n < 0) return std::nullopt;
    return std::string(buffer, static_cast<size_t>(n));
  }

  // The next datagram that contains `text`, skipping others; nullopt when
  // none comes within `timeout`.
  std::optional<std::string> ReceiveContaining(
      const std::string& text, std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (true) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) return std::nullopt;
      std::optional<std::string> d = Receive(left);
      if (!d) return std::nullopt;
      if (d->find(text) != std::string::npos) return d;
    }
  }

 private:
  std::string name_;
  int fd_ = -1;
};

}  // namespace ltnav::test
