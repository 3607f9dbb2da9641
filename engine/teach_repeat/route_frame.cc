#include "engine/teach_repeat/route_frame.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <cmath>

#include "engine/common/validate.h"
#include "engine/geometry/rotation.h"

namespace ltnav::engine {

Eigen::Matrix3d RotationAboutVertical(double yaw_rad) {
  return RotationFromAxisAngle(Eigen::Vector3d::UnitZ(), yaw_rad);
}

double YawOfRotation(const Eigen::Matrix3d& r) {
  return std::atan2(r(1, 0), r(0, 0));
}

bool RefineGroundMotion(const std::vector<BearingMatch>& matches,
                        const std::vector<int>& points, double noise_rad,
                        double cauchy_sigmas, int max_iterations,
                        Eigen::Matrix3d& rotation, Eigen::Vector3d& t,
                        double& yaw_variance_rad2) {
  if (points.size() < 3) return false;
  const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
  Eigen::Matrix3d r = RotationAboutVertical(YawOfRotation(rotation));
  Eigen::Vector3d tt(t.x(), t.y(), 0.0);
  if (tt.norm() < 1e-9) return false;
  tt.normalize();
  const double noise2 = noise_rad * noise_rad;
  const double c2 = cauchy_sigmas * cauchy_sigmas;
  Eigen::Matrix2d h = Eigen::Matrix2d::Zero();
  for (int iteration = 0; iteration < max_iterations; ++iteration) {
    h.setZero();
    Eigen::Vector2d g = Eigen::Vector2d::Zero();
    const Eigen::Vector3d dt_dalpha = z.cross(tt);
    for (int i : points) {
      const Eigen::Vector3d& a = matches[i].bearing_in_reference;
      const Eigen::Vector3d d = r * matches[i].bearing_in_current;
      const Eigen::Vector3d a_x_t = a.cross(tt);
      const double e = d.dot(a_x_t);
      const Eigen::Vector3d grad_d = a_x_t - a_x_t.dot(d) * d;
      const Eigen::Vector3d t_x_d = tt.cross(d);
      const Eigen::Vector3d grad_a = t_x_d - t_x_d.dot(a) * a;
      const double s2 = noise2 * (grad_d.squaredNorm() + grad_a.squaredNorm());
      if (s2 < 1e-18) continue;
      const double info = 1.0 / s2;
      const double w = matches[i].weight * info / (1.0 + e * e * info / c2);
      const Eigen::Vector2d j(d.cross(a_x_t).dot(z), d.dot(a.cross(dt_dalpha)));
      h += w * j * j.transpose();
      g += w * j * e;
    }
    if (!(h.determinant() > 1e-12 * (1.0 + h.squaredNorm()))) return false;
    const Eigen::Vector2d step = h.ldlt().solve(-g);
    if (!step.allFinite()) return false;
    r = RotationAboutVertical(step(0)) * r;
    tt = RotationAboutVertical(step(1)) * tt;
    if (std::abs(step(0)) < 1e-7 && std::abs(step(1)) < 1e-7) break;
  }
  rotation = r;
  t = tt;
  yaw_variance_rad2 = h.inverse()(0, 0);
  return true;
}

Status OdometryYawModel::Validate() const {
  return FirstError({
      RequireNonNegative("bias_per_m", bias_per_m),
      RequireNonNegative("bias_per_rad", bias_per_rad),
      RequirePositive("noise_per_sqrt_m", noise_per_sqrt_m),
      RequireNonNegative("noise_per_sqrt_rad", noise_per_sqrt_rad),
  });
}

OdometryYawFusion::OdometryYawFusion(const OdometryYawModel& model,
                                     double gate_sigmas)
    : model_(model), gate_sigmas_(gate_sigmas) {
  bias_covariance_ = Eigen::Vector2d(model.bias_per_m * model.bias_per_m,
                                     model.bias_per_rad * model.bias_per_rad)
                         .asDiagonal();
}

void OdometryYawFusion::StartStretch() {
  driven_m_ = turned_rad_ = path_m_ = turned_abs_rad_ = 0.0;
}

void OdometryYawFusion::AddWheels(double driven_m, double turned_rad) {
  driven_m_ += driven_m;
  turned_rad_ += turned_rad;
  path_m_ += std::abs(driven_m);
  turned_abs_rad_ += std::abs(turned_rad);
}

OdometryYawFusion::Increment OdometryYawFusion::Wheels() const {
  const Eigen::Vector2d h(driven_m_, turned_rad_);
  const double noise =
      model_.noise_per_sqrt_m * model_.noise_per_sqrt_m * path_m_ +
      model_.noise_per_sqrt_rad * model_.noise_per_sqrt_rad * turned_abs_rad_;
  // A floor: a stretch of no travel still has encoder quantisation.
  constexpr double kFloorRad2 = 1e-10;
  return {turned_rad_ - h.dot(bias_),
          h.dot(bias_covariance_ * h) + noise + kFloorRad2};
}

OdometryYawFusion::Increment OdometryYawFusion::Fuse(const Increment& vision,
                                                     bool* vision_used) const {
  const Increment wheels = Wheels();
  const double difference = std::remainder(vision.yaw_rad - wheels.yaw_rad,
                                           2.0 * 3.14159265358979323846);
  const double combined = vision.variance_rad2 + wheels.variance_rad2;
  if (difference * difference > gate_sigmas_ * gate_sigmas_ * combined) {
    *vision_used = false;
    return wheels;
  }
  *vision_used = true;
  const double w = wheels.variance_rad2 / combined;  // vision's weight
  return {wheels.yaw_rad + w * difference,
          vision.variance_rad2 * wheels.variance_rad2 / combined};
}

void OdometryYawFusion::LearnBias(const Increment& vision) {
  const Eigen::Vector2d h(driven_m_, turned_rad_);
  const Increment wheels = Wheels();
  const double difference = std::remainder(wheels.yaw_rad - vision.yaw_rad,
                                           2.0 * 3.14159265358979323846);
  const double combined = vision.variance_rad2 + wheels.variance_rad2;
  if (difference * difference <= gate_sigmas_ * gate_sigmas_ * combined) {
    // z = wheels' raw turn − vision = hᵀ bias + noise; the innovation is
    // the corrected difference.
    const double r = combined - h.dot(bias_covariance_ * h);
    const Eigen::Vector2d ph = bias_covariance_ * h;
    const double s = h.dot(ph) + r;
    if (s > 0.0) {
      const Eigen::Vector2d k = ph / s;
      bias_ += k * difference;
      bias_covariance_ -= k * ph.transpose();
      bias_covariance_ =
          0.5 * (bias_covariance_ + bias_covariance_.transpose());
    }
  }
  StartStretch();
}

}  // namespace ltnav::engine
