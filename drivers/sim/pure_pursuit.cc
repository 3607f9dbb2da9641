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

Eigen::Vector2d PurePursuitOperator::Track(const Eigen::Vector2d& position) {
  // Project onto the path near the current segment, never backwards: a
  // robot pushed or backed a little behind its progress stays there (it
  // does not jump to a later segment that happens to be the nearest ahead).
  double best_distance = INFINITY;
  const size_t first = segment_;
  const double progress_m = progress_m_;
  const size_t last =
      std::min(segment_ + kProjectionWindow, waypoints_.size() - 2);
  for (size_t i = first; i <= last; ++i) {
    const Eigen::Vector2d a = waypoints_[i];
    const Eigen::Vector2d ab = waypoints_[i + 1] - a;
    const double f =
        std::clamp((position - a).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    const double distance = (a + f * ab - position).norm();
    const double s = std::max(cumulative_m_[i] + f * ab.norm(), progress_m);
    if (distance < best_distance) {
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
  }
  return PointAt(progress_m_ + options_.lookahead_m);
}

VelocityCommand PurePursuitOperator::Pursue(
    const PlanarPose& world_from_body, const Eigen::Vector2d& target) const {
  const Eigen::Vector2d position(world_from_body.x_m, world_from_body.y_m);
  const double to_goal_m = (waypoints_.back() - position).norm();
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

VelocityCommand PurePursuitOperator::Command(
    const PlanarPose& world_from_body) {
  if (done_) return VelocityCommand::Stop();
  const Eigen::Vector2d target =
      Track({world_from_body.x_m, world_from_body.y_m});
  if (done_) return VelocityCommand::Stop();
  return Pursue(world_from_body, target);
}

void PurePursuitOperator::Enter(OperatorMode mode, engine::Timestamp now,
                                const PlanarPose& world_from_body) {
  mode_ = mode;
  mode_since_ = now;
  mode_from_ = {world_from_body.x_m, world_from_body.y_m};
  if (mode == OperatorMode::kFollowing) {
    headway_since_ = now;
    headway_m_ = progress_m_;
    contact_since_.reset();
  }
}

VelocityCommand PurePursuitOperator::Command(const PlanarPose& world_from_body,
                                             engine::Timestamp now,
                                             bool in_contact) {
  if (!options_.recover) return Command(world_from_body);
  if (done_) return VelocityCommand::Stop();
  const Eigen::Vector2d position(world_from_body.x_m, world_from_body.y_m);
  if (!started_) {
    started_ = true;
    Enter(OperatorMode::kFollowing, now, world_from_body);
  }
  const double in_mode_s = engine::ToSeconds(now - mode_since_);
  switch (mode_) {
    case OperatorMode::kFollowing: {
      const Eigen::Vector2d target = Track(position);
      if (done_) return VelocityCommand::Stop();
      if (progress_m_ >= headway_m_ + options_.stuck_progress_m) {
        headway_m_ = progress_m_;
        headway_since_ = now;
      }
      if (!in_contact) {
        contact_since_.reset();
      } else if (!contact_since_) {
        contact_since_ = now;
      }
      const bool bumped =
          contact_since_ &&
          engine::ToSeconds(now - *contact_since_) >= options_.contact_s;
      const bool stuck =
          engine::ToSeconds(now - headway_since_) >= options_.stuck_s;
      if (!bumped && !stuck) return Pursue(world_from_body, target);
      ++recoveries_;
      Enter(OperatorMode::kBackingOff, now, world_from_body);
      return Command(world_from_body, now, in_contact);
    }
    case OperatorMode::kBackingOff: {
      const double limit_s =
          2.0 * options_.back_off_m / std::max(options_.back_off_mps, 1e-3) +
          1.0;
      if ((position - mode_from_).norm() < options_.back_off_m &&
          in_mode_s < limit_s) {
        return VelocityCommand{-options_.back_off_mps, 0.0};
      }
      Enter(OperatorMode::kWaiting, now, world_from_body);
      return VelocityCommand::Stop();
    }
    case OperatorMode::kWaiting:
      if (in_mode_s < options_.wait_s) return VelocityCommand::Stop();
      Enter(OperatorMode::kRejoining, now, world_from_body);
      return Command(world_from_body, now, in_contact);
    case OperatorMode::kRejoining: {
      const Eigen::Vector2d target = Track(position);
      if (done_) return VelocityCommand::Stop();
      const Eigen::Vector2d to_target = target - position;
      const double alpha = engine::AngleDiff(
          std::atan2(to_target.y(), to_target.x()), world_from_body.yaw_rad);
      if (std::abs(alpha) > options_.rejoin_rad &&
          in_mode_s < options_.rejoin_turn_s) {
        VelocityCommand turn;
        turn.angular_radps = std::copysign(
            std::min(options_.max_angular_radps, 2.0 * std::abs(alpha)), alpha);
        return turn;
      }
      Enter(OperatorMode::kFollowing, now, world_from_body);
      return Pursue(world_from_body, target);
    }
  }
  return VelocityCommand::Stop();
}

}  // namespace ltnav::drivers::sim
