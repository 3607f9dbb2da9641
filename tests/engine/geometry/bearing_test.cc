#include "engine/geometry/bearing.h"

#include <gtest/gtest.h>

#include "engine/common/angles.h"

namespace ltnav::engine {
namespace {

constexpr double kTolRad = 1e-12;

TEST(Bearing, AxesFollowRep103) {
  EXPECT_TRUE(BearingFromAzEl(0, 0).isApprox(Eigen::Vector3d::UnitX()));
  EXPECT_TRUE(BearingFromAzEl(kPi / 2, 0).isApprox(Eigen::Vector3d::UnitY()));
  EXPECT_TRUE(BearingFromAzEl(0.3, kPi / 2).isApprox(Eigen::Vector3d::UnitZ()));
}

TEST(Bearing, AzElRoundTripOverTheSphere) {
  for (double a = -3.1; a < 3.1; a += 0.37) {
    for (double e = -1.5; e < 1.5; e += 0.29) {
      const AzEl back = AzElFromBearing(BearingFromAzEl(a, e));
      EXPECT_NEAR(back.azimuth_rad, a, kTolRad);
      EXPECT_NEAR(back.elevation_rad, e, kTolRad);
    }
  }
}

TEST(Angles, WrapToPiIsHalfOpen) {
  EXPECT_NEAR(WrapToPi(3 * kPi), -kPi, kTolRad);
  EXPECT_NEAR(WrapToPi(-kPi), -kPi, kTolRad);
  EXPECT_NEAR(WrapToPi(0.5 + 4 * kPi), 0.5, 1e-9);
  EXPECT_NEAR(AngleDiff(-3.0, 3.0), 2 * kPi - 6.0, kTolRad);
}

}  // namespace
}  // namespace ltnav::engine
