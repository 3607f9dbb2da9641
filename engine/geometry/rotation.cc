#include "engine/geometry/rotation.h"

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

Eigen::Matrix3d RotationFromCrossCovariance(const Eigen::Matrix3d& h) {
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(
      h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  const Eigen::Matrix3d& u = svd.matrixU();
  const Eigen::Matrix3d& v = svd.matrixV();
  Eigen::Vector3d d(1.0, 1.0, (u * v.transpose()).determinant() < 0 ? -1 : 1);
  return u * d.asDiagonal() * v.transpose();
}

}  // namespace ltnav::engine
