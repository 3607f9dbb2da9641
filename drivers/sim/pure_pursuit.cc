#include "drivers/sim/pure_pursuit.h"

#include <algorithm>
#include <cmath>

#include "engine/common/check.h"

namespace ltnav::drivers::sim {
namespace {

// Segments looked at ahead of the current one when projecting: progress
// is monotonic, so a path that crosses itself is followed in order.
constexpr size_t kProjectionWindow = 3;

}  // namespace

PurePursuitOperator::PurePursuitOperator(const TeachPath& path,
                                         const PurePursuitOptions& options)
    : waypoints_(path.waypoints_m),
      speed_mps_(path.speed_mps),
      options_(options) {
  LTNAV_CHECK(waypoints_.size() >= 2)
      << "teach path with " << waypoints_.size() << " waypoints";
  cumulative_m_.push_back(0.0);
  for (size_t i = 1; i < waypoints_.size(); ++i) {
    cumulative_m_.push_back(cumulative_m_.back() +
                            (waypoints_[i] - waypoints_[i - 1]).norm());
  }
}

Eigen::Vector2d PurePursuitOperator::PointAt(double s_m) const {
  if (s_m >= cumulative_m_.back()) return waypoints_.back();
  size_t i = 0;
  while (i + 2 < cumulative_m_.size() && cumulative_m_[i + 1] < s_m) ++i;
  const double f =
      (s_m - cumulative_m_[i]) / (cumulative_m_[i + 1] - cumulative_m_[i]);
  return waypoints_[i] + f * (waypoints_[i + 1] - waypoints_[i]);
}

VelocityCommand PurePursuitOperator::Command(
    const PlanarPose& world_from_body) {
  if (done_) return VelocityCommand::Stop();
  const Eigen::Vector2d position(world_from_body.x_m, world_from_body.y_m);

  // Project onto the path near the current segment, never backwards.
  double best_distance = INFINITY;
  const size_t last =
      std::min(segment_ + kProjectionWindow, waypoints_.size() - 2);
  for (size_t i = segment_; i <= last; ++i) {
    const Eigen::Vector2d a = waypoints_[i];
    const Eigen::Vector2d ab = waypoints_[i + 1] - a;
    const double f =
        std::clamp((position - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    const double distance = (a + f * ab - position).norm();
    const double s = cumulative_m_[i] + f * ab.norm();
    if (distance < best_distance && s >= progress_m_ - 1e-9) {
      best_distance = distance;
      segment_ = i;
      progress_m_ = s;
    }
  }

  const double to_goal_m = (waypoints_.back() - position).norm();
  const double remaining_m = cumulative_m_.back() - progress_m_;
  if (to_goal_m < options_.goal_tolerance_m &&
      remaining_m < options_.lookahead_m) {
    done_ = true;
    return VelocityCommand::Stop();
  }

  const Eigen::Vector2d target = PointAt(progress_m_ + options_.lookahead_m);
  const Eigen::Vector2d to_target = target - position;
  const double alpha = engine::AngleDiff(
      std::atan2(to_target.y(), to_target.x()), world_from_body.yaw_rad);
  VelocityCommand command;
  if (std::abs(alpha) > options_.turn_in_place_rad) {
    command.angular_radps = std::copysign(options_.max_angular_radps, alpha);
    return command;
  }
  // Pure pursuit: the arc through the target has curvature 2 sin α / d.
  const double d = std::max(to_target.norm(), 1e-6);
  command.linear_mps =
      std::max(options_.min_speed_mps,
               speed_mps_ * std::min(1.0, to_goal_m / options_.slow_down_m));
  command.angular_radps =
      std::clamp(2.0 * command.linear_mps * std::sin(alpha) / d,
                 -options_.max_angular_radps, options_.max_angular_radps);
  return command;
}

}  // namespace ltnav::drivers::sim
