#pragma once

// Clocks for drivers and the server (drivers/README.md). The engine never reads
// a clock; drivers stamp observations with the Clock they were given, so tests
// and simulations inject a ManualClock and run faster than real time.

#include <atomic>
#include <memory>

#include "engine/common/time.h"

namespace ltnav::drivers {

// Thread-safe: Now() may be called from any thread.
class Clock {
 public:
  virtual ~Clock() = default;
  virtual engine::Timestamp Now() const = 0;
};

// Monotonic wall time (std::chrono::steady_clock), epoch at construction.
class SteadyClock final : public Clock {
 public:
  SteadyClock();
  engine::Timestamp Now() const override;

 private:
  int64_t origin_ns_;
};

// Time that moves only when told to: simulations and tests. Thread-safe.
class ManualClock final : public Clock {
 public:
  explicit ManualClock(engine::Timestamp start = engine::Timestamp{})
      : now_ns_(start.time_since_epoch().count()) {}
  engine::Timestamp Now() const override;
  // Moves time forward; `step` must not be negative (a bug otherwise).
  void Advance(engine::Duration step);

 private:
  std::atomic<int64_t> now_ns_;
};

}  // namespace ltnav::drivers
