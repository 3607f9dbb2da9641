#include "server/systemd_notify.h"

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstddef>
#include <cstdlib>
#include <cstring>

#include "server/log.h"
#include "server/runtime/robot_loop.h"

namespace ltnav::server {
namespace {

// A decimal number with nothing around it, or nullopt.
std::optional<uint64_t> ParseUnsigned(const char* text) {
  if (text == nullptr || *text == '\0') return std::nullopt;
  uint64_t value = 0;
  for (const char* p = text; *p != '\0'; ++p) {
    if (*p < '0' || *p > '9') return std::nullopt;
    const uint64_t digit = static_cast<uint64_t>(*p - '0');
    if (value > (UINT64_MAX - digit) / 10) return std::nullopt;
    value = value * 10 + digit;
  }
  return value;
}

}  // namespace

SystemdNotifier::SystemdNotifier(
    const std::string& socket,
    std::optional<std::chrono::microseconds> watchdog)
    : socket_(socket), watchdog_(watchdog) {
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  const bool abstract = !socket.empty() && socket[0] == '@';
  if (socket.empty() || (socket[0] != '/' && !abstract)) {
    error_ = "NOTIFY_SOCKET must be an absolute path or start with '@', got '" +
             socket + "'";
    return;
  }
  if (socket.size() > sizeof(addr.sun_path) - (abstract ? 0 : 1) ||
      socket.size() < 2) {
    error_ =
        "NOTIFY_SOCKET '" + socket + "' does not fit a unix socket address";
    return;
  }
  std::memcpy(addr.sun_path, socket.data(), socket.size());
  if (abstract) addr.sun_path[0] = '\0';
  // A path's address ends at its NUL; an abstract name is exactly its bytes.
  const size_t length =
      offsetof(sockaddr_un, sun_path) + socket.size() + (abstract ? 0 : 1);
  address_.assign(reinterpret_cast<const char*>(&addr), length);
  fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0)
    error_ =
        std::string("cannot open a notify socket: ") + std::strerror(errno);
}

SystemdNotifier::~SystemdNotifier() {
  if (fd_ >= 0) ::close(fd_);
}

std::unique_ptr<SystemdNotifier> SystemdNotifier::FromEnvironment() {
  const char* socket = std::getenv("NOTIFY_SOCKET");
  if (socket == nullptr || *socket == '\0')
    return std::make_unique<SystemdNotifier>();
  std::optional<std::chrono::microseconds> watchdog;
  std::string watchdog_error;
  if (const char* usec = std::getenv("WATCHDOG_USEC"); usec != nullptr) {
    const std::optional<uint64_t> value = ParseUnsigned(usec);
    const std::optional<uint64_t> pid =
        ParseUnsigned(std::getenv("WATCHDOG_PID"));
    const bool for_us = std::getenv("WATCHDOG_PID") == nullptr ||
                        (pid && *pid == static_cast<uint64_t>(getpid()));
    if (!value || *value == 0 || *value > uint64_t{INT64_MAX}) {
      watchdog_error = std::string(
                           "WATCHDOG_USEC must be a positive number of "
                           "microseconds, got '") +
                       usec + "'";
    } else if (for_us) {
      watchdog = std::chrono::microseconds(static_cast<int64_t>(*value));
    }
  }
  auto notifier = std::make_unique<SystemdNotifier>(socket, watchdog);
  if (notifier->error_.empty()) notifier->error_ = watchdog_error;
  return notifier;
}

engine::Status SystemdNotifier::Notify(std::string_view state) const {
  if (fd_ < 0) return {};
  const ssize_t sent =
      ::sendto(fd_, state.data(), state.size(), MSG_NOSIGNAL,
               reinterpret_cast<const sockaddr*>(address_.data()),
               static_cast<socklen_t>(address_.size()));
  if (sent < 0) {
    return engine::Unavailable("cannot notify systemd at " + socket_ + ": " +
                               std::strerror(errno));
  }
  return {};
}

WatchdogFeeder::WatchdogFeeder(const SystemdNotifier& notifier,
                               std::string name, Heartbeat heartbeat,
                               std::chrono::microseconds interval,
                               std::function<void()> nudge)
    : notifier_(notifier),
      name_(std::move(name)),
      heartbeat_(std::move(heartbeat)),
      interval_(interval),
      nudge_(std::move(nudge)),
      last_(heartbeat_()) {}

WatchdogFeeder::~WatchdogFeeder() { Stop(); }

