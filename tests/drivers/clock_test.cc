#include "drivers/clock.h"

#include <gtest/gtest.h>

#include <chrono>

namespace ltnav::drivers {
namespace {

using std::chrono::milliseconds;

TEST(ManualClock, MovesOnlyWhenAdvanced) {
  ManualClock clock;
  const engine::Timestamp t0 = clock.Now();

  clock.Advance(milliseconds(200));

  EXPECT_EQ(clock.Now() - t0, milliseconds(200));
  EXPECT_EQ(clock.Now() - t0, milliseconds(200));
}

TEST(ManualClockDeathTest, BackwardStepIsABug) {
  ManualClock clock;

  EXPECT_DEATH(clock.Advance(milliseconds(-1)), "clock step");
}

TEST(SteadyClock, StartsNearZeroAndNeverGoesBack) {
  SteadyClock clock;

  const engine::Timestamp a = clock.Now();
  const engine::Timestamp b = clock.Now();

  EXPECT_GE(a.time_since_epoch().count(), 0);
  EXPECT_LT(a.time_since_epoch(), std::chrono::seconds(1));
  EXPECT_LE(a, b);
}

}  // namespace
}  // namespace ltnav::drivers
