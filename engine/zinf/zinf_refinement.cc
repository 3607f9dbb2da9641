#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <vector>

#include "engine/zinf/zinf_estimator.h"
#include "engine/zinf/zinf_estimator_internal.h"

// Stage 3 of ZinfEstimator (beyond the paper): Gauss-Newton on rotation and
// homing direction together, on all inliers.

namespace ltnav::engine {

using zinf_detail::kTinyNorm;

namespace {

// Gauss-Newton stops when a step is below this fraction of the noise.
constexpr double kConvergedFraction = 1e-3;

}  // namespace

void ZinfEstimator::RefineJointly(Eigen::Matrix3d& rotation, Eigen::Vector3d& t,
                                  const std::vector<int>& points) const {
  // Gauss-Newton on R (left increment ω) and t (2-D increment in its
  // tangent plane). Every landmark lies, within noise, on the arc of its
  // epipolar circle from l towards t (parallax p ≥ 0 of unknown size). The
  // residual across the circle is the Sampson-normalised m_iᵀt; along the
  // circle a landmark that moved away from t is off by that much (p would
  // have to be negative), one that moved towards t is explained by p.
  // Cauchy weights keep a stray wrong match from dragging the fit.
  const double c2 = options_.translation_threshold_sigmas *
                    options_.translation_threshold_sigmas;
  for (int iteration = 0; iteration < options_.joint_refinement_iterations;
       ++iteration) {
    const Eigen::Vector3d b1 = t.unitOrthogonal();
    const Eigen::Vector3d b2 = t.cross(b1);
    // Normal equations, accumulated by hand: the Jacobian row across the
    // circle is [ω: d × (l × t), t: b1ᵀm, b2ᵀm], along it [d × towards, 0, 0];
    // only the upper triangle of the 5×5 is summed. This loop is the
    // estimator's hottest.
    double h[5][5] = {};
    double g[5] = {};
    // The first step starts from the rotation Derotate applied: its R l'_i
    // and m_i are at hand.
    const bool derotated = iteration == 0;
    for (const int i : points) {
      const Eigen::Vector3d& l = reference_[i];
      const Eigen::Vector3d d =
          derotated ? derotated_[i] : Eigen::Vector3d(rotation * current_[i]);
      const Eigen::Vector3d l_x_t = l.cross(t);
      const double across2 = l_x_t.squaredNorm();
      if (across2 < kTinyNorm) continue;  // at the epipole: no direction
      const double dt = d.dot(t);
      const double s2 = std::max(across2 + 1.0 - dt * dt, kTinyNorm);
      const double e = d.dot(l_x_t);  // = m_iᵀt
      const double info = 1.0 / (noise2_ * s2);
      const double w = weight_[i] * info / (1.0 + e * e * info / c2);
      const Eigen::Vector3d m = derotated ? moment_[i] : d.cross(l);
      const Eigen::Vector3d jw = d.cross(l_x_t);
      const double j[5] = {jw.x(), jw.y(), jw.z(), b1.dot(m), b2.dot(m)};
      for (int r = 0; r < 5; ++r) {
        const double wj = w * j[r];
        g[r] += wj * e;
        for (int c = r; c < 5; ++c) h[r][c] += wj * j[c];
      }
      // Along the circle, towards t: the unit tangent at l.
      const double lt = l.dot(t);
      const Eigen::Vector3d towards = (t - lt * l) / std::sqrt(across2);
      const double along = (d - l).dot(towards);
      if (along < 0.0) {
        const double info_along = 1.0 / (2.0 * noise2_);
        const double wa =
            weight_[i] * info_along / (1.0 + along * along * info_along / c2);
        const Eigen::Vector3d ja = d.cross(towards);
        for (int r = 0; r < 3; ++r) {
          const double wj = wa * ja(r);
          g[r] += wj * along;
          for (int c = r; c < 3; ++c) h[r][c] += wj * ja(c);
        }
      }
    }
    Eigen::Matrix<double, 5, 5> normal;
    Eigen::Matrix<double, 5, 1> gradient;
    for (int r = 0; r < 5; ++r) {
      gradient(r) = g[r];
      for (int c = r; c < 5; ++c) normal(r, c) = normal(c, r) = h[r][c];
    }
    const Eigen::Matrix<double, 5, 1> step = normal.ldlt().solve(-gradient);
    if (!step.allFinite()) return;
    const Eigen::Vector3d omega = step.head<3>();
    const double angle = omega.norm();
    if (angle > 0.0) {
      rotation =
          Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix() * rotation;
    }
    t = (t + step(3) * b1 + step(4) * b2).normalized();
    const double converged = kConvergedFraction * options_.bearing_noise_rad;
    if (angle < converged && std::hypot(step(3), step(4)) < converged) {
      return;
    }
  }
}
}  // namespace ltnav::engine
