#include "drivers/command_deadman.h"

#include <gtest/gtest.h>

namespace ltnav::drivers {
namespace {

using std::chrono::milliseconds;
using Time = CommandDeadman::Time;

const Time kT0 = Time{} + std::chrono::hours(1);

TEST(CommandDeadman, HoldsARequestUntilItIsStaleThenCountsOnce) {
  CommandDeadman deadman(milliseconds(500));
  deadman.Request(0.2, 0.1, kT0);

  EXPECT_EQ(deadman.Current(kT0 + milliseconds(500)).linear_mps, 0.2);
  EXPECT_EQ(deadman.Current(kT0 + milliseconds(501)).linear_mps, 0.0);
  EXPECT_EQ(deadman.Current(kT0 + milliseconds(900)).angular_radps, 0.0);
  EXPECT_EQ(deadman.timeouts(), 1u);
}

TEST(CommandDeadman, NothingRequestedIsZeroAndNoTimeout) {
  CommandDeadman deadman(milliseconds(500));

  EXPECT_EQ(deadman.Current(kT0).linear_mps, 0.0);
  EXPECT_EQ(deadman.timeouts(), 0u);
}

TEST(CommandDeadman, NonFiniteRequestIsZero) {
  CommandDeadman deadman(milliseconds(500));
  deadman.Request(NAN, 0.3, kT0);

  const CommandDeadman::Command c = deadman.Current(kT0);
  EXPECT_EQ(c.linear_mps, 0.0);
  EXPECT_EQ(c.angular_radps, 0.0);
}

TEST(CommandDeadman, LatchHoldsZeroAndReleaseNeverResumesAnOldRequest) {
  CommandDeadman deadman(milliseconds(500));
  deadman.Request(0.3, 0.0, kT0);
  deadman.Latch();

  EXPECT_EQ(deadman.Current(kT0).linear_mps, 0.0);
  deadman.Request(0.3, 0.0, kT0);  // ignored while latched
  EXPECT_EQ(deadman.Current(kT0).linear_mps, 0.0);
  deadman.Release();
  EXPECT_EQ(deadman.Current(kT0).linear_mps, 0.0);
  deadman.Request(0.1, 0.0, kT0 + milliseconds(10));
  EXPECT_EQ(deadman.Current(kT0 + milliseconds(10)).linear_mps, 0.1);
}

}  // namespace
}  // namespace ltnav::drivers
