#pragma once

// Pieces of the Teacher's route-frame estimate (teacher.h): the ground-motion
// refinement of one link's yaw, and how far the wheels' yaw can be trusted
// (the route window's optional wheels' yaw prior, route_window.h).

#include <Eigen/Core>
#include <vector>

#include "engine/common/result.h"
#include "engine/zinf/zinf_types.h"

namespace ltnav::engine {

// The rotation about the vertical by `yaw_rad`, and the yaw of a rotation.
Eigen::Matrix3d RotationAboutVertical(double yaw_rad);
double YawOfRotation(const Eigen::Matrix3d& r);

// Ground motion between two views from matched bearings: the rotation about
// the vertical and the horizontal direction of travel that make every
// landmark coplanar with the two view points (the epipolar constraint
// d · (a × t) = 0 with a the reference bearing, d the current one turned
// into the reference frame and t the travel direction), each residual
// normalised by its predicted standard deviation (Sampson) and weighted by
// Cauchy, Gauss-Newton to convergence from `rotation` and `t`. On success
// `yaw_variance_rad2` is the yaw's variance from the normal equations at the
// solution (bearing noise `noise_rad`, the travel direction marginalised).
// Returns false (inputs unchanged) when the normal equations are singular.
bool RefineGroundMotion(const std::vector<BearingMatch>& matches,
                        const std::vector<int>& points, double noise_rad,
                        double cauchy_sigmas, int max_iterations,
                        Eigen::Matrix3d& rotation, Eigen::Vector3d& t,
                        double& yaw_variance_rad2);

// How far a base's wheel odometry can be trusted for yaw. Its error over a
// stretch is a bias of the base (wheel radii that differ, an effective
// track width that differs from the nominal one: the same every stretch,
// so it adds up along the route) plus slip and encoder noise (random).
struct OdometryYawModel {
  // 1σ of the bias: yaw error per metre driven
  // (differing wheel radii; radii 0.5 % apart on a 0.33 m track: 1.2°/m)
  // and per radian turned (track width).
  double bias_per_m = 0.021;
  double bias_per_rad = 0.02;
  // 1σ of the random part: per √metre driven and per √radian turned.
  double noise_per_sqrt_m = 0.006;
  double noise_per_sqrt_rad = 0.01;

  Status Validate() const;
};

}  // namespace ltnav::engine
