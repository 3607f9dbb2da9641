#pragma once

// Pieces of the Teacher's route-frame estimate (teacher.h): the ground-motion
// refinement of one link's yaw, and the fusion of a link's yaw with the
// wheels' yaw change (OdometryYawFusion).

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
  // 1σ of the bias before it is learnt: yaw error per metre driven
  // (differing wheel radii; radii 0.5 % apart on a 0.33 m track: 1.2°/m)
  // and per radian turned (track width).
  double bias_per_m = 0.021;
  double bias_per_rad = 0.02;
  // 1σ of the random part: per √metre driven and per √radian turned.
  double noise_per_sqrt_m = 0.006;
  double noise_per_sqrt_rad = 0.01;

  Status Validate() const;
};

// The route frame's yaw from a vision link and the wheels together, per
// link: the link's yaw change (vision, its variance from the link's
// geometry times vision_variance_scale) and the wheels' yaw change since the
// same viewframe, corrected by the odometry bias learnt so far (its
// variance: the random part plus what is still unknown of the bias), each
// weighted by the inverse of its variance. A link that disagrees with the
// corrected wheels by more than gate_sigmas is left out (the wheels alone).
// At each viewframe, the difference between the wheels and the vision link
// that reached it teaches the bias (a Kalman update of the two bias terms,
// per metre and per radian). Where vision finds no link, the corrected
// wheels stand in.
class OdometryYawFusion {
 public:
  struct Increment {
    double yaw_rad = 0.0;
    double variance_rad2 = 0.0;
  };

  OdometryYawFusion(const OdometryYawModel& model, double gate_sigmas);

  // A new stretch starts (at a viewframe): the wheels' travel is counted
  // from here.
  void StartStretch();
  // The wheels' change since the previous frame: signed distance driven and
  // signed yaw.
  void AddWheels(double driven_m, double turned_rad);

  // The wheels' yaw change since the stretch start, corrected by the bias
  // learnt so far, with its variance.
  Increment Wheels() const;
  // The fused yaw change since the stretch start for a vision link
  // `vision`; `vision_used` says whether the link passed the gate.
  Increment Fuse(const Increment& vision, bool* vision_used) const;
  // The stretch ends at a viewframe reached with vision link `vision` (the
  // one Fuse was given there): the bias learns from it, then a new stretch
  // starts.
  void LearnBias(const Increment& vision);

  // The bias learnt so far: yaw error per metre and per radian turned.
  const Eigen::Vector2d& bias() const { return bias_; }

 private:
  OdometryYawModel model_;
  double gate_sigmas_;
  Eigen::Vector2d bias_ = Eigen::Vector2d::Zero();
  Eigen::Matrix2d bias_covariance_;
  double driven_m_ = 0.0;    // signed, since the stretch start
  double turned_rad_ = 0.0;  // signed
  double path_m_ = 0.0;      // |driven| summed
  double turned_abs_rad_ = 0.0;
};

}  // namespace ltnav::engine
