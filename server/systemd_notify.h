#pragma once

// systemd's service notification protocol (sd_notify(3)) without libsystemd:
// each notification is one datagram of "KEY=VALUE" lines sent to the AF_UNIX
// socket named by $NOTIFY_SOCKET (a file system path, or "@name" for the
// abstract namespace). The packaged unit (Type=notify, WatchdogSec=) waits
// for READY=1 and restarts the service when WATCHDOG=1 stops arriving within
// $WATCHDOG_USEC. Without $NOTIFY_SOCKET (a shell, a test) nothing is sent.
//
// What feeds the watchdog: a heartbeat counter of a thread that must be
// alive, sampled every half watchdog timeout. WATCHDOG=1 goes out only when
// the counter moved since the last sample — the robot loop's iterations when
// it runs, else ticks the server's io thread runs. A stalled loop (or io
// thread) stops the pings and systemd restarts the service.

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <thread>

#include "engine/common/result.h"
#include "engine/common/thread_annotations.h"

namespace ltnav::server {

namespace runtime {
class RobotLoop;
}

class SystemdNotifier {
 public:
  // Disabled: every Notify() is a successful no-op.
  SystemdNotifier() = default;
  // `socket`: "/path" or "@abstract"; `watchdog`: the timeout systemd
  // enforces (nullopt: none). An unusable socket name leaves it disabled
  // (see error()).
  SystemdNotifier(const std::string& socket,
                  std::optional<std::chrono::microseconds> watchdog);
  ~SystemdNotifier();
  SystemdNotifier(const SystemdNotifier&) = delete;
  SystemdNotifier& operator=(const SystemdNotifier&) = delete;

  // From $NOTIFY_SOCKET, $WATCHDOG_USEC and $WATCHDOG_PID (a watchdog meant
  // for another process, or a malformed value, is ignored).
  static std::unique_ptr<SystemdNotifier> FromEnvironment();

  bool enabled() const { return fd_ >= 0; }
  // Why the environment's settings were not usable; empty when they were
  // (or were absent).
  const std::string& error() const { return error_; }
  const std::string& socket() const { return socket_; }
  // The timeout within which systemd expects WATCHDOG=1; nullopt: no watchdog.
  std::optional<std::chrono::microseconds> watchdog_timeout() const {
    return watchdog_;
  }

  // Sends `state` ("READY=1\nSTATUS=serving") as one datagram. Thread-safe;
  // a no-op when disabled; kUnavailable when the send fails.
  engine::Status Notify(std::string_view state) const;

 private:
  std::string socket_;
  std::optional<std::chrono::microseconds> watchdog_;
  std::string error_;
  int fd_ = -1;
  std::string address_;  // the sockaddr_un bytes, as long as they need to be
};

// Samples a heartbeat counter every `interval` and sends WATCHDOG=1 when it
// moved since the previous sample; logs (and tells systemd in STATUS=) when
// it stops and when it moves again.
class WatchdogFeeder {
 public:
  using Heartbeat = std::function<uint64_t()>;

  // `name` says whose heartbeat it is in logs ("robot loop"). `nudge`, when
  // given, runs after each sample: it asks the watched thread to advance the
  // counter before the next one (the io thread's tick). `notifier` must
  // outlive the feeder.
  WatchdogFeeder(const SystemdNotifier& notifier, std::string name,
                 Heartbeat heartbeat, std::chrono::microseconds interval,
                 std::function<void()> nudge = {});
  ~WatchdogFeeder();  // Stop()
  WatchdogFeeder(const WatchdogFeeder&) = delete;
  WatchdogFeeder& operator=(const WatchdogFeeder&) = delete;

  // Samples on a thread of its own until Stop(). Idempotent.
  void Start();
  void Stop();

  // One sample: pings and returns true when the heartbeat moved since the
  // previous sample (or since construction, for the first). Start()'s
  // thread calls it; tests call it directly.
  bool Check() LTNAV_EXCLUDES(mu_);

  uint64_t pings() const LTNAV_EXCLUDES(mu_);

 private:
  const SystemdNotifier& notifier_;
  const std::string name_;
  const Heartbeat heartbeat_;
  const std::chrono::microseconds interval_;
  const std::function<void()> nudge_;

  mutable Mutex mu_;
  uint64_t last_ LTNAV_GUARDED_BY(mu_) = 0;
  bool stalled_ LTNAV_GUARDED_BY(mu_) = false;
  uint64_t pings_ LTNAV_GUARDED_BY(mu_) = 0;
  std::condition_variable_any wake_;  // only a stop request wakes it
  std::jthread thread_;
};

// The robot loop's heartbeat: its iterations (each one handles a frame, a
// frame timeout or a camera error, so a loop waiting on a dead camera still
// beats; one stuck inside an iteration does not). `loop` must outlive it.
WatchdogFeeder::Heartbeat LoopHeartbeat(const runtime::RobotLoop& loop);

// What `ltnav serve` tells systemd, from the environment: READY=1 (with a
// STATUS= line) once it listens, WATCHDOG=1 while the robot loop beats (the
// io thread when there is no loop), STOPPING=1 when its shutdown begins.
// Does nothing outside systemd.
class ServeNotifications {
 public:
  using PostToIo = std::function<void(std::function<void()>)>;

  // `loop` may be null (camera none): then `post_to_io` carries the io
  // thread's tick. Both must outlive this object.
  ServeNotifications(const runtime::RobotLoop* loop, PostToIo post_to_io);
  ~ServeNotifications();  // stops feeding
  ServeNotifications(const ServeNotifications&) = delete;
  ServeNotifications& operator=(const ServeNotifications&) = delete;

  void Ready(const std::string& status);
  void Stopping();

 private:
  std::unique_ptr<SystemdNotifier> notifier_;
  const runtime::RobotLoop* loop_;
  PostToIo post_to_io_;
  std::unique_ptr<WatchdogFeeder> feeder_;
};

// Half the watchdog timeout, as sd_watchdog_enabled(3) advises.
std::chrono::microseconds WatchdogPingInterval(
    std::chrono::microseconds timeout);

}  // namespace ltnav::server
