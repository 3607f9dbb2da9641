#include "engine/teach_repeat/repeater.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "engine/common/check.h"
#include "engine/ltmap/similarity.h"

namespace ltnav::engine {
namespace {

Status Prefixed(Status status, const std::string& prefix) {
  if (status) return status;
  Error error = status.error();
  error.pointer = prefix + error.pointer;
  error.message = prefix.substr(1) + "." + error.message;
  return error;
}

Status Positive(const char* name, double value) {
  if (value > 0.0 && std::isfinite(value)) return OkStatus();
  return InvalidArgument(std::string(name) + " must be finite and > 0, got " +
                             std::to_string(value),
                         std::string("/") + name);
}

Status NonNegative(const char* name, double value) {
  if (value >= 0.0 && std::isfinite(value)) return OkStatus();
  return InvalidArgument(std::string(name) + " must be finite and >= 0, got " +
                             std::to_string(value),
                         std::string("/") + name);
}

}  // namespace

std::string_view RepeatModeName(RepeatMode mode) {
  switch (mode) {
    case RepeatMode::kFollowing:
      return "following";
    case RepeatMode::kGoalReached:
      return "goal_reached";
    case RepeatMode::kLost:
      return "lost";
  }
  return "unknown";
}

std::string_view SwitchReasonName(SwitchReason reason) {
  switch (reason) {
    case SwitchReason::kNone:
      return "none";
    case SwitchReason::kSimilarity:
      return "similarity";
    case SwitchReason::kAtReference:
      return "at_reference";
    case SwitchReason::kTurnedBack:
      return "turned_back";
  }
  return "unknown";
}

Status RepeaterOptions::Validate() const {
  if (Status s = Prefixed(match.Validate(), "/match"); !s) return s;
  if (Status s = Prefixed(zinf.Validate(), "/zinf"); !s) return s;
  if (k_max < 1) {
    return InvalidArgument("k_max must be >= 1, got " + std::to_string(k_max),
                           "/k_max");
  }
  if (n_max < 1) {
    return InvalidArgument("n_max must be >= 1, got " + std::to_string(n_max),
                           "/n_max");
  }
  if (prior_levels < 0) {
    return InvalidArgument(
        "prior_levels must be >= 0, got " + std::to_string(prior_levels),
        "/prior_levels");
  }
  if (Status s = Positive("max_linear_mps", max_linear_mps); !s) return s;
  if (Status s = Positive("max_angular_radps", max_angular_radps); !s) return s;
  if (Status s = NonNegative("heading_kp", heading_kp); !s) return s;
  if (Status s = NonNegative("heading_ki", heading_ki); !s) return s;
  if (Status s = NonNegative("heading_kd", heading_kd); !s) return s;
  if (Status s = NonNegative("heading_integral_limit_rad_s",
                             heading_integral_limit_rad_s);
      !s) {
    return s;
  }
  if (Status s = NonNegative("switch_delta_t", switch_delta_t); !s) return s;
  if (Status s = NonNegative("goal_delta_t", goal_delta_t); !s) return s;
  if (Status s = Positive("huber_b", huber_b); !s) return s;
  if (!(turn_back_rad > 0.0 && turn_back_rad <= kPi)) {
    return InvalidArgument("turn_back_rad must be in (0, pi], got " +
                               std::to_string(turn_back_rad),
                           "/turn_back_rad");
  }
  if (turn_back_block.count() < 0) {
    return InvalidArgument("turn_back_block_s must be >= 0, got " +
                               std::to_string(ToSeconds(turn_back_block)),
                           "/turn_back_block_s");
  }
  if (Status s = NonNegative("heading_match_rad", heading_match_rad); !s) {
    return s;
  }
  if (lost_timeout.count() <= 0) {
    return InvalidArgument("lost_timeout_s must be > 0, got " +
                               std::to_string(ToSeconds(lost_timeout)),
                           "/lost_timeout_s");
  }
  return OkStatus();
}

Result<Repeater> Repeater::Create(const LtMap& map,
                                  const RepeaterOptions& options,
                                  uint64_t seed) {
  if (Status valid = options.Validate(); !valid) return valid.error();
  if (!map.complete()) {
    return FailedPrecondition("the map is not complete (teaching unfinished)");
  }
  if (map.viewframe_count() < 2) {
    return FailedPrecondition("a route needs at least 2 viewframes, got " +
                              std::to_string(map.viewframe_count()));
  }
  return Repeater(map, options, seed);
}

Repeater::Repeater(const LtMap& map, const RepeaterOptions& options,
                   uint64_t seed)
    : map_(&map), options_(options), zinf_(options.zinf, seed) {
  for (int k = 0; k < map.viewframe_count(); ++k) order_.push_back(k);
  if (options.direction == RepeatDirection::kReverse) {
    std::reverse(order_.begin(), order_.end());
  }
  LoadViewframe();
}

void Repeater::LoadViewframe() {
  reference_descriptors_.clear();
  reference_bearings_.clear();
  reference_prior_.clear();
  std::vector<int32_t> nodes;
  map_->BranchNodes(order_[step_], &nodes);
  for (int32_t node : nodes) {
    const bool prior = map_->node_depth(node) < options_.prior_levels;
    for (const Landmark& l : map_->node_landmarks(node)) {
      reference_descriptors_.push_back(l.descriptor);
      reference_bearings_.push_back(l.bearing_in_route());
      reference_prior_.push_back(prior ? 1 : 0);
    }
  }
}

void Repeater::SwitchViewframe(Timestamp stamp, SwitchReason reason,
                               RepeatTelemetry& out) {
  out.switch_reason = reason;
  out.switched_from = order_[step_];
  window_.clear();
  integral_ = 0.0;
  last_error_rad_.reset();
  switch_stamp_ = stamp;
  turn_back_blocked_ = true;
  mode_ = RepeatMode::kFollowing;  // a switch is a re-acquired route too
  if (step_ + 1 == static_cast<int>(order_.size())) {
    mode_ = RepeatMode::kGoalReached;
    return;
  }
  ++step_;
  LoadViewframe();
}

Result<RepeatTelemetry> Repeater::Step(const Observation& observation) {
  const Timestamp stamp = observation.stamp;
  if (last_stamp_ && stamp < *last_stamp_) {
    return InvalidArgument("observation stamp goes back in time", "/stamp");
  }
  const double dt_s = last_stamp_ ? ToSeconds(stamp - *last_stamp_) : 0.0;
  if (!last_stamp_) switch_stamp_ = stamp;  // the start counts as a switch
  last_stamp_ = stamp;
  if (!last_direction_stamp_) last_direction_stamp_ = stamp;

  RepeatTelemetry out;
  out.stamp = stamp;
  out.viewframe_count = map_->viewframe_count();
  if (mode_ == RepeatMode::kGoalReached) {
    out.mode = mode_;
    out.viewframe = order_[step_];
    out.step = static_cast<int>(order_.size());
    return out;
  }

  // Z∞ against the current viewframe (§V-B).
  std::vector<Descriptor> current;
  current.reserve(observation.landmarks.size());
  for (const LandmarkObservation& l : observation.landmarks) {
    current.push_back(l.descriptor);
  }
  const std::vector<DescriptorMatch> matched =
      MatchDescriptors(reference_descriptors_, current, options_.match);
  std::vector<BearingMatch> matches;
  matches.reserve(matched.size());
  for (const DescriptorMatch& m : matched) {
    BearingMatch b;
    b.bearing_in_reference = reference_bearings_[m.reference_index];
    b.bearing_in_current =
        observation.landmarks[m.current_index].bearing_in_body;
    b.prior_far = reference_prior_[m.reference_index] != 0;
    matches.push_back(b);
  }
  out.matches = static_cast<int>(matches.size());
  Result<ZinfEstimate> estimate = zinf_.Estimate(matches);
  if (!estimate) return estimate.error();
  out.zinf_status = estimate->status;
  if (estimate->has_rotation()) {
    route_from_body_ = estimate->reference_from_current;
    have_rotation_ = true;
  }

  WindowEntry entry;
  if (estimate->has_homing_direction()) {
    entry.valid = true;
    entry.direction_in_route =
        AzElFromBearing(estimate->homing_direction_in_reference);
    entry.n = static_cast<int>(estimate->far_inliers.size() +
                               estimate->near_inliers.size());
    last_direction_stamp_ = stamp;
  }
  window_.push_back(entry);
  while (static_cast<int>(window_.size()) > options_.k_max) window_.pop_front();

  // δ_t (Eq. 1), rotation-compensated, over Z∞'s inliers: over all
  // matches the few wrong ones dominate it (Pseudo-Huber grows linearly).
  bool have_delta = false;
  if (estimate->has_rotation()) {
    std::vector<Bearing> reference;
    std::vector<Bearing> now;
    for (const std::vector<int>* set :
         {&estimate->far_inliers, &estimate->near_inliers}) {
      for (int i : *set) {
        reference.push_back(matches[i].bearing_in_reference);
        now.push_back(route_from_body_ * matches[i].bearing_in_current);
      }
    }
    if (!reference.empty()) {
      Result<double> delta = DeltaT(reference, now, options_.huber_b);
      LTNAV_CHECK(delta.has_value()) << delta.error().message;
      out.delta_t = *delta;
      have_delta = true;
    }
  }

  // The median direction (Eq. 7–8), expressed in the body frame.
  std::vector<AzEl> directions;
  int n_latest = 0;
  for (const WindowEntry& e : window_) {
    if (!e.valid) continue;
    directions.push_back(e.direction_in_route);
    n_latest = e.n;
  }
  out.k = static_cast<int>(directions.size());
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
  }