void WatchdogFeeder::Start() {
  if (thread_.joinable()) return;
  if (nudge_) nudge_();
  thread_ = std::jthread([this](std::stop_token stop) {
    while (true) {
      {
        MutexLock lock(mu_);
        // Returns early only when a stop is requested.
        lock.WaitFor(wake_, stop, interval_, [] { return false; });
      }
      if (stop.stop_requested()) break;
      Check();
    }
  });
}

void WatchdogFeeder::Stop() {
  if (!thread_.joinable()) return;
  thread_.request_stop();
  thread_.join();
}

bool WatchdogFeeder::Check() {
  const uint64_t now = heartbeat_();
  bool moved = false;
  bool changed = false;
  {
    MutexLock lock(mu_);
    moved = now != last_;
    last_ = now;
    changed = moved == stalled_;
    stalled_ = !moved;
    if (moved) ++pings_;
  }
  if (moved) {
    if (engine::Status s = notifier_.Notify(
            changed ? "WATCHDOG=1\nSTATUS=serving" : "WATCHDOG=1");
        !s) {
      LTNAV_LOG(kWarn, "systemd") << s.error().message;
    }
    if (changed) {
      LTNAV_LOG(kInfo, "systemd") << "the " << name_ << " beats again";
    }
  } else if (changed) {
    LTNAV_LOG(kError, "systemd")
        << "the " << name_
        << " stopped: no watchdog ping; systemd restarts the service "
           "when its watchdog timeout passes";
    (void)notifier_.Notify("STATUS=" + name_ + " stalled");
  }
  if (nudge_) nudge_();
  return moved;
}

uint64_t WatchdogFeeder::pings() const {
  MutexLock lock(mu_);
  return pings_;
}

WatchdogFeeder::Heartbeat LoopHeartbeat(const runtime::RobotLoop& loop) {
  return [&loop] {
    const runtime::LoopStatus s = loop.status();
    return s.frames + s.frame_timeouts + s.camera_errors;
  };
}

std::chrono::microseconds WatchdogPingInterval(
    std::chrono::microseconds timeout) {
  return std::max(timeout / 2, std::chrono::microseconds(1));
}

ServeNotifications::ServeNotifications(const runtime::RobotLoop* loop,
                                       PostToIo post_to_io)
    : notifier_(SystemdNotifier::FromEnvironment()),
      loop_(loop),
      post_to_io_(std::move(post_to_io)) {}

ServeNotifications::~ServeNotifications() {
  if (feeder_) feeder_->Stop();
}

void ServeNotifications::Ready(const std::string& status) {
  if (!notifier_->error().empty()) {
    LTNAV_LOG(kWarn, "systemd") << notifier_->error();
  }
  if (!notifier_->enabled()) return;
  if (engine::Status s = notifier_->Notify("READY=1\nSTATUS=" + status); !s) {
    LTNAV_LOG(kWarn, "systemd")
        << s.error().message << "; no watchdog pings either";
    return;
  }
  const std::optional<std::chrono::microseconds> timeout =
      notifier_->watchdog_timeout();
  if (!timeout) {
    LTNAV_LOG(kInfo, "systemd")
        << "ready (notified " << notifier_->socket() << ")";
    return;
  }
  const std::chrono::microseconds interval = WatchdogPingInterval(*timeout);
  if (loop_ != nullptr) {
    feeder_ = std::make_unique<WatchdogFeeder>(*notifier_, "robot loop",
                                               LoopHeartbeat(*loop_), interval);
  } else {
    // The io thread's heartbeat: a tick it runs between requests.
    auto ticks = std::make_shared<std::atomic<uint64_t>>(0);
    feeder_ = std::make_unique<WatchdogFeeder>(
        *notifier_, "server io thread", [ticks] { return ticks->load(); },
        interval,
        [ticks, post = post_to_io_] {
          post([ticks] { ticks->fetch_add(1); });
        });
  }
  feeder_->Start();
  LTNAV_LOG(kInfo, "systemd")
      << "ready; watchdog " << timeout->count() / 1000 << " ms, pinged every "
      << interval.count() / 1000 << " ms while the "
      << (loop_ != nullptr ? "robot loop" : "server io thread") << " beats";
}

void ServeNotifications::Stopping() {
  if (feeder_) feeder_->Stop();
  if (!notifier_->enabled()) return;
  if (engine::Status s = notifier_->Notify(
          "STOPPING=1\nSTATUS=stopping: the robot to zero velocity");
      !s) {
    LTNAV_LOG(kWarn, "systemd") << s.error().message;
  }
}

}  // namespace ltnav::server
