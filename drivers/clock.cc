#include "drivers/clock.h"

#include <chrono>

#include "engine/common/check.h"

namespace ltnav::drivers {
namespace {

int64_t SteadyNanoseconds() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

SteadyClock::SteadyClock() : origin_ns_(SteadyNanoseconds()) {}

engine::Timestamp SteadyClock::Now() const {
  return engine::Timestamp(engine::Duration(SteadyNanoseconds() - origin_ns_));
}

engine::Timestamp ManualClock::Now() const {
  return engine::Timestamp(engine::Duration(now_ns_.load()));
}

void ManualClock::Advance(engine::Duration step) {
  LTNAV_CHECK(step.count() >= 0) << "clock step " << step.count() << " ns";
  now_ns_.fetch_add(step.count());
}

}  // namespace ltnav::drivers
