#pragma once

// Time in the engine (engine/README.md): the engine never reads a clock. Every
// observation carries a Timestamp made by a driver's Clock; durations are
// std::chrono durations, never bare doubles.

#include <chrono>
#include <cstdint>

namespace ltnav::engine {

// The time base of one robot run: a monotonic clock whose epoch is the
// driver's choice (start of the process, or 0 for a simulation). Only
// differences of Timestamps from the same run are meaningful.
struct RobotTime {
  using rep = int64_t;
  using period = std::nano;
  using duration = std::chrono::nanoseconds;
  using time_point = std::chrono::time_point<RobotTime>;
  static constexpr bool is_steady = true;
};

using Timestamp = RobotTime::time_point;
using Duration = RobotTime::duration;

// Seconds as a double, for arithmetic in SI units (e.g. v = d / t).
inline double ToSeconds(Duration d) {
  return std::chrono::duration<double>(d).count();
}
inline Duration FromSeconds(double seconds) {
  return std::chrono::duration_cast<Duration>(
      std::chrono::duration<double>(seconds));
}

}  // namespace ltnav::engine
