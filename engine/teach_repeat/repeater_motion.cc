// The Repeater's motion: the median direction, the pursuit's direction,
// Eq. 9's speed law with the PID heading controller, coasting, the search
// pattern and stop-and-go (see repeater.h).

#include <algorithm>
#include <cmath>
#include <vector>

#include "engine/teach_repeat/repeater.h"
#include "engine/vision/matcher.h"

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
  // leg's; Eq. 9's K counts both. The steering directions likewise.
  std::vector<AzEl> directions;
  std::vector<AzEl> steering;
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
    steering.push_back(e.steer_in_route);
  }
  out.k = valid;
  out.n = n_latest;
  // An azimuth in the route frame as a heading error in the body frame.
  const auto in_body = [this](double azimuth_rad) {
    const Eigen::Vector3d planar_in_route(std::cos(azimuth_rad),
                                          std::sin(azimuth_rad), 0.0);
    const Eigen::Vector3d planar_in_body =
        route_from_body_.transpose() * planar_in_route;
    return std::atan2(planar_in_body.y(), planar_in_body.x());
  };
  double error_rad = 0.0;
  steer_error_rad_ = 0.0;
  if (!directions.empty()) {
    const AzEl median = MedianHeading(directions);
    const AzEl steer = MedianHeading(steering);
    error_rad = in_body(median.azimuth_rad);
    steer_error_rad_ = in_body(steer.azimuth_rad);
    out.has_direction = true;
    out.homing_azimuth_rad = error_rad;
    out.homing_elevation_rad = median.elevation_rad;
    if (window_.back().valid) {
      last_median_azimuth_in_route_ = steer.azimuth_rad;
      direction_odometry_ = odometry_;
    }
  }
  return error_rad;
}

const Repeater::Reference& Repeater::PursuitReference(int viewframe) {
  for (const auto& [index, reference] : pursuit_refs_) {
    if (index == viewframe) return reference;
  }
  // The route goes one way: the oldest is the one passed longest ago.
  while (static_cast<int>(pursuit_refs_.size()) >
         options_.pursuit_max_viewframes) {
    pursuit_refs_.pop_front();
  }
  pursuit_refs_.emplace_back(viewframe, Reference{});
  LoadReference(viewframe, pursuit_refs_.back().second);
  return pursuit_refs_.back().second;
}

Status Repeater::PursuitDirection(const Observation& observation,
                                  FrameEstimate& frame, RepeatTelemetry& out) {
  const int count = static_cast<int>(order_.size());
  if (options_.pursuit_m <= 0.0 || route_left_m_.empty() || !odometry_ ||
      !leg_odometry_ || !have_rotation_ || step_ == 0 || step_ + 1 >= count ||
      indistinct_target_) {
    return Status();
  }
  // How far the target is ahead by the wheels; negative once past it.
  const double to_target = route_left_m_[step_ - 1] - route_left_m_[step_] +
                           leg_owed_m_ -
                           DrivenBetween(*leg_odometry_, *odometry_);
  if (to_target >= options_.pursuit_m) return Status();
  const int last = std::min(count - 1, step_ + options_.pursuit_max_viewframes);
  int pursued = last;
  for (int s = step_ + 1; s <= last; ++s) {
    if (to_target + route_left_m_[step_] - route_left_m_[s] >=
        options_.pursuit_m) {
      pursued = s;
      break;
    }
  }
  std::vector<Descriptor> current;
  current.reserve(observation.landmarks.size());
  for (const LandmarkObservation& l : observation.landmarks) {
    current.push_back(l.descriptor);
  }
  const Reference& reference = PursuitReference(order_[pursued]);
  std::vector<BearingMatch> matches;
  std::vector<Bearing> observed;
  std::vector<char> local;
  std::vector<char> synthetic;
  for (const DescriptorMatch& m :
       MatchDescriptors(reference.descriptors, current, options_.match)) {
    matches.push_back(reference.Pair(m, observation));
    observed.push_back(matches.back().bearing_in_current);
    local.push_back(reference.local[m.reference_index]);
    synthetic.push_back(0);
  }
  // This frame's rotation anchors it: the same route frame.
  ZinfEstimate estimate;
  Result<bool> anchored = EstimateAnchored(route_from_body_, matches, observed,
                                           local, synthetic, estimate);
  if (!anchored) return anchored.error();
  if (*anchored && estimate.has_homing_direction()) {
    frame.pursuit_direction = estimate.homing_direction_in_reference;
    out.pursuit_viewframe = order_[pursued];
  }
  return Status();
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
