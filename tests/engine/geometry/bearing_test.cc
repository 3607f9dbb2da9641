#include "engine/geometry/bearing.h"

#include <gtest/gtest.h>

#include <cmath>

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

TEST(Bearing, AzElRoundTripAcrossTheSeam) {
  for (const double a : {kPi - 1e-9, -kPi, -kPi + 1e-9}) {
    const AzEl back = AzElFromBearing(BearingFromAzEl(a, 0.2));
    EXPECT_NEAR(AngleDiff(back.azimuth_rad, a), 0.0, kTolRad) << a;
    EXPECT_GE(back.azimuth_rad, -kPi);
    EXPECT_LT(back.azimuth_rad, kPi);
  }
}

TEST(Bearing, PolesHaveZeroAzimuth) {
  const AzEl up = AzElFromBearing(Eigen::Vector3d::UnitZ());
  const AzEl down = AzElFromBearing(-Eigen::Vector3d::UnitZ());

  EXPECT_EQ(up.azimuth_rad, 0.0);
  EXPECT_NEAR(up.elevation_rad, kPi / 2, kTolRad);
  EXPECT_EQ(down.azimuth_rad, 0.0);
  EXPECT_NEAR(down.elevation_rad, -kPi / 2, kTolRad);
}

TEST(Bearing, AzElIsScaleInvariant) {
  const AzEl unit = AzElFromBearing(Eigen::Vector3d(1, -2, 0.5).normalized());
  const AzEl scaled = AzElFromBearing(Eigen::Vector3d(10, -20, 5));

  EXPECT_NEAR(unit.azimuth_rad, scaled.azimuth_rad, kTolRad);
  EXPECT_NEAR(unit.elevation_rad, scaled.elevation_rad, kTolRad);
}

TEST(Bearing, AngleBetweenIsAccurateNearZeroAndPi) {
  const Eigen::Vector3d a = BearingFromAzEl(0.3, 0.1);

  EXPECT_NEAR(AngleBetween(a, BearingFromAzEl(0.3 + 1e-9, 0.1)),
              1e-9 * std::cos(0.1), 1e-15);
  EXPECT_NEAR(AngleBetween(a, -a), kPi, kTolRad);
  EXPECT_NEAR(AngleBetween(Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY()),
              kPi / 2, kTolRad);
}

TEST(Bearing, HeadingVectorFollowsEquation8) {
  const Eigen::Vector3d h = HeadingVector(AzEl{kPi / 2, kPi / 6});

  EXPECT_NEAR(h.x(), 0.0, kTolRad);
  EXPECT_NEAR(h.y(), 1.0, kTolRad);
  EXPECT_NEAR(h.z(), 0.5, kTolRad);
}

TEST(Bearing, MedianHeadingTakesAzimuthAndElevationSeparately) {
  const AzEl median = MedianHeading({{DegToRad(178), DegToRad(2)},
                                     {DegToRad(-178), DegToRad(-1)},
                                     {DegToRad(179), DegToRad(1)},
                                     {DegToRad(90), DegToRad(40)},
                                     {DegToRad(-179), DegToRad(0)}});

  EXPECT_NEAR(AngleDiff(median.azimuth_rad, DegToRad(179)), 0.0, kTolRad);
  EXPECT_NEAR(median.elevation_rad, DegToRad(1), kTolRad);
}

}  // namespace
}  // namespace ltnav::engine
