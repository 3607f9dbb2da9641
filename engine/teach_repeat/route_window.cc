#include "engine/teach_repeat/route_window.h"

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <unordered_map>
#include <utility>

#include "engine/common/angles.h"
#include "engine/common/check.h"
#include "engine/common/validate.h"

namespace ltnav::engine {
namespace {

using Matrix23 = Eigen::Matrix<double, 2, 3>;

// A landmark of the window: inverse depth from its anchor pose, and the
// poses that see it with their bearings.
struct Point {
  int anchor = 0;
  double theta = 0.0;  // azimuth in the route frame, from the anchor
  double phi = 0.0;    // elevation
  double rho = 0.0;    // 1 / distance from the anchor
  std::vector<std::pair<int, Bearing>> seen;  // pose, body bearing
};

// A tiny information on every inverse depth: a landmark seen only from
// poses at one place has none of its own.
constexpr double kRhoPrior = 1e-6;

Eigen::Matrix3d BodyFromRoute(double yaw) {
  const double c = std::cos(yaw);
  const double s = std::sin(yaw);
  Eigen::Matrix3d r;
  r << c, s, 0.0, -s, c, 0.0, 0.0, 0.0, 1.0;
  return r;
}

Eigen::Vector3d Direction(double theta, double phi) {
  return {std::cos(phi) * std::cos(theta), std::cos(phi) * std::sin(theta),
          std::sin(phi)};
}

Eigen::Vector3d Centre(const WindowPose& p) { return {p.x_m, p.y_m, 0.0}; }

// Two unit vectors spanning the plane normal to `b`.
Matrix23 TangentBasis(const Bearing& b) {
  Eigen::Vector3d e1 = b.cross(Eigen::Vector3d::UnitZ());
  if (e1.norm() < 0.1) e1 = b.cross(Eigen::Vector3d::UnitX());
  e1.normalize();
  const Eigen::Vector3d e2 = b.cross(e1);
  Matrix23 e;
  e.row(0) = e1.transpose();
  e.row(1) = e2.transpose();
  return e;
}

// The direction pose j sees point p along, unnormalised.
Eigen::Vector3d Ray(const Point& p, const std::vector<WindowPose>& poses,
                    int j) {
  Eigen::Vector3d w = Direction(p.theta, p.phi);
  if (j != p.anchor) w += p.rho * (Centre(poses[p.anchor]) - Centre(poses[j]));
  return BodyFromRoute(poses[j].yaw_rad) * w;
}

struct Costs {
  double total = 0.0;
  int inliers = 0;
};

// The robust cost of a state: Σ c² log(1 + s / c²) over observations (s the
// squared normalised residual), plus the priors' squares.
class Model {
 public:
  Model(const WindowProblem& problem, const RouteWindowOptions& options,
        std::vector<Point> points, bool gauge, double gauge_m)
      : problem_(problem),
        options_(options),
        points_(std::move(points)),
        gauge_(gauge),
        gauge_m_(gauge_m),
        c2_(options.cauchy_sigmas * options.cauchy_sigmas),
        inv_noise_(1.0 / options.bearing_noise_rad) {
    for (const Point& p : points_) {
      for (const auto& seen : p.seen)
        bases_.push_back(TangentBasis(seen.second));
    }
  }

  Costs Cost(const std::vector<WindowPose>& poses,
             const std::vector<Point>& points) const {
    Costs costs;
    size_t o = 0;
    for (const Point& p : points) {
      for (const auto& [j, b] : p.seen) {
        const Eigen::Vector3d u = Ray(p, poses, j);
        const double n = u.norm();
        if (!(n > 1e-12) || !(u.dot(b) > 0.0)) {
          costs.total += c2_ * std::log1p(1e6 / c2_);  // behind: far out
          ++o;
          continue;
        }
        const Eigen::Vector2d r = bases_[o++] * (u / n) * inv_noise_;
        const double s = r.squaredNorm();
        costs.total += c2_ * std::log1p(s / c2_);
        if (s <= c2_) ++costs.inliers;
      }
      costs.total += kRhoPrior * p.rho * p.rho;
    }
    for (size_t k = 1; k < poses.size(); ++k) {
      const std::optional<double> r = PriorResidual(poses, static_cast<int>(k));
      if (r) costs.total += *r * *r;
      const std::optional<double> y = YawResidual(poses, static_cast<int>(k));
      if (y) costs.total += *y * *y;
    }
    return costs;
  }

