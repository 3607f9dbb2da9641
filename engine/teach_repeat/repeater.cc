#include "engine/teach_repeat/repeater.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "engine/common/check.h"
#include "engine/geometry/rotation.h"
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
    case RepeatMode::kSearching:
      return "searching";
    case RepeatMode::kGaveUp:
      return "gave_up";
  }
  return "unknown";
}

std::string_view DrivePhaseName(DrivePhase phase) {
  switch (phase) {
    case DrivePhase::kContinuous:
      return "continuous";
    case DrivePhase::kTurning:
      return "turning";
    case DrivePhase::kDriving:
      return "driving";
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
  if (translation_levels < 1) {
    return InvalidArgument("translation_levels must be >= 1, got " +
                               std::to_string(translation_levels),
                           "/translation_levels");
  }
  if (Status s = Positive("stop_and_go_align_rad", stop_and_go_align_rad); !s) {
    return s;
  }
  if (Status s = Positive("stop_and_go_step_m", stop_and_go_step_m); !s) {
    return s;
  }
  if (Status s = Positive("search_width_m", search_width_m); !s) return s;
  if (Status s = Positive("search_speed_mps", search_speed_mps); !s) return s;
  if (min_translation_landmarks < 0) {
    return InvalidArgument("min_translation_landmarks must be >= 0, got " +
                               std::to_string(min_translation_landmarks),
                           "/min_translation_landmarks");
  }
  if (min_arrival_matches < 0) {
    return InvalidArgument("min_arrival_matches must be >= 0, got " +
                               std::to_string(min_arrival_matches),
                           "/min_arrival_matches");
  }
  if (search_max_loops < 0) {
    return InvalidArgument("search_max_loops must be >= 0, got " +
                               std::to_string(search_max_loops),
                           "/search_max_loops");
  }
  if (Status s = Positive("max_linear_mps", max_linear_mps); !s) return s;
  if (Status s = Positive("max_angular_radps", max_angular_radps); !s) return s;
  if (!(stop_heading_rad > 0.0 && stop_heading_rad <= kPi)) {
    return InvalidArgument("stop_heading_rad must be in (0, pi], got " +
                               std::to_string(stop_heading_rad),
                           "/stop_heading_rad");
  }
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
  if (!(delta_t_trim >= 0.0 && delta_t_trim <= 0.9)) {
    return InvalidArgument(
        "delta_t_trim must be in [0, 0.9], got " + std::to_string(delta_t_trim),
        "/delta_t_trim");
  }
  if (switch_confirm_frames < 1) {
    return InvalidArgument("switch_confirm_frames must be >= 1, got " +
                               std::to_string(switch_confirm_frames),
                           "/switch_confirm_frames");
  }
  if (at_reference_frames < 1) {
    return InvalidArgument("at_reference_frames must be >= 1, got " +
                               std::to_string(at_reference_frames),
                           "/at_reference_frames");
  }
  if (!(switch_leg_ratio >= 0.0 && switch_leg_ratio <= 1.0)) {
    return InvalidArgument("switch_leg_ratio must be in [0, 1], got " +
                               std::to_string(switch_leg_ratio),
                           "/switch_leg_ratio");
  }
  if (delta_t_smoothing < 1) {
    return InvalidArgument("delta_t_smoothing must be >= 1, got " +
                               std::to_string(delta_t_smoothing),
                           "/delta_t_smoothing");
  }
  if (Status s =
          NonNegative("switch_relative_delta_t", switch_relative_delta_t);
      !s) {
    return s;
  }
  if (Status s = NonNegative("goal_relative_delta_t", goal_relative_delta_t);
      !s) {
    return s;
  }
  if (!(passed_rise > 1.0 && std::isfinite(passed_rise))) {
    return InvalidArgument("passed_rise must be finite and > 1, got " +
                               std::to_string(passed_rise),
                           "/passed_rise");
  }
  if (arrival_settle.count() <= 0) {
    return InvalidArgument("arrival_settle_s must be > 0, got " +
                               std::to_string(ToSeconds(arrival_settle)),
                           "/arrival_settle_s");
  }
  if (!(goal_slow_ratio >= 0.0 && goal_slow_ratio <= 1.0)) {
    return InvalidArgument("goal_slow_ratio must be in [0, 1], got " +
                               std::to_string(goal_slow_ratio),
                           "/goal_slow_ratio");
  }
  if (!(goal_slow_min_fraction > 0.0 && goal_slow_min_fraction <= 1.0)) {
    return InvalidArgument("goal_slow_min_fraction must be in (0, 1], got " +
                               std::to_string(goal_slow_min_fraction),
                           "/goal_slow_min_fraction");
  }
  if (Status s = NonNegative("coast_max_m", coast_max_m); !s) return s;
  if (!(coast_speed_fraction > 0.0 && coast_speed_fraction <= 1.0)) {
    return InvalidArgument("coast_speed_fraction must be in (0, 1], got " +
                               std::to_string(coast_speed_fraction),
                           "/coast_speed_fraction");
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
  reference_local_.clear();
  std::vector<int32_t> nodes;
  map_->BranchNodes(order_[step_], &nodes);
  // Lowest nodes holding landmarks count (an empty root does not).
  const int branch = static_cast<int>(nodes.size());
  int first_local = branch;
  int levels = 0;
  int64_t count = 0;
  while (first_local > 0 && (levels < options_.translation_levels ||
                             count < options_.min_translation_landmarks)) {
    --first_local;
    const auto size =
        static_cast<int64_t>(map_->node_landmarks(nodes[first_local]).size());
    count += size;
    levels += size > 0 ? 1 : 0;
  }
  // A landmark stored again lower down (the teacher does so once its
  // bearing has moved, see TeacherOptions::max_stored_parallax_rad) is
  // taken from the deepest copy: the bearing of this viewframe, and one
  // reference per landmark for the ratio test.
  std::vector<const Landmark*> all;
  std::vector<int> all_depth;
  for (int d = 0; d < branch; ++d) {
    for (const Landmark& l : map_->node_landmarks(nodes[d])) {
      all.push_back(&l);
      all_depth.push_back(d);
    }
  }
  std::vector<char> superseded(all.size(), 0);
  for (size_t i = 0; i < all.size(); ++i) {
    for (size_t j = all.size(); j-- > i + 1;) {
      if (all_depth[j] == all_depth[i]) break;  // same node: distinct
      if (HammingDistance(all[i]->descriptor, all[j]->descriptor) <=
          options_.match.max_distance_bits) {
        superseded[i] = 1;
        break;
      }
    }
  }
  size_t next = 0;
  for (int d = 0; d < branch; ++d) {
    const int32_t node = nodes[d];
    const bool local = d >= first_local;
    const bool prior = !local || map_->node_depth(node) < options_.prior_levels;
    for (const Landmark& l : map_->node_landmarks(node)) {
      if (superseded[next++]) continue;
      reference_descriptors_.push_back(l.descriptor);
      reference_bearings_.push_back(l.bearing_in_route());
      reference_prior_.push_back(prior ? 1 : 0);
      reference_local_.push_back(local ? 1 : 0);
    }
  }
}

void Repeater::SwitchViewframe(Timestamp stamp, SwitchReason reason,
                               RepeatTelemetry& out) {
  out.switch_reason = reason;
  out.switched_from = order_[step_];
  // The directions of the leg just ended stand for the route's direction
  // until the new target's come in (Eq. 9's confidence does not restart
  // at every viewframe), unless the robot passed the viewframe: then they
  // point back.
  if (reason == SwitchReason::kTurnedBack) window_.clear();
  ResetLeg();
  integral_ = 0.0;
  last_error_rad_.reset();
  switch_stamp_ = stamp;
  turn_back_blocked_ = true;
  mode_ = RepeatMode::kFollowing;  // a switch is a re-acquired route too
  if (step_ + 1 == static_cast<int>(order_.size())) {
    mode_ = RepeatMode::kGoalReached;
    return;
  }
  const int left_node = map_->viewframe(order_[step_]).end_node;
  ++step_;
  // The same landmarks as the viewframe just reached (a map pruned down to
  // its endpoints): nothing tells the two places apart, so there is no
  // direction to it (lost, then the search and a stop), never a goal
  // "reached" where the start is.
  indistinct_target_ = map_->viewframe(order_[step_]).end_node == left_node;
  LoadViewframe();
}

void Repeater::ResetLeg() {
  delta_history_.clear();
  leg_start_delta_ = 0.0;
  leg_frames_ = 0;
  below_switch_frames_ = 0;
  at_reference_run_ = 0;
  leg_min_delta_.reset();
  leg_mark_delta_.reset();
  leg_near_ = false;
}

namespace {

// Eq. 1 over the lowest (1 - trim) share of the per-landmark costs.
double TrimmedDeltaT(const std::vector<Bearing>& reference,
                     const std::vector<Bearing>& now, double b, double trim) {
  std::vector<double> costs(reference.size());
  for (size_t i = 0; i < reference.size(); ++i) {
    costs[i] = PseudoHuber(1.0 - reference[i].dot(now[i]), b);
  }
  const size_t keep = std::max<size_t>(
      1, static_cast<size_t>(
             std::ceil((1.0 - trim) * static_cast<double>(costs.size()))));
  std::nth_element(costs.begin(), costs.begin() + static_cast<long>(keep - 1),
                   costs.end());
  double sum = 0.0;
  for (size_t i = 0; i < keep; ++i) sum += costs[i];
  return sum / static_cast<double>(keep);
}

// Synthetic far landmarks standing in for a missing far set (see Step).
constexpr int kSyntheticFar = 12;

// A smoothed δ_t this far below the last mark is a new minimum for
// RepeaterOptions::arrival_settle.
constexpr double kClearlyLower = 0.8;

double Median(std::deque<double> values) {
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  return n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

// The rotation about the vertical (the route frame's z) by `yaw_rad`.
Eigen::Matrix3d YawRotation(double yaw_rad) {
  return RotationFromAxisAngle(Eigen::Vector3d::UnitZ(), yaw_rad);
}

}  // namespace

Result<RepeatTelemetry> Repeater::Step(
    const Observation& observation,
    const std::optional<TeachOdometry>& odometry) {
  const Timestamp stamp = observation.stamp;
  if (last_stamp_ && stamp < *last_stamp_) {
    return InvalidArgument("observation stamp goes back in time", "/stamp");
  }
  if (odometry &&
      !(std::isfinite(odometry->x_m) && std::isfinite(odometry->y_m) &&
        std::isfinite(odometry->yaw_rad))) {
    return InvalidArgument("odometry must be finite", "/odometry");
  }
  odometry_ = odometry;
  const double dt_s = last_stamp_ ? ToSeconds(stamp - *last_stamp_) : 0.0;
  if (!last_stamp_) switch_stamp_ = stamp;  // the start counts as a switch
  last_stamp_ = stamp;
  if (!last_direction_stamp_) last_direction_stamp_ = stamp;

  RepeatTelemetry out;
  out.stamp = stamp;
  out.viewframe_count = map_->viewframe_count();
  if (mode_ == RepeatMode::kGoalReached || mode_ == RepeatMode::kGaveUp) {
    out.mode = mode_;  // terminal: stopped
    out.viewframe = order_[step_];
    out.step = mode_ == RepeatMode::kGoalReached
                   ? static_cast<int>(order_.size())
                   : step_;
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
  std::vector<char> local;
  // The measured bearing of each match: the second pass below replaces an
  // upper node's by its prediction.
  std::vector<Bearing> observed;
  matches.reserve(matched.size());
  observed.reserve(matched.size());
  for (const DescriptorMatch& m : matched) {
    BearingMatch b;
    b.bearing_in_reference = reference_bearings_[m.reference_index];
    b.bearing_in_current =
        observation.landmarks[m.current_index].bearing_in_body;
    b.prior_far = reference_prior_[m.reference_index] != 0;
    matches.push_back(b);
    observed.push_back(b.bearing_in_current);
    local.push_back(reference_local_[m.reference_index]);
    out.local_matches += reference_local_[m.reference_index];
  }
  out.matches = static_cast<int>(matches.size());
  Result<ZinfEstimate> estimate = zinf_.Estimate(matches);
  if (!estimate) return estimate.error();
  // No far set this frame (a sparse aisle: 25–40 matches, racks hiding the
  // far walls): with odometry, and within coast_max_m of the last rotation
  // Z∞ found (as far as coasting trusts the wheels), that rotation turned
  // by the wheels' yaw stands in for the far set, as synthetic far
  // landmarks placed where it predicts them, so the near matches still
  // give a direction. They carry no translation and are never reported.
  std::vector<char> synthetic(matches.size(), 0);
  bool odometry_rotation = false;
  if (!estimate->has_rotation() && have_rotation_ && odometry_ &&
      rotation_odometry_ && options_.coast_max_m > 0.0 &&
      std::hypot(odometry_->x_m - rotation_odometry_->x_m,
                 odometry_->y_m - rotation_odometry_->y_m) <
          options_.coast_max_m) {
    const Eigen::Matrix3d predicted =
        route_from_body_at_rotation_ *
        YawRotation(odometry_->yaw_rad - rotation_odometry_->yaw_rad);
    std::vector<BearingMatch> with = matches;
    for (int j = 0; j < kSyntheticFar; ++j) {
      BearingMatch b;
      b.bearing_in_reference = BearingFromAzEl(2.0 * kPi * j / kSyntheticFar,
                                               j % 2 == 0 ? 0.3 : -0.3);
      b.bearing_in_current =
          (predicted.transpose() * b.bearing_in_reference).normalized();
      b.prior_far = true;
      with.push_back(b);
    }
    Result<ZinfEstimate> anchored = zinf_.Estimate(with);
    if (!anchored) return anchored.error();
    if (anchored->has_rotation()) {
      for (int j = 0; j < kSyntheticFar; ++j) {
        observed.push_back(with[matches.size() + j].bearing_in_current);
        local.push_back(0);
        synthetic.push_back(1);
      }
      matches = std::move(with);
      estimate = std::move(anchored);
      odometry_rotation = true;
    }
  }
  // Translation from the local nodes only (see the header): the upper
  // nodes' far inliers join where the rotation puts them.
  if (estimate->has_rotation() && out.local_matches < out.matches) {
    std::vector<BearingMatch> second;
    std::vector<char> second_local;
    std::vector<Bearing> second_observed;
    std::vector<char> second_synthetic;
    for (size_t i = 0; i < matches.size(); ++i) {
      if (!local[i]) continue;
      second.push_back(matches[i]);
      second_local.push_back(1);
      second_observed.push_back(observed[i]);
      second_synthetic.push_back(0);
    }
    const Eigen::Matrix3d current_from_reference =
        estimate->reference_from_current.transpose();
    for (int i : estimate->far_inliers) {
      if (local[i]) continue;
      BearingMatch b = matches[i];
      b.bearing_in_current =
          (current_from_reference * b.bearing_in_reference).normalized();
      b.prior_far = true;
      second.push_back(b);
      second_local.push_back(0);
      second_observed.push_back(observed[i]);
      second_synthetic.push_back(synthetic[i]);
    }
    Result<ZinfEstimate> refined = zinf_.Estimate(second);
    if (!refined) return refined.error();
    if (refined->has_rotation()) {
      estimate = std::move(refined);
      matches = std::move(second);
      local = std::move(second_local);
      observed = std::move(second_observed);
      synthetic = std::move(second_synthetic);
    } else {
      // The rotation stands; the local landmarks gave no direction.
      estimate->status = ZinfStatus::kTooFewMatches;
      estimate->near_inliers.clear();
    }
  }
  out.zinf_status = estimate->status;
  int synthetic_inliers = 0;
  if (estimate->has_rotation()) {
    route_from_body_ = estimate->reference_from_current;
    have_rotation_ = true;
    if (!odometry_rotation) {
      // The wheels' prediction is no new anchor for the next one.
      route_from_body_at_rotation_ = route_from_body_;
      rotation_odometry_ = odometry_;
    }
    const Eigen::Matrix3d body_from_route = route_from_body_.transpose();
    out.used.reserve(estimate->far_inliers.size() +
                     estimate->near_inliers.size());
    for (const std::vector<int>* set :
         {&estimate->far_inliers, &estimate->near_inliers}) {
      for (int i : *set) {
        if (synthetic[i]) {
          ++synthetic_inliers;
          continue;
        }
        out.used.push_back(
            {observed[i],
             (body_from_route * matches[i].bearing_in_reference).normalized(),
             set == &estimate->far_inliers});
      }
    }
  }

  else if (have_rotation_ && odometry_ && rotation_odometry_) {
    // No rotation this frame: the last one, turned as the wheels turned.
    route_from_body_ =
        route_from_body_at_rotation_ *
        YawRotation(odometry_->yaw_rad - rotation_odometry_->yaw_rad);
  }

  WindowEntry entry;
  entry.step = step_;
  if (estimate->has_homing_direction() && !indistinct_target_) {
    entry.valid = true;
    entry.direction_in_route =
        AzElFromBearing(estimate->homing_direction_in_reference);
    entry.n = static_cast<int>(estimate->far_inliers.size() +
                               estimate->near_inliers.size()) -
              synthetic_inliers;
    last_direction_stamp_ = stamp;
  }
  window_.push_back(entry);
  while (static_cast<int>(window_.size()) > options_.k_max) window_.pop_front();

  // δ_t (Eq. 1), rotation-compensated, over Z∞'s inliers among the local
  // landmarks: over all matches the few wrong ones dominate it
  // (Pseudo-Huber grows linearly), and upper-node bearings were recorded
  // elsewhere.
  bool have_delta = false;
  if (estimate->has_rotation()) {
    std::vector<Bearing> reference;
    std::vector<Bearing> now;
    for (const std::vector<int>* set :
         {&estimate->far_inliers, &estimate->near_inliers}) {
      for (int i : *set) {
        if (!local[i]) continue;
        reference.push_back(matches[i].bearing_in_reference);
        now.push_back(route_from_body_ * matches[i].bearing_in_current);
      }
    }
    if (!reference.empty()) {
      out.delta_t = TrimmedDeltaT(reference, now, options_.huber_b,
                                  options_.delta_t_trim);
      have_delta = true;
    }
  }
  // The leg's δ_t: smoothed, where it began (the largest smoothed value of
  // the leg's first frames) and its minimum since.
  const bool at_goal_target = step_ + 1 == static_cast<int>(order_.size());
  if (have_delta && out.local_matches >= options_.min_arrival_matches) {
    delta_history_.push_back(out.delta_t);
    while (static_cast<int>(delta_history_.size()) > options_.delta_t_smoothing)
      delta_history_.pop_front();
    const double smoothed = Median(delta_history_);
    ++leg_frames_;
    if (leg_frames_ <= options_.delta_t_smoothing)
      leg_start_delta_ = std::max(leg_start_delta_, smoothed);
    const int settled = std::min(options_.delta_t_smoothing, 3);
    if (static_cast<int>(delta_history_.size()) >= settled) {
      if (!leg_min_delta_ || smoothed < *leg_min_delta_)
        leg_min_delta_ = smoothed;
      // Settling restarts only on a clear new minimum, not on the noise
      // floor's wander.
      if (!leg_mark_delta_ || smoothed < kClearlyLower * *leg_mark_delta_) {
        leg_mark_delta_ = smoothed;
        leg_min_stamp_ = stamp;
      }
    }
    out.delta_t_smoothed = smoothed;
  }
  // Frames in a row of this leg with δ_t below the absolute switch
  // threshold, and below switch_leg_ratio of the leg's start (one frame of
  // noise is no arrival; nor is a δ_t that was this low all along).
  if (have_delta && out.local_matches >= options_.min_arrival_matches &&
      out.delta_t < options_.switch_delta_t &&
      (options_.switch_leg_ratio <= 0.0 ||
       out.delta_t < options_.switch_leg_ratio * leg_start_delta_)) {
    ++below_switch_frames_;
  } else {
    below_switch_frames_ = 0;
  }
  if (leg_min_delta_) {
    const double absolute =
        at_goal_target ? options_.goal_delta_t : options_.switch_delta_t;
    const double relative = at_goal_target ? options_.goal_relative_delta_t
                                           : options_.switch_relative_delta_t;
    if (*leg_min_delta_ < absolute ||
        (leg_frames_ > options_.delta_t_smoothing &&
         *leg_min_delta_ < relative * leg_start_delta_)) {
      leg_near_ = true;
    }
    out.leg_min_delta_t = *leg_min_delta_;
  }
  out.leg_start_delta_t = leg_start_delta_;
  const bool passed_minimum =
      leg_near_ && leg_min_delta_ &&
      (out.delta_t_smoothed > options_.passed_rise * *leg_min_delta_ ||
       stamp - leg_min_stamp_ >= options_.arrival_settle);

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

  // Switching (§V-B). Not while searching: the route is not re-acquired
  // until a direction is back.
  if (turn_back_blocked_) {
    const bool timed_out = stamp - switch_stamp_ >= options_.turn_back_block;
    const bool matches_heading =
        out.has_direction && options_.heading_match_rad > 0.0 &&
        std::abs(error_rad) < options_.heading_match_rad;
    if (timed_out || matches_heading) turn_back_blocked_ = false;
  }
  // A viewframe on the way is reached when δ_t falls below switch_delta_t
  // or Z∞ sees no translation (at once), or when δ_t passed its minimum
  // near it (the relative rule). The goal only when δ_t passed its minimum
  // near it, or the robot passed it (turned back): the absolute and the
  // at-reference rules only say it is near, and the robot slows down for
  // it.
  SwitchReason reason = SwitchReason::kNone;
  const bool can_arrive =
      !indistinct_target_ && out.local_matches >= options_.min_arrival_matches;
  const bool turned_back = !turn_back_blocked_ && !searching_ &&
                           out.has_direction &&
                           std::abs(error_rad) > options_.turn_back_rad;
  if (can_arrive && estimate->status == ZinfStatus::kNoTranslation) {
    ++at_reference_run_;
  } else {
    at_reference_run_ = 0;
  }
  const bool at_reference = options_.switch_at_reference &&
                            at_reference_run_ >= options_.at_reference_frames;
  if (at_goal_target) {
    // Z∞ sees no translation: the robot is where the sensor can no longer
    // tell it from the goal; not lost (it coasts on, or waits, until δ_t
    // settles).
    if (at_reference) {
      leg_near_ = true;
      last_direction_stamp_ = stamp;
    }
    if (can_arrive && passed_minimum) {
      reason = SwitchReason::kSimilarity;
    } else if (turned_back) {
      reason = SwitchReason::kTurnedBack;
    }
  } else if (can_arrive && have_delta &&
             (below_switch_frames_ >= options_.switch_confirm_frames ||
              passed_minimum)) {
    reason = SwitchReason::kSimilarity;
  } else if (at_reference) {
    reason = SwitchReason::kAtReference;
  } else if (turned_back) {
    reason = SwitchReason::kTurnedBack;
  }
  out.turn_back_blocked = turn_back_blocked_;
  if (reason != SwitchReason::kNone) {
    out.reacquired = searching_;
    searching_ = false;
    phase_ = options_.drive_mode == DriveMode::kStopAndGo
                 ? DrivePhase::kTurning
                 : DrivePhase::kContinuous;
    SwitchViewframe(stamp, reason, out);
    last_direction_stamp_ = stamp;
    // No direction to the new target yet: keep going this tick on the way
    // (continuous drive); stand still at the goal and after turning back.
    if (mode_ == RepeatMode::kGoalReached ||
        reason == SwitchReason::kTurnedBack ||
        options_.drive_mode != DriveMode::kContinuous) {
      last_command_ = MotionCommand{};
    }
    out.command = last_command_;
    out.mode = mode_;
    out.drive_phase = phase_;
    out.viewframe = order_[step_];
    out.step = mode_ == RepeatMode::kGoalReached
                   ? static_cast<int>(order_.size())
                   : step_;
    return out;
  }
  out.viewframe = order_[step_];
  out.step = step_;

  out.without_direction = stamp - *last_direction_stamp_;
  if (!out.has_direction && !searching_ &&
      out.without_direction < options_.lost_timeout && CoastCommand(out)) {
    last_command_ = out.command;
    out.mode = mode_;
    return out;
  }
  if (!out.has_direction) {
    if (searching_ || out.without_direction >= options_.lost_timeout) {
      if (options_.search_max_loops == 0) {
        mode_ = RepeatMode::kLost;
      } else if (SearchCommand(dt_s, out)) {
        mode_ = RepeatMode::kSearching;
      } else {
        mode_ = RepeatMode::kGaveUp;
        out.command = MotionCommand{};
      }
    }
    last_command_ = out.command;
    out.mode = mode_;
    return out;  // stop (or search) and keep looking
  }
  if (searching_) {
    // Re-acquired: the window holds only fresh directions.
    out.reacquired = true;
    searching_ = false;
    search_elapsed_s_ = 0.0;
    integral_ = 0.0;
    last_error_rad_.reset();
    if (options_.drive_mode == DriveMode::kStopAndGo) {
      phase_ = DrivePhase::kTurning;
    }
  }
  mode_ = RepeatMode::kFollowing;
  out.mode = mode_;

  // Eq. 9 and the PID heading controller under the speed limit.
  out.speed_scale =
      static_cast<double>(out.k) / options_.k_max *
      std::min(static_cast<double>(n_latest) / options_.n_max, 1.0);
  // Slowing down for the goal, on the distance ratio δ_t tells.
  if (at_goal_target && options_.goal_slow_ratio > 0.0 &&
      leg_start_delta_ > 0.0 && out.delta_t_smoothed > 0.0) {
    const double ratio =
        std::pow(std::min(out.delta_t_smoothed / leg_start_delta_, 1.0), 0.25);
    out.speed_scale *= std::clamp(ratio / options_.goal_slow_ratio,
                                  options_.goal_slow_min_fraction, 1.0);
  } else if (at_goal_target && options_.goal_slow_ratio > 0.0 && leg_near_) {
    out.speed_scale *= options_.goal_slow_min_fraction;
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
      options_.max_linear_mps * out.speed_scale *
      std::max(0.0, (std::cos(error_rad) - cos_stop) / (1.0 - cos_stop));
  if (options_.drive_mode == DriveMode::kStopAndGo) {
    StopAndGoCommand(error_rad, dt_s, out);
  }
  last_command_ = out.command;
  out.drive_phase = phase_;
  return out;
}

bool Repeater::CoastCommand(RepeatTelemetry& out) {
  if (options_.coast_max_m <= 0.0 || !odometry_ || !direction_odometry_ ||
      !last_median_azimuth_in_route_ || !have_rotation_ ||
      options_.drive_mode != DriveMode::kContinuous) {
    return false;
  }
  const double driven_m = std::hypot(odometry_->x_m - direction_odometry_->x_m,
                                     odometry_->y_m - direction_odometry_->y_m);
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
      options_.max_linear_mps * options_.coast_speed_fraction *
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
