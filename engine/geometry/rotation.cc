#include "engine/geometry/rotation.h"

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>

#include "engine/common/check.h"

namespace ltnav::engine {

Eigen::Matrix3d RotationFromAxisAngle(const Eigen::Vector3d& axis,
                                      double angle_rad) {
  const double norm = axis.norm();
  LTNAV_CHECK(norm > 0.0) << "rotation about a zero axis";
  return Eigen::AngleAxisd(angle_rad, axis / norm).toRotationMatrix();
}

Eigen::Matrix3d RotationFromRollPitchYaw(double roll_rad, double pitch_rad,
                                         double yaw_rad) {
  return (Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(pitch_rad, Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(roll_rad, Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

double RotationAngle(const Eigen::Matrix3d& rotation) {
  // sin θ from the skew part, cos θ from the trace: atan2 stays accurate at
  // both ends where acos of the trace alone loses half the digits.
  const Eigen::Vector3d skew(rotation(2, 1) - rotation(1, 2),
                             rotation(0, 2) - rotation(2, 0),
                             rotation(1, 0) - rotation(0, 1));
  const double sin_theta = 0.5 * skew.norm();
  const double cos_theta = 0.5 * (rotation.trace() - 1.0);
  return std::atan2(sin_theta, std::clamp(cos_theta, -1.0, 1.0));
}

double RotationDistance(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b) {
  return RotationAngle(a.transpose() * b);
}

bool IsRotation(const Eigen::Matrix3d& m, double tol) {
  const double orthonormal_error =
      (m.transpose() * m - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff();
  return orthonormal_error <= tol && std::abs(m.determinant() - 1.0) <= tol;
}

namespace {

// det(H) / max|H_ij|³ below this: H is close to singular or a reflection,
// where the polar factor is ill-conditioned or not the answer (it would be
// a reflection); the SVD handles those.
constexpr double kMinRelativeDeterminant = 1e-6;
// Newton steps that polish the polar factor from the eigen decomposition:
// each squares the error (1e-3 → 1e-6 → 1e-12 → machine precision).
constexpr int kPolishSteps = 3;

// The SVD form (Kabsch with the reflection fix): any H.
Eigen::Matrix3d RotationFromCrossCovarianceBySvd(const Eigen::Matrix3d& h) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(
      h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d& u = svd.matrixU();
  const Eigen::Matrix3d& v = svd.matrixV();
  Eigen::Vector3d d(1.0, 1.0, (u * v.transpose()).determinant() < 0 ? -1 : 1);
  return u * d.asDiagonal() * v.transpose();
}

}  // namespace

Eigen::Matrix3d RotationFromCrossCovariance(const Eigen::Matrix3d& h) {
  // With det H > 0 the answer is the polar factor H (HᵀH)^-½ = U Vᵀ. The
  // closed-form eigen decomposition of the symmetric HᵀH gives it about
  // three times faster than an iterative SVD (the rotation fits of the Z∞
  // estimator call this a dozen times per estimate); a few Newton steps
  // R ← (R + R⁻ᵀ) / 2 then remove the rounding of that closed form.
  const double scale = h.cwiseAbs().maxCoeff();
  if (!(scale > 0.0) || !std::isfinite(scale)) {
    return RotationFromCrossCovarianceBySvd(h);
  }
  const Eigen::Matrix3d x = h / scale;
  if (!(x.determinant() > kMinRelativeDeterminant)) {
    return RotationFromCrossCovarianceBySvd(h);
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen;
  eigen.computeDirect(x.transpose() * x);
  const Eigen::Vector3d inverse_singular =
      eigen.eigenvalues().cwiseMax(0.0).cwiseSqrt().cwiseInverse();
  const Eigen::Matrix3d& v = eigen.eigenvectors();
  Eigen::Matrix3d r = x * v * inverse_singular.asDiagonal() * v.transpose();
  for (int step = 0; step < kPolishSteps; ++step) {
    // R⁻ᵀ is the cofactor matrix over the determinant.
    Eigen::Matrix3d cofactor;
    cofactor.col(0) = r.col(1).cross(r.col(2));
    cofactor.col(1) = r.col(2).cross(r.col(0));
    cofactor.col(2) = r.col(0).cross(r.col(1));
    r = 0.5 * (r + cofactor / r.col(0).dot(cofactor.col(0)));
  }
  if (!r.allFinite()) return RotationFromCrossCovarianceBySvd(h);
  return r;
}

}  // namespace ltnav::engine