  // The 1σ of the wheels' yaw change into pose k, if the prior applies.
  std::optional<double> YawSd(int k) const {
    if (!options_.odometry_yaw_prior || problem_.turned_rad.empty() ||
        !problem_.turned_rad[k]) {
      return std::nullopt;
    }
    const OdometryYawModel& m = options_.odometry_yaw;
    const double d =
        problem_.driven_m[k] ? std::abs(*problem_.driven_m[k]) : 0.0;
    const double turn = std::abs(*problem_.turned_rad[k]);
    // A floor: a stretch of no travel still has encoder quantisation.
    constexpr double kFloorRad2 = 1e-8;
    const double variance = m.bias_per_m * m.bias_per_m * d * d +
                            m.bias_per_rad * m.bias_per_rad * turn * turn +
                            m.noise_per_sqrt_m * m.noise_per_sqrt_m * d +
                            m.noise_per_sqrt_rad * m.noise_per_sqrt_rad * turn +
                            kFloorRad2;
    return options_.odometry_yaw_sd_scale * std::sqrt(variance);
  }

  // The normalised residual of the wheels' yaw prior into pose k, if any.
  std::optional<double> YawResidual(const std::vector<WindowPose>& poses,
                                    int k) const {
    const std::optional<double> sd = YawSd(k);
    if (!sd) return std::nullopt;
    const double turned = poses[k].yaw_rad - poses[k - 1].yaw_rad;
    return AngleDiff(turned, *problem_.turned_rad[k]) / *sd;
  }

  // The normalised residual of the baseline prior into pose k, if any.
  std::optional<double> PriorResidual(const std::vector<WindowPose>& poses,
                                      int k) const {
    const double length =
        (Centre(poses[k]) - Centre(poses[k - 1])).head<2>().norm();
    if (const std::optional<double>& d = problem_.driven_m[k]; d) {
      return (length - *d) / (options_.odometry_distance_sd_fraction * *d +
                              options_.odometry_distance_sd_m);
    }
    if (gauge_ && k == 1) return (length - gauge_m_) / (1e-3 * gauge_m_);
    return std::nullopt;
  }

  std::vector<Point>& points() { return points_; }
  int pose_dims() const {
    return 3 * (static_cast<int>(problem_.poses.size()) - 1);
  }

