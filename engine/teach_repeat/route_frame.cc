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

}  // namespace ltnav::engine
