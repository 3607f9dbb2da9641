#pragma once

// Rotation helpers. A rotation is an Eigen::Matrix3d named `a_from_b` (it
// maps vectors in frame b into frame a, engine/README.md).

#include <Eigen/Core>

namespace ltnav::engine {

// Rotation about `axis` (any non-zero vector, normalised first) by
// `angle_rad`, right-handed.
Eigen::Matrix3d RotationFromAxisAngle(const Eigen::Vector3d& axis,
                                      double angle_rad);

// R = Rz(yaw) · Ry(pitch) · Rx(roll) (REP-103: roll about x, pitch about y,
// yaw about z, applied in that order to a vector).
Eigen::Matrix3d RotationFromRollPitchYaw(double roll_rad, double pitch_rad,
                                         double yaw_rad);

// The rotation angle in [0, π] of a rotation matrix, accurate near 0 and π.
double RotationAngle(const Eigen::Matrix3d& rotation);

// The angle of aᵀ·b: the angular distance
// between two rotations in [0, π].
double RotationDistance(const Eigen::Matrix3d& a, const Eigen::Matrix3d& b);

// True when `m` is orthonormal with determinant +1 to `tol` (max abs entry
// of mᵀm − I, and |det − 1|).
bool IsRotation(const Eigen::Matrix3d& m, double tol);

// The rotation R that maximises Σ w_i to_iᵀ R from_i given the weighted
// cross-covariance H = Σ w_i to_i from_iᵀ (Kabsch / orthogonal Procrustes,
// with the reflection fix). A rank-deficient H (fewer than two independent
// directions) has no unique answer; the one returned is still a rotation.
Eigen::Matrix3d RotationFromCrossCovariance(const Eigen::Matrix3d& h);

}  // namespace ltnav::engine
