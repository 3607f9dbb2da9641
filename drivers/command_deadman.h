#pragma once

// The velocity deadman every robot base applies (drivers/README.md): a
// requested velocity holds only while it is renewed within the timeout; an
// emergency stop latches zero until released, and a request from before the
// e-stop never resumes after it. Plain state, no clock of its own: the
// driver passes the time. Thread-compatible: drivers guard it with their lock.

#include <chrono>
#include <cmath>
#include <cstdint>

namespace ltnav::drivers {

class CommandDeadman {
 public:
  using Time = std::chrono::steady_clock::time_point;

  explicit CommandDeadman(std::chrono::milliseconds timeout)
      : timeout_(timeout) {}

  // A new request at `now`; a non-finite value requests zero.
  void Request(double linear_mps, double angular_radps, Time now) {
    if (!std::isfinite(linear_mps) || !std::isfinite(angular_radps)) {
      linear_mps = angular_radps = 0.0;
    }
    linear_mps_ = linear_mps;
    angular_radps_ = angular_radps;
    stamp_ = now;
    expired_ = false;
  }

  // Forgets the request (zero until the next Request()), latch unchanged:
  // after a fault of the link nothing from before it resumes.
  void Clear() { linear_mps_ = angular_radps_ = 0.0; }

  void Latch() { latched_ = true; }
  void Release() {
    latched_ = false;
    linear_mps_ = angular_radps_ = 0.0;  // nothing from before resumes
  }
  bool latched() const { return latched_; }

  struct Command {
    double linear_mps = 0.0;
    double angular_radps = 0.0;
  };

  // What to send at `now`: the request while fresh, else zero. Counts each
  // request that ran out once (timeouts()).
  Command Current(Time now) {
    if (latched_) return {};
    if (stamp_ != Time{} && now - stamp_ <= timeout_)
      return {linear_mps_, angular_radps_};
    if (stamp_ != Time{} && !expired_) {
      expired_ = true;
      ++timeouts_;
    }
    return {};
  }
  uint64_t timeouts() const { return timeouts_; }

 private:
  const std::chrono::milliseconds timeout_;
  double linear_mps_ = 0.0;
  double angular_radps_ = 0.0;
  Time stamp_{};
  bool expired_ = false;
  bool latched_ = false;
  uint64_t timeouts_ = 0;
};

}  // namespace ltnav::drivers
