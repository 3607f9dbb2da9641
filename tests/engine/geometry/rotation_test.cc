#include "engine/geometry/rotation.h"

#include <gtest/gtest.h>

#include <Eigen/LU>
#include <Eigen/SVD>
#include <random>
#include <vector>

#include "engine/common/angles.h"
#include "engine/geometry/bearing.h"

namespace ltnav::engine {
namespace {

constexpr double kRotationTolRad = 1e-12;
constexpr double kOrthonormalTol = 1e-12;

TEST(Rotation, AngleIsAccurateNearZeroAndPi) {
  const Eigen::Vector3d axis(0.3, -0.4, 0.8);

  for (const double angle : {0.0, 1e-9, 0.5, kPi - 1e-7, kPi}) {
    EXPECT_NEAR(RotationAngle(RotationFromAxisAngle(axis, angle)), angle,
                kRotationTolRad)
        << angle;
  }
}

TEST(Rotation, RollPitchYawComposesAboutFixedAxes) {
  const Eigen::Matrix3d yaw = RotationFromRollPitchYaw(0, 0, kPi / 2);
  const Eigen::Matrix3d r = RotationFromRollPitchYaw(0.1, -0.2, 0.3);

  EXPECT_TRUE(
      (yaw * Eigen::Vector3d::UnitX()).isApprox(Eigen::Vector3d::UnitY()));
  EXPECT_TRUE(IsRotation(r, kOrthonormalTol));
  EXPECT_NEAR(RotationDistance(
                  r, RotationFromAxisAngle(Eigen::Vector3d::UnitZ(), 0.3) *
                         RotationFromAxisAngle(Eigen::Vector3d::UnitY(), -0.2) *
                         RotationFromAxisAngle(Eigen::Vector3d::UnitX(), 0.1)),
              0.0, kRotationTolRad);
}

TEST(Rotation, DistanceIsSymmetricAndInvariant) {
  const Eigen::Matrix3d a = RotationFromRollPitchYaw(0.2, 0.1, -2.0);
  const Eigen::Matrix3d b = RotationFromRollPitchYaw(-0.1, 0.3, 2.9);
  const Eigen::Matrix3d c = RotationFromRollPitchYaw(1.0, -0.5, 0.7);

  EXPECT_NEAR(RotationDistance(a, b), RotationDistance(b, a), kRotationTolRad);
  EXPECT_NEAR(RotationDistance(c * a, c * b), RotationDistance(a, b), 1e-12);
}

TEST(Rotation, CrossCovarianceRecoversTheRotationOfBearings) {
  std::mt19937_64 rng(/*seed=*/5);
  std::uniform_real_distribution<double> angle(-kPi, kPi);
  const Eigen::Matrix3d to_from_from = RotationFromRollPitchYaw(0.1, -0.3, 2.8);
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (int i = 0; i < 10; ++i) {
    const Bearing from = BearingFromAzEl(angle(rng), 0.4 * angle(rng));
    h += (to_from_from * from) * from.transpose();
  }

  const Eigen::Matrix3d r = RotationFromCrossCovariance(h);

  EXPECT_TRUE(IsRotation(r, kOrthonormalTol));
  EXPECT_NEAR(RotationDistance(r, to_from_from), 0.0, 1e-12);
}

TEST(Rotation, CrossCovarianceOfMirroredSetsStillGivesARotation) {
  // Three bearings and their mirror images: the best orthogonal map is a
  // reflection, which the determinant fix must turn into a rotation.
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (const Bearing& b :
       {Bearing(1, 0, 0), Bearing(0, 1, 0), Bearing(0, 0, 1)}) {
    const Bearing mirrored(b.x(), b.y(), -b.z());
    h += mirrored * b.transpose();
  }

  EXPECT_TRUE(IsRotation(RotationFromCrossCovariance(h), kOrthonormalTol));
}

// Kabsch by SVD with the reflection fix, written out here as the reference
// for the faster closed form RotationFromCrossCovariance uses.
Eigen::Matrix3d KabschBySvd(const Eigen::Matrix3d& h) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(
      h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Vector3d d(
      1.0, 1.0,
      (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1 : 1);
  return svd.matrixU() * d.asDiagonal() * svd.matrixV().transpose();
}

TEST(Rotation, CrossCovarianceAgreesWithKabschOnNoisyAndDegenerateSets) {
  // Noisy bearings over the sphere, on a horizon ring (two equal singular
  // values), nearly on it, with tiny and large rotations and any scale: the
  // closed form must give the SVD's rotation to rounding.
  std::mt19937_64 rng(/*seed=*/11);
  std::normal_distribution<double> normal(0.0, 1.0);
  for (int k = 0; k < 300; ++k) {
    const Eigen::Matrix3d truth =
        k % 2 == 0
            ? RotationFromRollPitchYaw(normal(rng), normal(rng), normal(rng))
            : RotationFromAxisAngle(Eigen::Vector3d::UnitZ(),
                                    1e-9 * normal(rng));
    const double elevation_scale = k % 3 == 0 ? 0.0 : (k % 3 == 1 ? 0.05 : 0.5);
    const double noise = k % 5 == 0 ? 0.0 : 0.01;
    const double weight = k % 7 == 0 ? 1e-6 : (k % 7 == 1 ? 1e6 : 1.0);
    Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
    for (int i = 0; i < 40; ++i) {
      const Eigen::Vector3d from =
          Eigen::Vector3d(normal(rng), normal(rng),
                          elevation_scale * normal(rng))
              .normalized();
      const Eigen::Vector3d to =
          (truth * from +
           noise * Eigen::Vector3d(normal(rng), normal(rng), normal(rng)))
              .normalized();
      h += weight * to * from.transpose();
    }

    const Eigen::Matrix3d r = RotationFromCrossCovariance(h);

    EXPECT_TRUE(IsRotation(r, kOrthonormalTol)) << "set " << k;
    EXPECT_NEAR(RotationDistance(r, KabschBySvd(h)), 0.0, 1e-11) << "set " << k;
  }
}

TEST(Rotation, CrossCovarianceOfAZeroOrRankOneSetIsStillARotation) {
  const Eigen::Vector3d b(0.6, 0.8, 0.0);
  for (const Eigen::Matrix3d& h : {Eigen::Matrix3d(Eigen::Matrix3d::Zero()),
                                   Eigen::Matrix3d(b * b.transpose())}) {
    EXPECT_TRUE(IsRotation(RotationFromCrossCovariance(h), kOrthonormalTol));
  }
  const Eigen::Matrix3d r = RotationFromCrossCovariance(b * b.transpose());
  EXPECT_NEAR((r * b - b).norm(), 0.0, 1e-12);
}

TEST(Rotation, IsRotationRejectsReflectionsAndScaling) {
  EXPECT_FALSE(IsRotation(Eigen::Vector3d(1, 1, -1).asDiagonal(), 1e-9));
  EXPECT_FALSE(IsRotation(1.01 * Eigen::Matrix3d::Identity(), 1e-9));
  EXPECT_TRUE(IsRotation(Eigen::Matrix3d::Identity(), 0.0));
}

}  // namespace
}  // namespace ltnav::engine