  // One Levenberg-Marquardt solve at damping `lambda` from the linearisation
  // at `poses`, `points`: the candidate state. False when singular.
  bool Step(const std::vector<WindowPose>& poses,
            const std::vector<Point>& points, double lambda,
            std::vector<WindowPose>& new_poses,
            std::vector<Point>& new_points) const {
    const int np = pose_dims();
    Eigen::MatrixXd hpp = Eigen::MatrixXd::Zero(np, np);
    Eigen::VectorXd gp = Eigen::VectorXd::Zero(np);
    // Per point: its 3×3 block, gradient and the pose coupling.
    std::vector<Eigen::Matrix3d> hll(points.size());
    std::vector<Eigen::Vector3d> gl(points.size());
    std::vector<Eigen::MatrixXd> hpl(points.size());
    const Eigen::Vector3d z = Eigen::Vector3d::UnitZ();
    size_t o = 0;
    for (size_t pi = 0; pi < points.size(); ++pi) {
      const Point& p = points[pi];
      hll[pi].setZero();
      hll[pi](2, 2) = kRhoPrior;
      gl[pi].setZero();
      gl[pi](2) = kRhoPrior * p.rho;
      hpl[pi].setZero(np, 3);
      const Eigen::Vector3d m = Direction(p.theta, p.phi);
      const Eigen::Vector3d dm_dtheta(-std::cos(p.phi) * std::sin(p.theta),
                                      std::cos(p.phi) * std::cos(p.theta), 0.0);
      const Eigen::Vector3d dm_dphi(-std::sin(p.phi) * std::cos(p.theta),
                                    -std::sin(p.phi) * std::sin(p.theta),
                                    std::cos(p.phi));
      const Eigen::Vector3d ca = Centre(poses[p.anchor]);
      for (const auto& [j, b] : p.seen) {
        const Matrix23& e = bases_[o++];
        const Eigen::Matrix3d rt = BodyFromRoute(poses[j].yaw_rad);
        const Eigen::Vector3d cj = Centre(poses[j]);
        const bool anchor = j == p.anchor;
        const Eigen::Vector3d u = rt * (anchor ? m : m + p.rho * (ca - cj));
        const double n = u.norm();
        if (!(n > 1e-12) || !(u.dot(b) > 0.0)) continue;
        const Eigen::Vector3d uh = u / n;
        const Eigen::Vector2d r = e * uh * inv_noise_;
        const double w = 1.0 / (1.0 + r.squaredNorm() / c2_);  // Cauchy
        const Matrix23 ju =
            inv_noise_ * e *
            (Eigen::Matrix3d::Identity() - uh * uh.transpose()) / n;
        // Pose j: position (x, y) and yaw; the anchor's position (a
        // different pose); the point.
        Matrix23 jj = Matrix23::Zero();
        Matrix23 ja = Matrix23::Zero();
        Matrix23 jl = Matrix23::Zero();
        jj.col(2) = ju * (-z.cross(u));
        jl.col(0) = ju * (rt * dm_dtheta);
        jl.col(1) = ju * (rt * dm_dphi);
        if (!anchor) {
          jj.col(0) = ju * (-p.rho * rt.col(0));
          jj.col(1) = ju * (-p.rho * rt.col(1));
          ja.col(0) = ju * (p.rho * rt.col(0));
          ja.col(1) = ju * (p.rho * rt.col(1));
          jl.col(2) = ju * (rt * (ca - cj));
        }
        hll[pi] += w * jl.transpose() * jl;
        gl[pi] += w * jl.transpose() * r;
        // Pose blocks (pose 0 is fixed).
        const int bj = j == 0 ? -1 : 3 * (j - 1);
        const int ba = (anchor || p.anchor == 0) ? -1 : 3 * (p.anchor - 1);
        if (bj >= 0) {
          hpp.block<3, 3>(bj, bj) += w * jj.transpose() * jj;
          gp.segment<3>(bj) += w * jj.transpose() * r;
          hpl[pi].block<3, 3>(bj, 0) += w * jj.transpose() * jl;
        }
        if (ba >= 0) {
          hpp.block<3, 3>(ba, ba) += w * ja.transpose() * ja;
          gp.segment<3>(ba) += w * ja.transpose() * r;
          hpl[pi].block<3, 3>(ba, 0) += w * ja.transpose() * jl;
          if (bj >= 0) {
            hpp.block<3, 3>(bj, ba) += w * jj.transpose() * ja;
            hpp.block<3, 3>(ba, bj) += w * ja.transpose() * jj;
          }
        }
      }
    }
    // Baseline priors.
    for (size_t k = 1; k < poses.size(); ++k) {
      const std::optional<double> r = PriorResidual(poses, static_cast<int>(k));
      if (!r) continue;
      Eigen::Vector2d d = (Centre(poses[k]) - Centre(poses[k - 1])).head<2>();
      const double length = d.norm();
      if (!(length > 1e-12)) continue;
      const std::optional<double>& driven = problem_.driven_m[k];
      const double sd = driven
                            ? options_.odometry_distance_sd_fraction * *driven +
                                  options_.odometry_distance_sd_m
                            : 1e-3 * gauge_m_;
      const Eigen::Vector2d jn = d / length / sd;
      const int bk = 3 * (static_cast<int>(k) - 1);
      const int bp = k == 1 ? -1 : 3 * (static_cast<int>(k) - 2);
      hpp.block<2, 2>(bk, bk) += jn * jn.transpose();
      gp.segment<2>(bk) += jn * *r;
      if (bp >= 0) {
        hpp.block<2, 2>(bp, bp) += jn * jn.transpose();
        gp.segment<2>(bp) -= jn * *r;
        hpp.block<2, 2>(bk, bp) -= jn * jn.transpose();
        hpp.block<2, 2>(bp, bk) -= jn * jn.transpose();
      }
    }
    // The wheels' yaw priors: ψ_k − ψ_{k−1}.
    for (size_t k = 1; k < poses.size(); ++k) {
      const std::optional<double> r = YawResidual(poses, static_cast<int>(k));
      if (!r) continue;
      const double j = 1.0 / *YawSd(static_cast<int>(k));
      const int bk = 3 * (static_cast<int>(k) - 1) + 2;
      const int bp = k == 1 ? -1 : 3 * (static_cast<int>(k) - 2) + 2;
      hpp(bk, bk) += j * j;
      gp(bk) += j * *r;
      if (bp >= 0) {
        hpp(bp, bp) += j * j;
        gp(bp) -= j * *r;
        hpp(bk, bp) -= j * j;
        hpp(bp, bk) -= j * j;
      }
    }
    // Damping (Marquardt), then the Schur complement of the points.
    Eigen::MatrixXd s = hpp;
    for (int i = 0; i < np; ++i) s(i, i) += lambda * (hpp(i, i) + 1e-9);
    Eigen::VectorXd rhs = -gp;
    std::vector<Eigen::Matrix3d> hll_inv(points.size());
    for (size_t pi = 0; pi < points.size(); ++pi) {
      Eigen::Matrix3d h = hll[pi];
      for (int i = 0; i < 3; ++i) h(i, i) += lambda * (hll[pi](i, i) + 1e-9);
      Eigen::LDLT<Eigen::Matrix3d> ldlt(h);
      if (ldlt.info() != Eigen::Success || !(ldlt.vectorD().minCoeff() > 0.0))
        return false;
      hll_inv[pi] = ldlt.solve(Eigen::Matrix3d::Identity());
      s -= hpl[pi] * hll_inv[pi] * hpl[pi].transpose();
      rhs += hpl[pi] * (hll_inv[pi] * gl[pi]);
    }
    Eigen::VectorXd dp = Eigen::VectorXd::Zero(np);
    if (np > 0) {
      Eigen::LDLT<Eigen::MatrixXd> ldlt(s);
      if (ldlt.info() != Eigen::Success) return false;
      dp = ldlt.solve(rhs);
      if (!dp.allFinite()) return false;
    }
    new_poses = poses;
    for (size_t k = 1; k < poses.size(); ++k) {
      const int bk = 3 * (static_cast<int>(k) - 1);
      new_poses[k].x_m += dp(bk);
      new_poses[k].y_m += dp(bk + 1);
      new_poses[k].yaw_rad += dp(bk + 2);
    }
    new_points = points;
    for (size_t pi = 0; pi < points.size(); ++pi) {
      const Eigen::Vector3d dl =
          hll_inv[pi] * (-gl[pi] - hpl[pi].transpose() * dp);
      if (!dl.allFinite()) return false;
      new_points[pi].theta += dl(0);
      new_points[pi].phi += dl(1);
      new_points[pi].rho = std::max(0.0, new_points[pi].rho + dl(2));
    }
    return true;
  }