  // Switching (§V-B).
  if (turn_back_blocked_) {
    const bool timed_out = stamp - switch_stamp_ >= options_.turn_back_block;
    const bool matches_heading =
        out.has_direction && options_.heading_match_rad > 0.0 &&
        std::abs(error_rad) < options_.heading_match_rad;
    if (timed_out || matches_heading) turn_back_blocked_ = false;
  }
  SwitchReason reason = SwitchReason::kNone;
  const bool at_goal_target = step_ + 1 == static_cast<int>(order_.size());
  const double arrival_delta_t =
      at_goal_target ? options_.goal_delta_t : options_.switch_delta_t;
  if (have_delta && out.delta_t < arrival_delta_t) {
    reason = SwitchReason::kSimilarity;
  } else if (options_.switch_at_reference &&
             estimate->status == ZinfStatus::kNoTranslation) {
    reason = SwitchReason::kAtReference;
  } else if (!turn_back_blocked_ && out.has_direction &&
             std::abs(error_rad) > options_.turn_back_rad) {
    reason = SwitchReason::kTurnedBack;
  }
  out.turn_back_blocked = turn_back_blocked_;
  if (reason != SwitchReason::kNone) {
    SwitchViewframe(stamp, reason, out);
    last_direction_stamp_ = stamp;
    out.mode = mode_;
    out.viewframe = order_[step_];
    out.step = mode_ == RepeatMode::kGoalReached
                   ? static_cast<int>(order_.size())
                   : step_;
    return out;  // no direction to the new target yet: stand still one tick
  }
  out.viewframe = order_[step_];
  out.step = step_;

  out.without_direction = stamp - *last_direction_stamp_;
  if (!out.has_direction) {
    mode_ = out.without_direction >= options_.lost_timeout ? RepeatMode::kLost
                                                           : mode_;
    out.mode = mode_;
    return out;  // stop and keep looking
  }
  mode_ = RepeatMode::kFollowing;
  out.mode = mode_;

  // Eq. 9 and the PID heading controller under the speed limit.
  out.speed_scale =
      static_cast<double>(out.k) / options_.k_max *
      std::min(static_cast<double>(n_latest) / options_.n_max, 1.0);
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
  out.command.linear_mps = options_.max_linear_mps * out.speed_scale *
                           std::max(0.0, std::cos(error_rad));
  return out;
}

}  // namespace ltnav::engine
