#include "engine/ltmap/similarity.h"

#include <gtest/gtest.h>

#include <vector>

#include "engine/common/angles.h"

namespace ltnav::engine {
namespace {

constexpr double kTol = 1e-12;

TEST(PseudoHuber, QuadraticForSmallLinearForLargeResiduals) {
  const double b = 0.01;

  EXPECT_NEAR(PseudoHuber(1e-4, b), 1e-8, 1e-12);  // ≈ x² when x ≪ b
  // Slope 2b far out: f(x + 1) − f(x) → 2b.
  EXPECT_NEAR(PseudoHuber(101.0, b) - PseudoHuber(100.0, b), 2 * b, 1e-6);
  EXPECT_EQ(PseudoHuber(0.0, b), 0.0);
  EXPECT_EQ(PseudoHuber(-0.3, b), PseudoHuber(0.3, b));
}

TEST(DeltaT, ZeroForIdenticalBearingsAndGrowsWithParallax) {
  const std::vector<Bearing> reference = {BearingFromAzEl(0.1, 0.0),
                                          BearingFromAzEl(2.0, 0.3)};
  const std::vector<Bearing> near = {BearingFromAzEl(0.11, 0.0),
                                     BearingFromAzEl(2.01, 0.3)};
  const std::vector<Bearing> far = {BearingFromAzEl(0.3, 0.0),
                                    BearingFromAzEl(2.2, 0.3)};

  EXPECT_NEAR(*DeltaT(reference, reference, 0.1), 0.0, kTol);
  EXPECT_GT(*DeltaT(reference, near, 0.1), 0.0);
  EXPECT_GT(*DeltaT(reference, far, 0.1), *DeltaT(reference, near, 0.1));
}

TEST(DeltaT, MatchesEquationOneByHand) {
  // One landmark turned by θ: 1 − cos θ, then 2b²(√(1+(x/b)²) − 1).
  const double theta = 0.2;
  const double b = 0.05;
  const std::vector<Bearing> a = {BearingFromAzEl(0.0, 0.0)};
  const std::vector<Bearing> c = {BearingFromAzEl(theta, 0.0)};
  const double x = 1.0 - std::cos(theta);

  EXPECT_NEAR(*DeltaT(a, c, b),
              2 * b * b * (std::sqrt(1 + (x / b) * (x / b)) - 1), kTol);
}

TEST(DeltaT, RejectsMismatchedEmptyAndBadParameter) {
  const std::vector<Bearing> one = {Bearing::UnitX()};
  const std::vector<Bearing> two = {Bearing::UnitX(), Bearing::UnitY()};

  EXPECT_EQ(DeltaT(one, two, 0.1).error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(DeltaT({}, {}, 0.1).error().code, ErrorCode::kInvalidArgument);
  const Result<double> bad_b = DeltaT(one, one, -1.0);
  EXPECT_EQ(bad_b.error().pointer, "/b");
  EXPECT_NE(bad_b.error().message.find("-1"), std::string::npos);
}

}  // namespace
}  // namespace ltnav::engine