 private:
  const WindowProblem& problem_;
  const RouteWindowOptions& options_;
  std::vector<Point> points_;
  std::vector<Matrix23> bases_;  // per observation, in Point::seen order
  bool gauge_;
  double gauge_m_;
  double c2_;
  double inv_noise_;
};

// Inverse depth of a point from its anchor ray `a` (route frame) and another
// pose's ray `d` over the baseline `t` = c_j − c_a: the least-squares
// λ a − μ d = t, ρ = 1 / λ when both lie ahead, else 0 (far).
double InitialInverseDepth(const Eigen::Vector3d& a, const Eigen::Vector3d& d,
                           const Eigen::Vector3d& t) {
  Eigen::Matrix<double, 3, 2> m;
  m.col(0) = a;
  m.col(1) = -d;
  const Eigen::Matrix2d n = m.transpose() * m;
  if (!(std::abs(n.determinant()) > 1e-10)) return 0.0;
  const Eigen::Vector2d x = n.ldlt().solve(m.transpose() * t);
  if (!(x(0) > 0.0) || !(x(1) > 0.0)) return 0.0;
  return 1.0 / x(0);
}

// The pose-0-to-pose-k direction of travel (route frame, horizontal) that
// makes the shared landmarks coplanar with both views, by a robust scan over
// directions; nullopt when the landmarks do not say (too few, no parallax).
std::optional<double> TravelAngle(const WindowPose& from,
                                  const std::vector<WindowObservation>& seen,
                                  double yaw_to,
                                  const std::vector<WindowObservation>& now,
                                  double noise_rad, double cauchy_sigmas) {
  std::unordered_map<uint64_t, const Bearing*> before;
  for (const WindowObservation& o : seen)
    before.emplace(o.id, &o.bearing_in_body);
  const Eigen::Matrix3d route_from_a = BodyFromRoute(from.yaw_rad).transpose();
  const Eigen::Matrix3d route_from_d = BodyFromRoute(yaw_to).transpose();
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> pairs;
  for (const WindowObservation& o : now) {
    const auto it = before.find(o.id);
    if (it == before.end()) continue;
    pairs.emplace_back(route_from_a * *it->second,
                       route_from_d * o.bearing_in_body);
  }
  if (pairs.size() < 5) return std::nullopt;
  const double c2 = cauchy_sigmas * cauchy_sigmas;
  const double noise2 = noise_rad * noise_rad;
  double best = 0.0;
  double best_cost = 1e300;
  constexpr int kSteps = 360;  // over [0, π): half-degree steps
  for (int i = 0; i < kSteps; ++i) {
    const double alpha = kPi * i / kSteps;
    const Eigen::Vector3d t(std::cos(alpha), std::sin(alpha), 0.0);
    double cost = 0.0;
    for (const auto& [a, d] : pairs) {
      const double e = t.dot(a.cross(d));
      const double s2 =
          noise2 * (t.cross(a).squaredNorm() + t.cross(d).squaredNorm()) +
          1e-12;
      cost += std::log1p(e * e / (s2 * c2));
    }
    if (cost < best_cost) {
      best_cost = cost;
      best = alpha;
    }
  }
  // The sign: most landmarks with parallax must lie ahead of both views.
  const Eigen::Vector3d t(std::cos(best), std::sin(best), 0.0);
  int ahead = 0;
  int behind = 0;
  for (const auto& [a, d] : pairs) {
    if (!(std::acos(std::clamp(a.dot(d), -1.0, 1.0)) > 3.0 * noise_rad))
      continue;
    const double e = t.dot(a.cross(d));
    const double s2 =
        noise2 * (t.cross(a).squaredNorm() + t.cross(d).squaredNorm()) + 1e-12;
    if (e * e > c2 * s2) continue;
    if (InitialInverseDepth(a, d, t) > 0.0) {
      ++ahead;
    } else if (InitialInverseDepth(a, d, -t) > 0.0) {
      ++behind;
    }
  }
  if (ahead + behind < 3) return std::nullopt;
  return ahead >= behind ? best : best + kPi;
}

}  // namespace

Status RouteWindowOptions::Validate() const {
  return FirstError({
      RequireAtLeast("viewframes", viewframes, 2),
      RequireNonNegative("keyframe_spacing_m", keyframe_spacing_m),
      RequireAtLeast("dense_viewframes", dense_viewframes, 1),
      RequireAtLeast("min_shared_landmarks", min_shared_landmarks, 1),
      RequirePositive("bearing_noise_rad", bearing_noise_rad),
      RequirePositive("cauchy_sigmas", cauchy_sigmas),
      RequireAtLeast("max_iterations", max_iterations, 1),
      RequireNonNegative("odometry_distance_sd_fraction",
                         odometry_distance_sd_fraction),
      RequirePositive("odometry_distance_sd_m", odometry_distance_sd_m),
      RequirePositive("max_yaw_correction_rad", max_yaw_correction_rad),
      Nested("odometry_yaw", odometry_yaw.Validate()),
      RequirePositive("odometry_yaw_sd_scale", odometry_yaw_sd_scale),
      Nested("match", match.Validate()),
      RequireInRange("reidentify_max_angle_rad", reidentify_max_angle_rad,
                     OpenClosed(0.0, kPi).Shown("0", "π")),
  });
}

WindowSolution SolveRouteWindow(const WindowProblem& problem,
                                const RouteWindowOptions& options) {
  const size_t k_poses = problem.poses.size();
  LTNAV_CHECK(
      problem.observations.size() == k_poses &&
      problem.driven_m.size() == k_poses &&
      (problem.turned_rad.empty() || problem.turned_rad.size() == k_poses))
      << "a window needs one entry per pose: " << k_poses << " poses, "
      << problem.observations.size() << " observation lists, "
      << problem.driven_m.size() << " distances, " << problem.turned_rad.size()
      << " turns";
  WindowSolution solution;
  solution.poses = problem.poses;
  if (k_poses < 2) return solution;

  // The landmarks seen from two or more poses, anchored at the first.
  std::vector<Point> points;
  std::vector<uint64_t> ids;
  {
    std::unordered_map<uint64_t, std::vector<std::pair<int, Bearing>>> seen;
    for (size_t j = 0; j < k_poses; ++j) {
      for (const WindowObservation& o : problem.observations[j]) {
        std::vector<std::pair<int, Bearing>>& s = seen[o.id];
        if (!s.empty() && s.back().first == static_cast<int>(j)) continue;
        s.emplace_back(static_cast<int>(j), o.bearing_in_body);
      }
    }
    for (auto& [id, s] : seen) {
      if (s.size() < 2) continue;
      ids.push_back(id);
    }
    std::sort(ids.begin(), ids.end());  // a deterministic order
    for (uint64_t id : ids) {
      Point p;
      p.seen = std::move(seen[id]);
      p.anchor = p.seen.front().first;
      points.push_back(std::move(p));
    }
  }
  solution.landmarks = static_cast<int>(points.size());
  for (const Point& p : points)
    solution.observations += static_cast<int>(p.seen.size());
  if (solution.landmarks < options.min_shared_landmarks) return solution;

  // Initial points: the anchor's ray, depth from the widest other view.
  std::vector<WindowPose> poses = problem.poses;
  for (Point& p : points) {
    const WindowPose& a = poses[p.anchor];
    const Eigen::Vector3d ray =
        BodyFromRoute(a.yaw_rad).transpose() * p.seen.front().second;
    p.theta = std::atan2(ray.y(), ray.x());
    p.phi = std::asin(std::clamp(ray.z(), -1.0, 1.0));
    double widest = -1.0;
    for (size_t i = 1; i < p.seen.size(); ++i) {
      const WindowPose& q = poses[p.seen[i].first];
      const Eigen::Vector3d d =
          BodyFromRoute(q.yaw_rad).transpose() * p.seen[i].second;
      const double angle = std::acos(std::clamp(ray.dot(d), -1.0, 1.0));
      if (angle > widest) {
        widest = angle;
        p.rho = angle > 3.0 * options.bearing_noise_rad
                    ? InitialInverseDepth(ray, d, Centre(q) - Centre(a))
                    : 0.0;
      }
    }
  }
  bool any_driven = false;
  for (size_t k = 1; k < k_poses; ++k)
    any_driven |= problem.driven_m[k].has_value();
  const double gauge_m =
      std::max(1e-6, (Centre(poses[1]) - Centre(poses[0])).head<2>().norm());
  Model model(problem, options, std::move(points), !any_driven, gauge_m);
  std::vector<Point> state = model.points();

  Costs cost = model.Cost(poses, state);
  solution.initial_cost = cost.total;
  double lambda = 1e-3;
  std::vector<WindowPose> new_poses;
  std::vector<Point> new_points;
  for (int iteration = 0; iteration < options.max_iterations; ++iteration) {
    bool accepted = false;
    for (int attempt = 0; attempt < 8 && !accepted; ++attempt) {
      if (!model.Step(poses, state, lambda, new_poses, new_points)) {
        lambda *= 10.0;
        continue;
      }
      const Costs new_cost = model.Cost(new_poses, new_points);
      if (new_cost.total < cost.total) {
        accepted = true;
        const double gain = cost.total - new_cost.total;
        poses = std::move(new_poses);
        state = std::move(new_points);
        cost = new_cost;
        lambda = std::max(1e-9, lambda / 3.0);
        ++solution.iterations;
        if (gain < 1e-6 * (1.0 + cost.total))
          iteration = options.max_iterations;
      } else {
        lambda *= 4.0;
      }
    }
    if (!accepted) break;
  }
  if (solution.iterations == 0) return solution;
  for (const WindowPose& p : poses) {
    if (!std::isfinite(p.x_m) || !std::isfinite(p.y_m) ||
        !std::isfinite(p.yaw_rad)) {
      return solution;
    }
  }
  for (WindowPose& p : poses) p.yaw_rad = WrapToPi(p.yaw_rad);
  solution.poses = std::move(poses);
  solution.refined = true;
  solution.final_cost = cost.total;
  solution.inlier_observations = cost.inliers;
  return solution;
}

RouteWindow::RouteWindow(const RouteWindowOptions& options)
    : options_(options) {
  LTNAV_CHECK(options.Validate().has_value())
      << "route window options must be valid";
}

std::vector<WindowPose> RouteWindow::poses() const {
  std::vector<WindowPose> out;
  out.reserve(entries_.size());
  for (const Entry& e : entries_) out.push_back(e.pose);
  return out;
}

void RouteWindow::Turn(double yaw_rad) {
  const double c = std::cos(yaw_rad);
  const double s = std::sin(yaw_rad);
  for (Entry& e : entries_) {
    const double x = e.pose.x_m;
    e.pose.x_m = c * x - s * e.pose.y_m;
    e.pose.y_m = s * x + c * e.pose.y_m;
    e.pose.yaw_rad = WrapToPi(e.pose.yaw_rad + yaw_rad);
  }
}

void RouteWindow::TurnNewest(double yaw_rad) {
  if (entries_.empty()) return;
  WindowPose& p = entries_.back().pose;
  p.yaw_rad = WrapToPi(p.yaw_rad + yaw_rad);
}

int RouteWindow::Reidentify(double yaw_guess_rad,
                            std::vector<WindowObservation>& seen) {
  // The window's landmarks by id, newest sighting first kept.
  std::unordered_map<uint64_t, std::pair<const Entry*, size_t>> known;
  for (auto e = entries_.rbegin(); e != entries_.rend(); ++e) {
    for (size_t i = 0; i < e->observations.size(); ++i)
      known.emplace(e->observations[i].id, std::make_pair(&*e, i));
  }
  // Candidates: this viewframe's landmarks the window does not know, with
  // a descriptor; references: the window's landmarks it does not have.
  std::unordered_map<uint64_t, char> here;
  for (const WindowObservation& o : seen) here.emplace(o.id, 1);
  std::vector<int> candidates;
  std::vector<Descriptor> candidate_descriptors;
  for (size_t i = 0; i < seen.size(); ++i) {
    if (!seen[i].descriptor || known.count(seen[i].id)) continue;
    candidates.push_back(static_cast<int>(i));
    candidate_descriptors.push_back(*seen[i].descriptor);
  }
  std::vector<uint64_t> references;
  for (const auto& [id, at] : known) {
    if (here.count(id) || !at.first->observations[at.second].descriptor)
      continue;
    references.push_back(id);
  }
  if (candidates.empty() || references.empty()) return 0;
  std::sort(references.begin(), references.end());  // the same every run
  std::vector<Descriptor> reference_descriptors;
  reference_descriptors.reserve(references.size());
  for (uint64_t id : references) {
    const auto& at = known.at(id);
    reference_descriptors.push_back(
        *at.first->observations[at.second].descriptor);
  }
  const Eigen::Matrix3d route_from_new =
      BodyFromRoute(yaw_guess_rad).transpose();
  int count = 0;
  for (const DescriptorMatch& m : MatchDescriptors(
           reference_descriptors, candidate_descriptors, options_.match)) {
    const uint64_t id = references[m.reference_index];
    const auto& at = known.at(id);
    const Eigen::Vector3d before =
        BodyFromRoute(at.first->pose.yaw_rad).transpose() *
        at.first->observations[at.second].bearing_in_body;
    WindowObservation& o = seen[candidates[m.current_index]];
    const Eigen::Vector3d now = route_from_new * o.bearing_in_body;
    if (!(std::acos(std::clamp(before.dot(now), -1.0, 1.0)) <=
          options_.reidentify_max_angle_rad)) {
      continue;
    }
    o.id = id;
    ++count;
  }
  return count;
}

RouteWindow::Refinement RouteWindow::Add(
    double yaw_guess_rad, std::vector<WindowObservation> observations,
    std::optional<double> driven_m, std::optional<double> turned_rad) {
  Refinement refinement;
  refinement.yaw_rad = yaw_guess_rad;
  Entry entry;
  entry.pose.yaw_rad = yaw_guess_rad;
  entry.observations = std::move(observations);
  if (driven_m && *driven_m > 0.0) entry.driven_m = driven_m;
  if (turned_rad && std::isfinite(*turned_rad)) entry.turned_rad = turned_rad;
  if (options_.reidentify && !entries_.empty())
    refinement.reidentified = Reidentify(yaw_guess_rad, entry.observations);
  if (!entries_.empty()) {
    const Entry& last = entries_.back();
    // Where the new viewframe is: along the travel direction its shared
    // landmarks give (else the mean of the two headings, a chord of an
    // arc), as far as the base drove (else the window's mean baseline).
    const std::optional<double> angle = TravelAngle(
        last.pose, last.observations, yaw_guess_rad, entry.observations,
        options_.bearing_noise_rad, options_.cauchy_sigmas);
    const double heading =
        angle ? *angle
              : last.pose.yaw_rad +
                    0.5 * AngleDiff(yaw_guess_rad, last.pose.yaw_rad);
    double length = 1.0;
    if (entry.driven_m) {
      length = *entry.driven_m;
    } else if (entries_.size() >= 2) {
      double sum = 0.0;
      for (size_t k = 1; k < entries_.size(); ++k) {
        sum += std::hypot(entries_[k].pose.x_m - entries_[k - 1].pose.x_m,
                          entries_[k].pose.y_m - entries_[k - 1].pose.y_m);
      }
      length = std::max(1e-3, sum / static_cast<double>(entries_.size() - 1));
    }
    entry.pose.x_m = last.pose.x_m + length * std::cos(heading);
    entry.pose.y_m = last.pose.y_m + length * std::sin(heading);
  }
  entries_.push_back(std::move(entry));
  // The viewframe that left the dense tail, if too near the older one
  // kept: its stretch joins the next one's.
  const int leaving =
      static_cast<int>(entries_.size()) - 1 - options_.dense_viewframes;
  if (options_.keyframe_spacing_m > 0.0 && leaving >= 1) {
    Entry& out = entries_[leaving];
    Entry& next = entries_[leaving + 1];
    if (out.driven_m && next.driven_m &&
        *out.driven_m < options_.keyframe_spacing_m) {
      next.driven_m = *out.driven_m + *next.driven_m;
      if (out.turned_rad && next.turned_rad) {
        next.turned_rad = *out.turned_rad + *next.turned_rad;
      } else {
        next.turned_rad.reset();
      }
      entries_.erase(entries_.begin() + leaving);
    }
  }
  while (static_cast<int>(entries_.size()) > options_.viewframes)
    entries_.pop_front();
  if (entries_.size() < 2) return refinement;

  WindowProblem problem;
  for (const Entry& e : entries_) {
    problem.poses.push_back(e.pose);
    problem.observations.push_back(e.observations);
    problem.driven_m.push_back(e.driven_m);
    problem.turned_rad.push_back(e.turned_rad);
  }
  problem.driven_m.front().reset();
  problem.turned_rad.front().reset();
  const WindowSolution solution = SolveRouteWindow(problem, options_);
  refinement.landmarks = solution.landmarks;
  if (!solution.refined) return refinement;
  const double correction =
      AngleDiff(solution.poses.back().yaw_rad, yaw_guess_rad);
  if (!(std::abs(correction) <= options_.max_yaw_correction_rad))
    return refinement;
  for (size_t k = 0; k < entries_.size(); ++k)
    entries_[k].pose = solution.poses[k];
  refinement.yaw_rad = solution.poses.back().yaw_rad;
  refinement.refined = true;
  return refinement;
}

}  // namespace ltnav::engine
