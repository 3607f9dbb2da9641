#include "engine/teach_repeat/repeater.h"

#include <algorithm>
#include <cmath>
#include <optional>
#include <string>
#include <utility>

#include "engine/common/validate.h"
#include "engine/vision/matcher.h"

namespace ltnav::engine {
namespace {

// Metres driven since `start`: by the wheels' odometry from `from` when
// both readings are there, else at `mps` for the time since.
double DrivenSince(const std::optional<TeachOdometry>& from,
                   const std::optional<TeachOdometry>& now, Timestamp start,
                   Timestamp stamp, double mps) {
  return from && now ? DrivenBetween(*from, *now)
                     : ToSeconds(stamp - start) * mps;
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
    case RepeatMode::kYielding:
      return "yielding";
    case RepeatMode::kBackingOff:
      return "backing_off";
    case RepeatMode::kBlocked:
      return "blocked";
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
  const Range pi_range = OpenClosed(0.0, kPi).Shown("0", "π");
  return FirstError({
      Nested("match", match.Validate()),
      Nested("zinf", zinf.Validate()),
      RequireAtLeast("k_max", k_max, 1),
      RequireAtLeast("n_max", n_max, 1),
      RequireAtLeast("prior_levels", prior_levels, 0),
      RequireAtLeast("translation_levels", translation_levels, 1),
      RequirePositive("stop_and_go_align_rad", stop_and_go_align_rad),
      RequirePositive("stop_and_go_step_m", stop_and_go_step_m),
      RequirePositive("search_width_m", search_width_m),
      RequirePositive("search_speed_mps", search_speed_mps),
      RequireAtLeast("min_translation_landmarks", min_translation_landmarks, 0),
      RequireAtLeast("min_arrival_matches", min_arrival_matches, 0),
      RequireAtLeast("search_max_loops", search_max_loops, 0),
      RequirePositive("max_linear_mps", max_linear_mps),
      RequirePositive("max_angular_radps", max_angular_radps),
      RequireInRange("stop_heading_rad", stop_heading_rad, pi_range),
      RequireNonNegative("heading_kp", heading_kp),
      RequireNonNegative("heading_ki", heading_ki),
      RequireNonNegative("heading_kd", heading_kd),
      RequireNonNegative("heading_integral_limit_rad_s",
                         heading_integral_limit_rad_s),
      RequireNonNegative("switch_delta_t", switch_delta_t),
      RequireNonNegative("goal_delta_t", goal_delta_t),
      RequirePositive("huber_b", huber_b),
      RequireInRange("turn_back_rad", turn_back_rad, pi_range),
      RequireNonNegative("turn_back_block_s", ToSeconds(turn_back_block)),
      RequireNonNegative("heading_match_rad", heading_match_rad),
      RequireInRange("delta_t_trim", delta_t_trim, Closed(0.0, 0.9)),
      RequireAtLeast("switch_confirm_frames", switch_confirm_frames, 1),
      RequireAtLeast("at_reference_frames", at_reference_frames, 1),
      RequireInRange("switch_leg_ratio", switch_leg_ratio, Closed(0.0, 1.0)),
      RequireAtLeast("delta_t_smoothing", delta_t_smoothing, 1),
      RequireNonNegative("switch_relative_delta_t", switch_relative_delta_t),
      RequireNonNegative("goal_relative_delta_t", goal_relative_delta_t),
      RequireFinite("passed_rise", passed_rise),
      Require(passed_rise > 1.0, "passed_rise", "> 1", passed_rise),
      RequirePositive("arrival_settle_s", ToSeconds(arrival_settle)),
      RequireNonNegative("arrival_settle_m", arrival_settle_m),
      RequireInRange("goal_slow_ratio", goal_slow_ratio, Closed(0.0, 1.0)),
      RequireInRange("goal_slow_min_fraction", goal_slow_min_fraction,
                     OpenClosed(0.0, 1.0)),
      RequireNonNegative("goal_approach_mps", goal_approach_mps),
      RequireAtLeast("goal_approach_legs", goal_approach_legs, 1),
      RequireNonNegative("goal_slow_distance_m", goal_slow_distance_m),
      RequireNonNegative("goal_announce_left_m", goal_announce_left_m),
      RequireInRange("goal_slow_distance_min_fraction",
                     goal_slow_distance_min_fraction, OpenClosed(0.0, 1.0)),
      RequireNonNegative("coast_max_m", coast_max_m),
      RequireInRange("coast_speed_fraction", coast_speed_fraction,
                     OpenClosed(0.0, 1.0)),
      RequirePositive("lost_timeout_s", ToSeconds(lost_timeout)),
      RequireAtLeast("neighbour_rotation_viewframes",
                     neighbour_rotation_viewframes, 0),
      RequireAtLeast("direction_lookahead_viewframes",
                     direction_lookahead_viewframes, 0),
      RequireNonNegative("pursuit_m", pursuit_m),
      RequireAtLeast("pursuit_max_viewframes", pursuit_max_viewframes, 1),
      RequirePositive("stall_timeout_s", ToSeconds(stall_timeout)),
      RequireNonNegative("stall_slide_m", stall_slide_m),
      RequireNonNegative("stall_yield_s", ToSeconds(stall_yield)),
      RequirePositive("stall_retry_mps", stall_retry_mps),
      RequireNonNegative("stall_retry_m", stall_retry_m),
      RequireNonNegative("back_off_m", back_off_m),
      RequirePositive("back_off_mps", back_off_mps),
      RequireAtLeast("stall_retries", stall_retries, 0),
  });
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
  bool positions = true;
  for (int k : order_) positions = positions && map.viewframe(k).has_position;
  if (positions) {
    route_left_m_.assign(order_.size(), 0.0);
    for (int s = static_cast<int>(order_.size()) - 2; s >= 0; --s) {
      const Eigen::Vector3d leg =
          map.viewframe(order_[s + 1]).position_in_route -
          map.viewframe(order_[s]).position_in_route;
      route_left_m_[s] = route_left_m_[s + 1] + leg.head<2>().norm();
    }
  }
  LoadViewframe();
}

void Repeater::LoadViewframe() {
  LoadReference(order_[step_], target_);
  neighbours_.clear();
  neighbours_loaded_ = false;
  ahead_.clear();
  ahead_loaded_ = false;
}

void Repeater::LoadReference(int viewframe, Reference& out) const {
  out = Reference{};
  std::vector<int32_t> nodes;
  map_->BranchNodes(viewframe, &nodes);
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
      out.descriptors.push_back(l.descriptor);
      out.bearings.push_back(l.bearing_in_route());
      out.prior.push_back(prior ? 1 : 0);
      out.local.push_back(local ? 1 : 0);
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
  // Announced before the wheels drove the leg: the rest is still ahead
  // (not when the robot turned back: it passed the viewframe).
  leg_owed_m_ = reason == SwitchReason::kTurnedBack ? 0.0 : LegLeftM();
  leg_odometry_ = odometry_;
  stall_back_offs_ = 0;  // progress: a stall here is a new obstacle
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

bool Repeater::StallHeld(const std::optional<Timestamp>& stalled_since,
                         Timestamp stamp, Timestamp from) {
  if (!stalled_since) {
    stall_since_.reset();
    stall_count_from_.reset();
    stall_count_odometry_.reset();
    return false;
  }
  if (stall_since_ != stalled_since) {  // a new stall
    stall_since_ = stalled_since;
    stall_count_from_ = stalled_since;
    stall_count_odometry_ = odometry_;
  }
  // Slid along it: the wheels are slowed, not held; count afresh.
  if (options_.stall_slide_m > 0.0 && odometry_ && stall_count_odometry_ &&
      DrivenBetween(*stall_count_odometry_, *odometry_) >=
          options_.stall_slide_m) {
    stall_count_from_ = stamp;
    stall_count_odometry_ = odometry_;
  }
  return stamp - std::max(*stall_count_from_, from) >= options_.stall_timeout;
}

void Repeater::BeginRetry(Timestamp stamp, double distance_m) {
  retrying_ = true;
  retry_start_ = stamp;
  retry_odometry_ = odometry_;
  retry_m_ = distance_m;
}

void Repeater::CapRetrySpeed(RepeatTelemetry& out) const {
  if (!retrying_) return;
  out.command.linear_mps =
      std::min(out.command.linear_mps, options_.stall_retry_mps);
}

bool Repeater::StallCommand(const std::optional<Timestamp>& stalled_since,
                            Timestamp stamp, RepeatTelemetry& out) {
  const bool yield = options_.stall_yield > Duration::zero();
  const auto stop = [&](RepeatMode mode) {
    mode_ = mode;
    out.command = MotionCommand{};
    out.stall_back_offs = stall_back_offs_;
    out.stall_retrying = retrying_;
    return true;
  };
  // Follow again, with the heading controller afresh.
  const auto follow_again = [&] {
    mode_ = RepeatMode::kFollowing;
    integral_ = 0.0;
    last_error_rad_.reset();
  };
  if (yielding_) {
    // Standing still the base hears no stall: not listened to.
    StallHeld(std::nullopt, stamp, stamp);
    if (stamp - yield_start_ < options_.stall_yield) {
      return stop(RepeatMode::kYielding);
    }
    yielding_ = false;
    follow_again();
    BeginRetry(stamp, options_.stall_retry_m);
  }
  // Held for stall_timeout; while backing off or in a retry, counted from
  // its start (the stall that began it may take a frame to clear, and a
  // base that stays pressed reports it all along).
  const Timestamp from = backing_off_ ? back_off_start_
                         : retrying_  ? retry_start_
                                      : Timestamp{};
  const bool stalled = StallHeld(stalled_since, stamp, from);
  out.stalled = stalled;
  if (stalled) {
    const bool tried = retrying_ || !yield;
    if (backing_off_ || (tried && stall_back_offs_ >= options_.stall_retries)) {
      backing_off_ = false;
      retrying_ = false;
      return stop(RepeatMode::kBlocked);
    }
    searching_ = false;
    phase_ = options_.drive_mode == DriveMode::kStopAndGo
                 ? DrivePhase::kTurning
                 : DrivePhase::kContinuous;
    if (!tried) {
      // Stop and wait: a person steps aside.
      yielding_ = true;
      yield_start_ = stamp;
      return stop(RepeatMode::kYielding);
    }
    // Still there after the wait: back off.
    retrying_ = false;
    backing_off_ = true;
    back_off_start_ = stamp;
    back_off_odometry_ = odometry_;
    ++stall_back_offs_;
  }
  out.stall_back_offs = stall_back_offs_;
  if (backing_off_) {
    const double backed_m =
        DrivenSince(back_off_odometry_, odometry_, back_off_start_, stamp,
                    options_.back_off_mps);
    if (backed_m < options_.back_off_m) {
      mode_ = RepeatMode::kBackingOff;
      out.command = MotionCommand{-options_.back_off_mps, 0.0};
      return true;
    }
    // Backed off: follow again (gently after a yield), with the heading
    // controller afresh.
    backing_off_ = false;
    follow_again();
    if (yield) BeginRetry(stamp, options_.back_off_m + options_.stall_retry_m);
  }
  if (retrying_) {
    const double driven_m =
        DrivenSince(retry_odometry_, odometry_, retry_start_, stamp,
                    options_.stall_retry_mps);
    // Got through: the obstacle is gone.
    if (driven_m >= retry_m_) retrying_ = false;
  }
  out.stall_retrying = retrying_;
  return false;
}

void Repeater::ResetLeg() {
  delta_history_.clear();
  leg_start_delta_ = 0.0;
  leg_frames_ = 0;
  below_switch_frames_ = 0;
  at_reference_run_ = 0;
  leg_min_delta_.reset();
  leg_mark_delta_.reset();
  leg_min_odometry_.reset();
  leg_near_ = false;
}

Result<RepeatTelemetry> Repeater::Step(
    const Observation& observation,
    const std::optional<TeachOdometry>& odometry,
    std::optional<Timestamp> stalled_since) {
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
  if (!leg_odometry_) leg_odometry_ = odometry;
  const double dt_s = last_stamp_ ? ToSeconds(stamp - *last_stamp_) : 0.0;
  if (!last_stamp_) switch_stamp_ = stamp;  // the start counts as a switch
  last_stamp_ = stamp;
  if (!last_direction_stamp_) last_direction_stamp_ = stamp;

  RepeatTelemetry out;
  out.stamp = stamp;
  out.viewframe_count = map_->viewframe_count();
  if (finished()) {
    out.mode = mode_;  // terminal: stopped
    out.viewframe = order_[step_];
    out.step = mode_ == RepeatMode::kGoalReached
                   ? static_cast<int>(order_.size())
                   : step_;
    return out;
  }

  // Z∞ against the current viewframe (§V-B), the direction into the
  // window, δ_t and the leg.
  Result<FrameEstimate> frame = Estimate(observation, out);
  if (!frame) return frame.error();
  // A stall stops the push (yield, back off, or blocked): the estimate
  // keeps the rotation current, the leg and its arrival wait.
  if (StallCommand(stalled_since, stamp, out)) {
    last_command_ = out.command;
    last_direction_stamp_ = stamp;  // not lost while yielding, backing off
    out.mode = mode_;
    out.viewframe = order_[step_];
    out.step = step_;
    return out;
  }
  if (Status s = PursuitDirection(observation, *frame, out); !s) {
    return s.error();
  }
  PushDirection(*frame, stamp);
  const bool have_delta = DeltaT(*frame, out);
  const bool passed_minimum = TrackLeg(have_delta, stamp, out);
  const double error_rad = MedianDirection(out);

  // Switching (§V-B).
  const SwitchReason reason = Arrival(frame->estimate.status, have_delta,
                                      passed_minimum, error_rad, stamp, out);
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
    CapRetrySpeed(out);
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
    CapRetrySpeed(out);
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
  FollowCommand(steer_error_rad_, dt_s, out);
  CapRetrySpeed(out);
  last_command_ = out.command;
  out.drive_phase = phase_;
  return out;
}

}  // namespace ltnav::engine
