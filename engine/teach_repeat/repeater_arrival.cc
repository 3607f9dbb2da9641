// The Repeater's arrival rules: the leg's δ_t and when a target counts as
// reached (see repeater.h).

#include <algorithm>
#include <cmath>
#include <deque>
#include <optional>

#include "engine/teach_repeat/repeater.h"

namespace ltnav::engine {
namespace {

// A smoothed δ_t this far below the last mark is a new minimum for
// RepeaterOptions::arrival_settle.
constexpr double kClearlyLower = 0.8;

double Median(std::deque<double> values) {
  std::sort(values.begin(), values.end());
  const size_t n = values.size();
  return n % 2 == 1 ? values[n / 2] : 0.5 * (values[n / 2 - 1] + values[n / 2]);
}

}  // namespace

bool Repeater::TrackLeg(bool have_delta, Timestamp stamp,
                        RepeatTelemetry& out) {
  // The leg's δ_t: smoothed, where it began (the largest smoothed value of
  // the leg's first frames) and its minimum since.
  const bool at_goal_target = this->at_goal_target();
  if (const std::optional<double> left = RouteLeftM()) out.route_left_m = *left;
  if (have_delta && out.local_matches >= options_.min_arrival_matches) {
    delta_history_.push_back(out.delta_t);
    while (static_cast<int>(delta_history_.size()) > options_.delta_t_smoothing)
      delta_history_.pop_front();
    const double smoothed = Median(delta_history_);
    ++leg_frames_;
    // On the goal leg the start counts only medians of `settled` frames or
    // more: the first frames against a new target are the ones most often
    // off (a single frame 5–100× its neighbours), and one such frame as
    // the start made the relative rule say "near" at once, metres short
    // of a goal in the open. On the way, where an early switch costs
    // little, the first frames count as before (a median of them there
    // slowed tune-corridor's repeat from 1.1× to 2.4× the teach's time).
    const int settled = std::min(options_.delta_t_smoothing, 3);
    if (leg_frames_ <= options_.delta_t_smoothing &&
        (!at_goal_target ||
         static_cast<int>(delta_history_.size()) >= settled)) {
      leg_start_delta_ = std::max(leg_start_delta_, smoothed);
    }
    if (static_cast<int>(delta_history_.size()) >= settled) {
      if (!leg_min_delta_ || smoothed < *leg_min_delta_)
        leg_min_delta_ = smoothed;
      // Settling restarts only on a clear new minimum, not on the noise
      // floor's wander.
      if (!leg_mark_delta_ || smoothed < kClearlyLower * *leg_mark_delta_) {
        leg_mark_delta_ = smoothed;
        leg_min_stamp_ = stamp;
        leg_min_odometry_ = odometry_;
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
    // On the way the absolute threshold says near only where δ_t also fell
    // to switch_leg_ratio of the leg's start, as for the switch itself:
    // where the landmarks are far δ_t is below it all along, and "near"
    // there let the settling rule switch within a second, metres short.
    const bool absolute_counts =
        at_goal_target || options_.switch_leg_ratio <= 0.0 ||
        *leg_min_delta_ < options_.switch_leg_ratio * leg_start_delta_;
    if ((*leg_min_delta_ < absolute && absolute_counts) ||
        (leg_frames_ > options_.delta_t_smoothing &&
         *leg_min_delta_ < relative * leg_start_delta_)) {
      leg_near_ = true;
    }
    out.leg_min_delta_t = *leg_min_delta_;
  }
  out.leg_start_delta_t = leg_start_delta_;
  const bool settled_far_enough =
      !at_goal_target || options_.goal_slow_distance_m <= 0.0 ||
      options_.arrival_settle_m <= 0.0 || !odometry_ || !leg_min_odometry_ ||
      DrivenBetween(*leg_min_odometry_, *odometry_) >=
          options_.arrival_settle_m;
  return leg_near_ && leg_min_delta_ &&
         (out.delta_t_smoothed > options_.passed_rise * *leg_min_delta_ ||
          (stamp - leg_min_stamp_ >= options_.arrival_settle &&
           settled_far_enough));
}

SwitchReason Repeater::Arrival(ZinfStatus status, bool have_delta,
                               bool passed_minimum, double error_rad,
                               Timestamp stamp, RepeatTelemetry& out) {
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
  if (can_arrive && status == ZinfStatus::kNoTranslation) {
    ++at_reference_run_;
  } else {
    at_reference_run_ = 0;
  }
  const bool at_reference = options_.switch_at_reference &&
                            at_reference_run_ >= options_.at_reference_frames;
  if (at_goal_target()) {
    // Z∞ sees no translation: the robot is where the sensor can no longer
    // tell it from the goal; not lost (it coasts on, or waits, until δ_t
    // settles).
    if (at_reference) {
      leg_near_ = true;
      last_direction_stamp_ = stamp;
    }
    // The wheels say the goal is still ahead: δ_t's minimum is not it.
    const std::optional<double> left = RouteLeftM();
    const bool short_by_wheels = options_.goal_slow_distance_m > 0.0 &&
                                 options_.goal_announce_left_m > 0.0 && left &&
                                 *left > options_.goal_announce_left_m;
    if (can_arrive && passed_minimum && !short_by_wheels) {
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
  return reason;
}

}  // namespace ltnav::engine
