#include "engine/common/angles.h"

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace ltnav::engine {
namespace {

constexpr double kAngleTolRad = 1e-12;

TEST(Angles, CircularMedianOfOddCountIsTheMiddleValue) {
  EXPECT_NEAR(CircularMedian({0.1, 0.5, 0.2}), 0.2, kAngleTolRad);
}

TEST(Angles, CircularMedianOfEvenCountAveragesTheMiddlePair) {
  EXPECT_NEAR(CircularMedian({0.1, 0.4, 0.2, 0.3}), 0.25, kAngleTolRad);
}

TEST(Angles, CircularMedianAcrossTheSeamStaysOnTheSeam) {
  // 179°, −179°, 178°: the arithmetic mean (59°) would cut through the data.
  const double median =
      CircularMedian({DegToRad(179), DegToRad(-179), DegToRad(178)});

  EXPECT_NEAR(AngleDiff(median, DegToRad(179)), 0.0, kAngleTolRad);
}

TEST(Angles, CircularMedianIgnoresAnOutlierHeading) {
  const double median = CircularMedian({3.10, 3.12, -3.13, -3.11, 2.0});

  EXPECT_NEAR(AngleDiff(median, 3.12), 0.0, kAngleTolRad);
}

TEST(Angles, CircularMedianCommutesWithRotationOfAllAngles) {
  std::mt19937_64 rng(/*seed=*/3);
  std::uniform_real_distribution<double> spread(-0.8, 0.8);
  std::vector<double> angles;
  for (int i = 0; i < 9; ++i) angles.push_back(spread(rng));
  const double base = CircularMedian(angles);

  for (double shift = -3.0; shift < 3.2; shift += 0.7) {
    std::vector<double> shifted;
    for (double a : angles) shifted.push_back(WrapToPi(a + shift));
    EXPECT_NEAR(AngleDiff(CircularMedian(shifted), base + shift), 0.0, 1e-9)
        << "shift " << shift;
  }
}

TEST(Angles, CircularMeanWrapsAroundPi) {
  EXPECT_NEAR(AngleDiff(CircularMean({3.0, -3.0}), kPi), 0.0, 1e-12);
}

TEST(AnglesDeathTest, CircularMedianOfNothingIsABug) {
  EXPECT_DEATH((void)CircularMedian({}), "circular median of no angles");
}

}  // namespace
}  // namespace ltnav::engine
