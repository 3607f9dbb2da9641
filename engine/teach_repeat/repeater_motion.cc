// The Repeater's motion: the median direction, Eq. 9's speed law with the
// PID heading controller, coasting, the search pattern and stop-and-go (see
// repeater.h).

#include <algorithm>
#include <cmath>

#include "engine/teach_repeat/repeater.h"

namespace ltnav::engine {

double Repeater::SpeedLimit() const {
  const int legs_left = static_cast<int>(order_.size()) - step_;
  if (options_.goal_approach_mps > 0.0 &&
      legs_left <= options_.goal_approach_legs) {
    return std::min(options_.max_linear_mps, options_.goal_approach_mps);
  }
  return options_.max_linear_mps;
}

double Repeater::MedianDirection(RepeatTelemetry& out) {
  // The median direction (Eq. 7–8), expressed in the body frame.
  // The current target's directions when there are any, else the last
  // leg's; Eq. 9's K counts both.
  std::vector<AzEl> directions;
  int n_latest = 0;
  int valid = 0;
  bool current_target = false;
  for (const WindowEntry& e : window_) {
    if (e.valid && e.step == step_) current_target = true;
  }
  for (const WindowEntry& e : window_) {
    if (!e.valid) continue;
    ++valid;
    n_latest = e.n;
    if (current_target && e.step != step_) continue;
    directions.push_back(e.direction_in_route);
  }
  out.k = valid;
  out.n = n_latest;
  double error_rad = 0.0;
  if (!directions.empty()) {
    const AzEl median = MedianHeading(directions);
    const Eigen::Vector3d planar_in_route(std::cos(median.azimuth_rad),
                                          std::sin(median.azimuth_rad), 0.0);
    const Eigen::Vector3d planar_in_body =
        route_from_body_.transpose() * planar_in_route;
    error_rad = std::atan2(planar_in_body.y(), planar_in_body.x());
    out.has_direction = true;
    out.homing_azimuth_rad = error_rad;
    out.homing_elevation_rad = median.elevation_rad;
    if (window_.back().valid) {
      last_median_azimuth_in_route_ = median.azimuth_rad;
      direction_odometry_ = odometry_;
    }
  }
  return error_rad;
}

double Repeater::LegLeftM() const {
  if (route_left_m_.empty() || !odometry_ || !leg_odometry_ || step_ == 0) {
    return 0.0;
  }
  const double leg =
      route_left_m_[step_ - 1] - route_left_m_[step_] + leg_owed_m_;
  return std::max(0.0, leg - DrivenBetween(*leg_odometry_, *odometry_));
}

std::optional<double> Repeater::RouteLeftM() const {
  if (route_left_m_.empty() || !odometry_ || !leg_odometry_) {
    return std::nullopt;
  }
  return route_left_m_[step_] + LegLeftM();
}

void Repeater::FollowCommand(double error_rad, double dt_s,
                             RepeatTelemetry& out) {
  // Eq. 9 and the PID heading controller under the speed limit.
  out.speed_scale = static_cast<double>(out.k) / options_.k_max *
                    std::min(static_cast<double>(out.n) / options_.n_max, 1.0);
  // Slowing down for the goal, on the distance ratio δ_t tells.
  double slow = 1.0;
  if (at_goal_target() && options_.goal_slow_ratio > 0.0 &&
      leg_start_delta_ > 0.0 && out.delta_t_smoothed > 0.0) {
    // The frame's own δ_t when it is lower (goal_slow_unsmoothed): the
    // median lags.
    const double delta = options_.goal_slow_unsmoothed && out.delta_t > 0.0
                             ? std::min(out.delta_t, out.delta_t_smoothed)
                             : out.delta_t_smoothed;
    const double ratio =
        std::pow(std::min(delta / leg_start_delta_, 1.0), 0.25);
    slow = std::clamp(ratio / options_.goal_slow_ratio,
                      options_.goal_slow_min_fraction, 1.0);
  } else if (at_goal_target() && options_.goal_slow_ratio > 0.0 && leg_near_) {
    slow = options_.goal_slow_min_fraction;
  }
  out.speed_scale *= slow;
  // And a cap on the distance left by the teach's positions: a robot that
  // is slow already (few landmarks, Eq. 9) is not slowed further.
  if (options_.goal_slow_distance_m > 0.0) {
    if (const std::optional<double> left = RouteLeftM()) {
      out.speed_scale =
          std::min(out.speed_scale,
                   std::clamp(*left / options_.goal_slow_distance_m,
                              options_.goal_slow_distance_min_fraction, 1.0));
    }
  }
  // Coasting goes on at the speed of the last fresh direction.
  if (window_.back().valid) last_speed_scale_ = out.speed_scale;
  const double limit = options_.heading_integral_limit_rad_s;
  integral_ = std::clamp(integral_ + error_rad * dt_s, -limit, limit);
  const double derivative = (last_error_rad_ && dt_s > 0.0)
                                ? AngleDiff(error_rad, *last_error_rad_) / dt_s
                                : 0.0;
  last_error_rad_ = error_rad;
  const double angular = options_.heading_kp * error_rad +
                         options_.heading_ki * integral_ +
                         options_.heading_kd * derivative;
  out.command.angular_radps = std::clamp(angular, -options_.max_angular_radps,
                                         options_.max_angular_radps);
  const double cos_stop = std::cos(options_.stop_heading_rad);
  out.command.linear_mps =
      SpeedLimit() * out.speed_scale *
      std::max(0.0, (std::cos(error_rad) - cos_stop) / (1.0 - cos_stop));
  if (options_.drive_mode == DriveMode::kStopAndGo) {
    StopAndGoCommand(error_rad, dt_s, out);
  }
}

bool Repeater::CoastCommand(RepeatTelemetry& out) {
  if (options_.coast_max_m <= 0.0 || !odometry_ || !direction_odometry_ ||
      !last_median_azimuth_in_route_ || !have_rotation_ ||
      options_.drive_mode != DriveMode::kContinuous) {
    return false;
  }
  const double driven_m = DrivenBetween(*direction_odometry_, *odometry_);
  if (driven_m >= options_.coast_max_m) return false;
  const Eigen::Vector3d planar_in_route(
      std::cos(*last_median_azimuth_in_route_),
      std::sin(*last_median_azimuth_in_route_), 0.0);
  const Eigen::Vector3d planar_in_body =
      route_from_body_.transpose() * planar_in_route;
  const double error_rad = std::atan2(planar_in_body.y(), planar_in_body.x());
  out.coasting = true;
  out.command.angular_radps =
      std::clamp(options_.heading_kp * error_rad, -options_.max_angular_radps,
                 options_.max_angular_radps);
  const double cos_stop = std::cos(options_.stop_heading_rad);
  out.command.linear_mps =
      SpeedLimit() * options_.coast_speed_fraction *
      std::max(last_speed_scale_, options_.goal_slow_min_fraction) *
      std::max(0.0, (std::cos(error_rad) - cos_stop) / (1.0 - cos_stop));
  return true;
}

bool Repeater::SearchCommand(double dt_s, RepeatTelemetry& out) {
  if (!searching_) {
    searching_ = true;
    search_elapsed_s_ = 0.0;
    window_.clear();
  } else {
    search_elapsed_s_ += dt_s;
  }
  // A lying 8 (§V-B): a full circle to the left, then one to the right.
  const double radius_m = options_.search_width_m / 4.0;
  const double circle_s = 2.0 * kPi * radius_m / options_.search_speed_mps;
  const double loop_s = 2.0 * circle_s;
  const int loop = static_cast<int>(search_elapsed_s_ / loop_s);
  out.searching = true;
  out.search_elapsed = FromSeconds(search_elapsed_s_);
  out.search_loop = loop + 1;
  if (loop >= options_.search_max_loops) {
    out.searching = false;
    out.search_loop = options_.search_max_loops;
    return false;
  }
  const double in_loop_s = search_elapsed_s_ - loop * loop_s;
  const double turn = in_loop_s < circle_s ? 1.0 : -1.0;
  out.command.linear_mps =
      std::min(options_.search_speed_mps, options_.max_linear_mps);
  out.command.angular_radps =
      std::clamp(turn * out.command.linear_mps / radius_m,
                 -options_.max_angular_radps, options_.max_angular_radps);
  return true;
}

void Repeater::StopAndGoCommand(double error_rad, double dt_s,
                                RepeatTelemetry& out) {
  if (phase_ == DrivePhase::kContinuous) phase_ = DrivePhase::kTurning;
  if (phase_ == DrivePhase::kDriving) {
    // Dead reckoning on the command sent last tick.
    leg_remaining_m_ -= std::abs(last_command_.linear_mps) * dt_s;
    if (leg_remaining_m_ <= 0.0) phase_ = DrivePhase::kTurning;  // re-evaluate
  }
  if (phase_ == DrivePhase::kTurning) {
    if (std::abs(error_rad) < options_.stop_and_go_align_rad) {
      phase_ = DrivePhase::kDriving;
      leg_remaining_m_ = options_.stop_and_go_step_m;
    } else {
      out.command.linear_mps = 0.0;  // turn on the spot
      return;
    }
  }
  // Driving the leg: straight at the scaled speed, heading held.
  out.command.linear_mps =
      std::max(out.command.linear_mps, 0.25 * options_.max_linear_mps);
}

}  // namespace ltnav::engine
