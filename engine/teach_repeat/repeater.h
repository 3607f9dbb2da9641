#pragma once

// Repeating a taught route (paper §V-B, engine/README.md): the robot moves from
// viewframe to viewframe, forward along the route or reversed back to its
// origin. Per frame: the current landmarks are matched against the current
// viewframe's (the branch's union; the upper nodes are Z∞'s far priors), Z∞
// gives the rotation against the route frame and the homing direction; the
// circular median over the last K directions (Eq. 7–8) is scaled by
// confidence (Eq. 9) and drives a PID heading controller under a speed limit.
// The next viewframe is taken when δ_t (Eq. 1) falls below its threshold, or
// Z∞ finds the flow within noise (at the reference), or the direction turns
// by more than 90° against the heading (the viewframe was passed); the last
// rule is blocked for a timeout after each switch, or until the heading
// matches. The goal is the last viewframe in travel order.
//
// Arrival relative to the leg (an addition to the paper): δ_t is a trimmed
// mean (the largest per-landmark costs left out: a moved table, a group
// of wrong matches), smoothed by a median over a few frames; a target is
// also reached once the smoothed δ_t fell below a share of its value where
// the leg began (at the previous viewframe; on the goal leg a median of at
// least three frames, never one frame alone) and then stopped falling (rose
// above a multiple of its minimum, or set no clear new minimum for
// arrival_settle). Moved furniture keeps δ_t above any absolute threshold
// at the goal, but not from having its minimum there. The goal is
// announced only that way, or when the robot passed it (turned back): the
// absolute goal_delta_t (off by default) and Z∞'s "no translation" only
// say it is near, because in the open both hold well short of it. On the
// way, the absolute switch_delta_t counts only where δ_t also fell to a
// share of its value at the leg's start (switch_leg_ratio), for the switch
// and for "near" alike: an absolute δ_t means a distance in proportion to
// the scene's range. On the goal leg the
// speed falls with the distance ratio δ_t gives ((δ_t / δ_t at the leg's
// start)^(1/4)), so the minimum is not overshot; and with the base's
// odometry and a map with positions, over the route's last metres by the
// distance the wheels say is left (see goal_slow_distance_m), which also
// holds the goal's announcement while much of the route is left.
//
// Eq. 9's K counts the directions of the leg just ended too (they stand
// for the route's direction until the new target's come in), so the robot
// does not slow down at every viewframe; the median uses the new target's
// directions as soon as there is one. A turn-back switch clears them.
//
// Odometry (optional, the base's wheel odometry): between rotation
// estimates the rotation is the last one turned by the wheels' yaw; without
// a direction the robot coasts on the last median direction for at most
// coast_max_m (a person passing close by, a run of noisy frames), then
// stops and waits as before. A frame without a far set (Z∞ found no
// rotation: a sparse aisle, racks hiding the far walls) is estimated again
// with synthetic far landmarks placed where the last rotation, turned by
// the wheels' yaw, predicts them, within coast_max_m of that rotation: the
// near matches still give a direction (tune-warehouse: lost half-way in
// every run without it). They are never reported in `used` nor counted in
// Eq. 9's n.
//
// A target without a far set and no rotation to turn (the start of a leg,
// without odometry, or further than coast_max_m from the last one): the
// rotation is taken from the neighbouring viewframes of the route instead
// (up to neighbour_rotation_viewframes on either side, nearest first, the
// first one Z∞ finds a rotation against). Every stored bearing is in the
// one route frame, so Z∞ against any viewframe gives the robot's rotation
// against the route frame, with no chaining; that rotation then places the
// synthetic far landmarks for the target as above, and is an anchor for
// the wheels' yaw like one found against the target. At a leg's start the
// robot stands at its first target, and a map taught slowly (many
// viewframes a few centimetres apart, few landmarks new at each) can leave
// that viewframe with no consistent far set while its neighbours have one:
// without this the robot stood, went lost and gave up where it stood.
// It cannot help where the scene itself is one-sided (the robot against a
// wall sees landmarks in less than half the horizon): then no viewframe
// gives a far set from there. Off by default (not yet measured on the
// tuning worlds).
//
// Looking ahead (an addition to the paper): a frame whose target gives no
// homing direction (Z∞ sees no translation against it, or has too few
// matches) takes the direction to the nearest of the next
// direction_lookahead_viewframes viewframes that gives one, anchored by
// this frame's rotation; the target and its arrival rules stay. Where
// viewframes come every few centimetres (a 1 m passage whose walls change
// their look at every step) every target is "at the reference" on arrival
// and the robot otherwise had no direction most of the time.
//
// Deviation from the paper: the median window holds directions in the route
// frame (Z∞ gives the rotation each frame), and is expressed in the body frame
// with the latest rotation; a window of body-frame directions lags behind
// every turn of the robot.
//
// Which landmarks inform what (§V-B, §III): a stored landmark's bearing is
// the one measured at the viewframe where its node was created, so only the
// lowest `translation_levels` nodes of the branch (the end node: bearings
// of the current viewframe) enter the homing direction and δ_t; the upper
// nodes are far priors for the rotation only. Z∞ runs twice: on the whole
// branch for the rotation, then on the local landmarks plus the far inliers
// of the upper nodes, the latter placed where that rotation predicts them
// (no parallax), so they anchor the rotation but carry no translation.
//
// Lost (§V-B): no direction for lost_timeout → the "lying 8" search pattern
// (two circles of search_width_m / 4 radius, left then right) while still
// matching every frame; a direction re-acquires the route and following
// resumes. After search_max_loops figure-eights without one the robot stops
// for good (RepeatMode::kGaveUp). search_max_loops 0: stop and wait
// (RepeatMode::kLost) instead of searching.
//
// A target whose landmarks are those of the viewframe just reached (a map
// pruned down to its two endpoints, both at the root) cannot be told from
// it: it gives no direction and no arrival, so the robot goes lost,
// searches and stops, instead of "reaching" the goal at the start.
//
// Drive modes: continuous (velocity control every frame) or stop-and-go
// (turn on the spot to the median direction, drive stop_and_go_step_m
// straight, stop, re-evaluate), as the paper's two modes.

#include <Eigen/Core>
#include <cstdint>
#include <deque>
#include <optional>
#include <string_view>
#include <utility>
#include <vector>

#include "engine/common/angles.h"
#include "engine/common/observation.h"
#include "engine/common/result.h"
#include "engine/common/time.h"
#include "engine/geometry/bearing.h"
#include "engine/ltmap/lt_map.h"
#include "engine/teach_repeat/teacher.h"
#include "engine/vision/matcher.h"
#include "engine/zinf/zinf_estimator.h"

namespace ltnav::engine {

enum class RepeatDirection { kForward, kReverse };

enum class RepeatMode {
  kFollowing,
  kGoalReached,  // stopped at the last viewframe
  kLost,         // no direction for lost_timeout: stopped, still looking
  kSearching,    // lost: driving the search pattern, still looking
  kGaveUp,       // the search found nothing: stopped for good
  kYielding,     // the base stalled: stopped, waiting before a retry
  kBackingOff,   // stalled again after waiting: backing off, then a retry
  kBlocked,      // stalled again after backing off: stopped for good
};

enum class DriveMode { kContinuous, kStopAndGo };

// Stop-and-go phases (DriveMode::kStopAndGo).
enum class DrivePhase { kContinuous, kTurning, kDriving };

enum class SwitchReason {
  kNone,
  kSimilarity,   // δ_t below the threshold (Eq. 1)
  kAtReference,  // Z∞: the flow is within noise
  kTurnedBack,   // the direction turned by more than turn_back_rad
};

std::string_view RepeatModeName(RepeatMode mode);
std::string_view DrivePhaseName(DrivePhase phase);
std::string_view SwitchReasonName(SwitchReason reason);

struct RepeaterOptions {
  MatchOptions match;
  ZinfEstimator::Options zinf;
  RepeatDirection direction = RepeatDirection::kForward;
  // Eq. 7–9: the median window holds the directions of the last k_max
  // frames; n_max landmarks make one direction fully trusted.
  int k_max = 5;
  // 50, not 100: in a sparse corridor (tune-corridor, 50–70 inliers) 100
  // held the robot at 0.6 of its speed limit, 1.7–2.0× the teach's time;
  // with 50 it takes 1.3–1.4× and stays on the path (0.03–0.04 m).
  // Scaling it to what the target viewframe holds (n_max from 0.2–0.45 ×
  // its landmarks, where the inliers are typically 0.4 × them) was
  // measured and not kept (`ltnav experiment --trims 0,2 --seeds 3
  // --seed-base 1`, `--direction reverse --trims 0`): tune-warehouse went
  // from 2.35× to 1.86–2.04× at trim 0 and reverse from 2/3 to 3/3, but
  // tune-doorways went from 3/3 to 0/3 forward and reverse at trim 0
  // (driven faster through its 1 m passages the robot overshot viewframes,
  // matched 6–9 landmarks instead of 11–17 and was still following at 3×
  // the teach's time): there the slowness is the confidence rule doing
  // its work, not a crawl.
  int n_max = 50;
  // Landmarks of nodes with depth < prior_levels are far priors for Z∞.
  int prior_levels = 2;
  // The lowest nodes of the branch whose landmarks give the homing
  // direction and δ_t (their bearings were measured at or near this
  // viewframe): at least translation_levels nodes (>= 1), and more, upwards,
  // until they hold min_translation_landmarks.
  int translation_levels = 1;
  int min_translation_landmarks = 50;
  // Arrival (δ_t, at the reference) needs this many matches among them:
  // fewer say nothing about where the robot is.
  int min_arrival_matches = 15;
  DriveMode drive_mode = DriveMode::kContinuous;
  // Stop-and-go: turn until the heading error is below this, then drive
  // this far, stop and re-evaluate.
  double stop_and_go_align_rad = DegToRad(10.0);
  double stop_and_go_step_m = 0.15;
  double max_linear_mps = 0.4;  // the speed limit
  // Forward speed falls with the heading error e as
  // (cos e − cos stop_heading_rad) / (1 − cos stop_heading_rad), 0 from
  // stop_heading_rad on (turn on the spot). Near a viewframe the median
  // window lags the fast-turning direction to it; under the plain cos e of
  // a unicycle law the robot then circles the viewframe at its turning
  // radius without reaching it (seen on indoor-lab). In (0, π].
  double stop_heading_rad = DegToRad(60.0);
  double max_angular_radps = DegToRad(60.0);
  // PID on the heading error (rad → rad/s).
  double heading_kp = 1.5;
  double heading_ki = 0.0;
  double heading_kd = 0.05;
  double heading_integral_limit_rad_s = 0.5;
  // Pursuit (an addition to the paper): the heading is steered to a point
  // about pursuit_m ahead along the route rather than to a target much
  // closer. While the target is less than pursuit_m ahead by the wheels
  // (the leg's length by the viewframes' positions, plus what earlier legs
  // left undriven, less what the wheels drove since the leg began;
  // negative once they drove past it), the heading follows the direction
  // to the first viewframe after the target at least pursuit_m ahead (at
  // most pursuit_max_viewframes past it; Z∞ against it, anchored by this
  // frame's rotation), in its own median window; where Z∞ gives none, the
  // target's. The target, its arrival rules, the turn-back rule and Eq. 9
  // keep the target's direction; coasting keeps the steered one. Homing
  // to a point d ahead turns by atan(y / d) for a lateral offset y: with
  // viewframes 3–15 cm apart (passages, doorways) that gain is 7–30 per
  // metre, and under the turn-rate limit and the median's lag the heading
  // swung by ±0.5 rad (tune-doorways), the forward speed fell with it (the
  // cos law above), and a direction to a point 5 cm off flipped by ±π from
  // frame to frame. Only the spacing of the positions is used (the
  // wheels' odometry on a real base: its scale, not its frame). A map
  // without positions, a base without odometry, or the goal leg: the
  // target's direction. 0: off, the default. 0.3 m was measured on the
  // tuning worlds with the viewframes' true positions stored (mild change,
  // trims 0 and −2, forward and reverse, 3 seeds; off → on):
  // path error fell on tune-corridor (forward trim 0: 0.065 → 0.027 m,
  // 1.87 → 1.20× the teach's time), tune-doorways (0.046 → 0.026 m,
  // 2.72 → 2.46×), tune-service-passage (reverse: 2/3 → 3/3 goals,
  // 21 → 3 contacts) and tune-atrium-loop; tune-park and indoor-lab
  // unchanged within noise (indoor-lab forward 1.45 → 1.53×);
  // tune-lobby-corridor and tune-warehouse still end at the time limit
  // (slow in the sparse lobby, Eq. 9, and targets announced late). With
  // the wheels' positions stored, as a real base stores them, and the
  // "near" rule that needs the leg's share, 0.3 m lost goals (trim 0, mild,
  // seeds 1–3, off → 0.3: indoor-lab reverse 3/3 → 1/3, tune-doorways
  // reverse 2/3 → 1/3; clean tune-doorways forward seed 1 ends at the time
  // limit 70 % along) while it still halved the path error in tune-corridor
  // and tune-service-passage; so it stays off until it holds with them.
  double pursuit_m = 0.0;
  int pursuit_max_viewframes = 12;
  // Viewframe switching.
  // δ_t below switch_delta_t (Eq. 1) in switch_confirm_frames frames in a
  // row (>= 1), each also below switch_leg_ratio of δ_t where the leg
  // began (in [0, 1]; 0: off): arrived. δ_t grows with (distance / range
  // of the landmarks)⁴, so one absolute threshold means 0.1 m in a 3 m
  // room and 1–3 m among trees 5–20 m away, where it was met at once and
  // viewframes were skipped in cascades (tune-park: switches 0.5–3.5 m
  // early, the goal announced 2–3.4 m short). The share of the leg's own
  // start makes the rule scale-free: it holds only where δ_t fell by
  // 20× along the leg (about half the distance, δ_t ∝ d⁴), never on a
  // leg's first frame, and never in a scene whose δ_t is near its noise
  // floor all along (then Z∞'s "no translation" and the turn-back rule
  // switch). The same share holds for the "near" of the relative rules
  // (once near, δ_t's passed minimum is an arrival): tune-park's δ_t was
  // 5e-8 to 3e-7 from 4 m to 0.2 m short of a viewframe, below
  // switch_delta_t all along, so "near" held at once and δ_t "passed" its
  // minimum (none new for arrival_settle) 1–4 m short; now Z∞'s "no
  // translation" reaches most of them (tune-park, mild change, 3 seeds,
  // trims 0 and −2, both directions: distance from the viewframe at the
  // switch, median 0.36 → 0.15 m, 90th percentile 1.6 → 0.54 m). On all
  // tuning worlds: goals 79 → 83 of 108, median goal error 0.114 →
  // 0.110 m, path error 0.059 m either way, repeat time 1.96 → 2.00× the
  // teach's. outdoor-campus still switches about 0.56 m short (its δ_t
  // does fall: the share of the leg's start is met about half-way, and a
  // leg that began short of its viewframe began further out).
  double switch_delta_t = 3e-7;
  int switch_confirm_frames = 1;
  double switch_leg_ratio = 0.05;
  // Z∞ "no translation" (at the reference) counts after this many frames
  // in a row (>= 1): a single such frame comes from noise metres short of
  // a viewframe whose landmarks are all far (the tune-park origin).
  int at_reference_frames = 2;
  // The goal is a key location (§V-A): δ_t below this (or the relative
  // rule below) only says the goal is near; it is announced once δ_t has
  // passed its minimum (see the header). 0 (off, the default): any
  // absolute value is met where the goal's landmarks are far (3e-8, the
  // former default, is about the δ_t of bearing noise alone, and held
  // 2.8 m from the tune-park origin); the relative rule and Z∞ say near.
  double goal_delta_t = 0.0;
  double huber_b = 0.01;
  // Robust δ_t: this share of the largest per-landmark costs is left out
  // of the mean (a moved table, a mismatched group keep δ_t from ever
  // falling otherwise). In [0, 0.9]; 0: Eq. 1 as is.
  double delta_t_trim = 0.2;
  // δ_t is smoothed by a median over this many frames for the relative
  // rules (>= 1).
  int delta_t_smoothing = 5;
  // Arrival relative to the leg: the smoothed δ_t against the target fell
  // below this share of its value where the leg began (the previous
  // viewframe), and then stopped falling. 0: off.
  double switch_relative_delta_t = 0.05;
  double goal_relative_delta_t = 0.01;
  // Stopped falling: the smoothed δ_t rose above passed_rise × its leg
  // minimum (> 1), or set no new minimum for arrival_settle.
  double passed_rise = 3.0;
  Duration arrival_settle = std::chrono::milliseconds(1000);
  // With goal_slow_distance_m on and odometry, settling on the goal leg
  // also needs this far driven since the last new minimum: the robot is
  // slow there, and a second at a fifth of the speed limit is 8 cm, over
  // which δ_t against far landmarks need not fall by a fifth, so time
  // alone announced tune-park's goal a metre short. 0: time only.
  double arrival_settle_m = 0.1;
  // On the goal leg the speed falls with the estimated distance ratio
  // (δ_t / δ_t at the leg's start)^(1/4) below goal_slow_ratio, to
  // goal_slow_min_fraction of the speed at the goal: the minimum of δ_t is
  // found without overshooting it. goal_slow_ratio 0: no slowing.
  double goal_slow_ratio = 0.5;
  double goal_slow_min_fraction = 0.2;
  // The goal slowing takes the lower of the smoothed δ_t and this frame's:
  // the median over delta_t_smoothing frames lags about two frames, and at
  // more than 0.4 m/s the robot was still at 0.6–0.8 of its speed limit
  // when the goal was announced, then braked past it (the base decelerates
  // at 0.3 m/s², 0.6 m from 0.6 m/s). A noisy low frame only slows it.
  bool goal_slow_unsmoothed = false;
  // On the last goal_approach_legs legs (the goal leg and those before it)
  // the speed limit is at most goal_approach_mps, so the robot is slow when
  // it reaches the goal leg and can stop where the goal is announced,
  // whatever max_linear_mps is. 0: no such limit.
  double goal_approach_mps = 0.0;
  int goal_approach_legs = 2;
  // Within goal_slow_distance_m of the goal along the route the speed is
  // capped, falling linearly with the distance left to
  // goal_slow_distance_min_fraction of the limit at the goal (a cap: a
  // robot slow already, few landmarks in Eq. 9, is not slowed further).
  // The distance left is the teach's: the viewframes' positions (the
  // wheels' odometry when the route was taught) from the target on, plus
  // what is left of the leg to it: its length, plus what the wheels had not
  // driven of the legs before when their viewframes were announced, less
  // the distance driven since it began. In the open a viewframe is
  // announced up to 2.8 m short of it (tune-park reverse: the goal leg
  // began 4.6 m from the goal, a 1.8 m leg), so without that carry the
  // distance left fell to 0 metres short of the goal. A map without
  // positions or a base without odometry: no such slowing. δ_t alone does
  // not slow a robot whose goal leg is short: on a 2 m route taught in
  // indoor-lab (0.2 m goal leg) the robot passed the goal at its full
  // 0.4 m/s and stopped 0.13–0.32 m past it. With it on, settling on the
  // goal leg also needs arrival_settle_m driven, and the goal is not
  // announced on δ_t while more than goal_announce_left_m is left: where
  // the goal's landmarks are far, δ_t is at its noise floor metres short of
  // it (tune-park reverse seed 3, trim −2: announced 2.3 m short; 0.42 m
  // with the hold). Chosen on the tuning worlds (mild change, 3 seeds,
  // trims 0 and −2, forward and reverse; numbers in CHANGELOG.md).
  double goal_slow_distance_m = 0.8;
  double goal_slow_distance_min_fraction = 0.5;
  // With goal_slow_distance_m on and a distance left known: the goal is not
  // announced on δ_t (the turn-back rule still counts) while the wheels say
  // more than this is left. 0: no such hold.
  double goal_announce_left_m = 0.3;
  // Holding the goal's announcement while Z∞ still gives a strong homing
  // direction against it (for tune-park, where δ_t reaches its noise floor
  // short of the goal) was measured and removed: on tune-park (trims 0 and
  // −2, reverse, 3 seeds) it reached the same goals, 3/3, 2/3, 3/3, and
  // the goal error at trim 0 rose from 0.07 to 0.12 m (−2: 0.35 → 0.31 m).
  // Coasting (with odometry only): without a direction, keep the last
  // one, turned by the wheels' yaw, at coast_speed_fraction of the speed
  // limit, for at most coast_max_m driven since the last direction (an
  // occlusion, a noisy frame); then stop and wait for lost_timeout.
  // coast_max_m 0: no coasting.
  double coast_max_m = 0.6;
  double coast_speed_fraction = 0.5;
  // A target Z∞ finds no rotation against, with none from the wheels:
  // the rotation from up to this many viewframes on either side of it along
  // the route (see the header). 0 (the default): none. Off until measured
  // on the tuning worlds; 2 is what the unit test uses.
  int neighbour_rotation_viewframes = 0;
  // A frame whose target gives no homing direction (Z∞ sees no
  // translation against it, or too few matches: viewframes a few
  // centimetres apart in a 1 m passage, whose walls 0.5 m away change their
  // look every few centimetres) takes the direction to the next viewframes
  // along the route instead, up to this many ahead, nearest first: the
  // first Z∞ gives a direction against. The target and its arrival rules
  // stay. Without it the robot crawled (Eq. 9's k near 0), went lost and
  // searched through tune-doorways' passages. 0: off. 3, measured on the
  // tuning worlds (`ltnav experiment --trims 0,2 --seeds 3 --seed-base 1`
  // and `--direction reverse --trims 0`; goals forward 0 / forward −2 /
  // reverse, off → 3): tune-doorways 0/3, 3/3, 0/3 → 3/3, 3/3, 3/3 (path
  // error at trim 0 0.083 → 0.026 m); tune-warehouse 2/3, 3/3, 2/3 → 3/3,
  // 3/3, 3/3; indoor-lab, outdoor-campus, tune-corridor, tune-atrium-loop
  // 3/3 everywhere either way; tune-park 3/3, 2/3, 3/3 either way. Path
  // error grew only on tune-corridor (0.026 → 0.038 m forward, 0.039 →
  // 0.050 m reverse). Repeat time is still 2.2–2.8× the teach's on
  // tune-warehouse and tune-doorways (few landmarks: Eq. 9's n).
  int direction_lookahead_viewframes = 3;
  bool switch_at_reference = true;
  double turn_back_rad = DegToRad(90.0);
  Duration turn_back_block = std::chrono::seconds(5);  // the paper's 5 s
  // The block also ends once the heading error is below this (the paper's
  // "or by waiting until the heading direction matches"); 0: timeout only.
  double heading_match_rad = DegToRad(15.0);
  // No direction for this long: lost (search, or RepeatMode::kLost).
  Duration lost_timeout = std::chrono::seconds(3);
  // The search pattern: a lying 8 this wide (two circles of a quarter of
  // it), at this speed, at most this many times; 0: no search.
  double search_width_m = 1.2;
  double search_speed_mps = 0.15;
  int search_max_loops = 2;
  // The stall (Step's `stalled_since`: the base reports its wheels held,
  // by a motor stall or its bumper). It counts as held once the base has
  // reported it for stall_timeout without a break, and the wheels'
  // odometry drove less than stall_slide_m meanwhile: a graze (the robot
  // touching a wall while it turns along it, a person brushing past)
  // clears sooner, and a contact the robot slides along (the wheels
  // slowed, not held) starts its count again from the frame the wheels
  // had driven that far. Neither changes anything. stall_slide_m 0: any
  // stall counts, however far the wheels drove.
  //
  // A held stall first stops the push and waits (RepeatMode::kYielding)
  // for stall_yield: a person who stands in the way steps aside or backs
  // out of a passage within a few seconds. A base reports a stall only
  // while its motors push, so a robot that stands still hears none,
  // whatever is in front of it: the stall is not listened to while it
  // waits. Then it follows again gently, at most stall_retry_mps, until
  // its wheels drove stall_retry_m on (the obstacle is gone: following as
  // usual, and a later held stall yields again). A stall held during that
  // gentle retry means the obstacle is still there: the robot backs
  // straight off by back_off_m at back_off_mps (measured by the wheels'
  // odometry, else by time) and retries gently again, over back_off_m +
  // stall_retry_m. A stall held in a gentle retry once stall_retries
  // back-offs were made on the same leg (before the next viewframe is
  // reached), or held while backing off, ends the repeat:
  // RepeatMode::kBlocked (a wall, a closed door across the route).
  // stall_yield 0: no wait and no gentle retry (the behaviour before it):
  // a held stall backs off at once, and one held after stall_retries
  // back-offs ends the repeat blocked.
  Duration stall_timeout = std::chrono::milliseconds(1000);
  double stall_slide_m = 0.05;
  Duration stall_yield = std::chrono::milliseconds(4000);
  double stall_retry_mps = 0.1;
  double stall_retry_m = 0.3;
  double back_off_m = 0.3;
  double back_off_mps = 0.1;
  int stall_retries = 1;

  // Names the field, the value and the rule.
  Status Validate() const;
};

// Body-frame velocity command (REP-103): forward speed and turn rate.
struct MotionCommand {
  double linear_mps = 0.0;
  double angular_radps = 0.0;
};

// One record per tick, for the server's telemetry.
struct RepeatTelemetry {
  Timestamp stamp;
  RepeatMode mode = RepeatMode::kFollowing;
  int viewframe = 0;  // map index of the current target
  int step = 0;       // how many viewframes were reached, 0..count
  int viewframe_count = 0;
  ZinfStatus zinf_status = ZinfStatus::kTooFewMatches;
  int matches = 0;
  bool has_direction = false;
  double homing_azimuth_rad = 0.0;    // median direction, body frame
  double homing_elevation_rad = 0.0;  // median direction
  int k = 0;                          // directions in the window (Eq. 9)
  int n = 0;                          // landmarks of the last estimate
  double speed_scale = 0.0;           // |v| of Eq. 9, 0..1
  double delta_t = 0.0;               // against the current viewframe
  bool turn_back_blocked = false;
  SwitchReason switch_reason = SwitchReason::kNone;  // this tick
  int switched_from = -1;  // the viewframe left this tick, -1 when none
  Duration without_direction{0};
  MotionCommand command;
  // Added for the search pattern and stop-and-go.
  bool searching = false;
  int search_loop = 0;         // figure-eights begun, 1-based while searching
  Duration search_elapsed{0};  // since the search began
  bool reacquired = false;     // the search found the route this tick
  DrivePhase drive_phase = DrivePhase::kContinuous;
  int local_matches = 0;  // matches among the translation nodes
  // The relative arrival rules: δ_t smoothed, its minimum on this leg and
  // its value where the leg began (0 until known).
  double delta_t_smoothed = 0.0;
  double leg_min_delta_t = 0.0;
  double leg_start_delta_t = 0.0;
  bool coasting = false;  // driving on the last direction and odometry
  // The map index of the viewframe the heading was steered to this tick
  // when it was not the target (RepeaterOptions::pursuit_m); -1 otherwise.
  int pursuit_viewframe = -1;
  // The distance left to the goal along the route by the teach's positions
  // and the wheels (RepeaterOptions::goal_slow_distance_m), metres; -1
  // without positions or odometry.
  double route_left_m = -1.0;
  // The map index of the neighbouring viewframe the rotation came from this
  // tick (the target gave none, see the header); -1 when it did not.
  int rotation_viewframe = -1;
  // The base's stall was held for stall_timeout this tick (see
  // RepeaterOptions::stall_timeout); back-offs made on this leg; the
  // robot is in a gentle retry after a yield or a back-off (its speed
  // capped at stall_retry_mps).
  bool stalled = false;
  int stall_back_offs = 0;
  bool stall_retrying = false;
  // Z∞'s inliers against the target, the far set (its upper-node members
  // included) then the near set; `taught_in_body` is the stored bearing.
  // Empty without a rotation.
  std::vector<UsedLandmark> used;
};

// Robot-loop only. Holds `map` by reference: the map must outlive it.
class Repeater {
 public:
  // Fails with kInvalidArgument on invalid options, kFailedPrecondition on
  // a map that is not complete or has fewer than 2 viewframes.
  static Result<Repeater> Create(const LtMap& map,
                                 const RepeaterOptions& options, uint64_t seed);

  // One frame: the telemetry with the command to send. `odometry` is the
  // base's wheel odometry at the frame when the base reports it (used for
  // the yaw between rotation estimates and for coasting). Fails with
  // kInvalidArgument on a stamp before the previous one or a non-finite
  // odometry. `stalled_since`: while the base reports its wheels held (a
  // motor stall, its bumper), since when, on the observations' clock;
  // nullopt while they turn freely or from a base that reports no stalls
  // (see RepeaterOptions::stall_timeout).
  Result<RepeatTelemetry> Step(
      const Observation& observation,
      const std::optional<TeachOdometry>& odometry = std::nullopt,
      std::optional<Timestamp> stalled_since = std::nullopt);

  bool goal_reached() const { return mode_ == RepeatMode::kGoalReached; }
  // The run is over: goal reached, the search gave up, or blocked.
  bool finished() const {
    return mode_ == RepeatMode::kGoalReached || mode_ == RepeatMode::kGaveUp ||
           mode_ == RepeatMode::kBlocked;
  }
  RepeatMode mode() const { return mode_; }
  int current_viewframe() const { return order_[step_]; }

 private:
  Repeater(const LtMap& map, const RepeaterOptions& options, uint64_t seed);

  // A viewframe's landmarks as Z∞ sees them: descriptors, route-frame
  // bearings, far priors, and which are local (the translation nodes).
  struct Reference {
    std::vector<Descriptor> descriptors;
    std::vector<Bearing> bearings;
    std::vector<char> prior;
    std::vector<char> local;
    // The bearing pair Z∞ takes for a descriptor match against this frame.
    BearingMatch Pair(const DescriptorMatch& m,
                      const Observation& observation) const;
  };
  void LoadViewframe();
  void LoadReference(int viewframe, Reference& out) const;
  void SwitchViewframe(Timestamp stamp, SwitchReason reason,
                       RepeatTelemetry& out);
  void ResetLeg();

  // One frame's estimate against the current target (repeater_estimate.cc):
  // the matches Z∞ saw last, which of them are local (translation nodes) or
  // synthetic far landmarks, the bearing each was measured at.
  struct FrameEstimate {
    ZinfEstimate estimate;
    std::vector<BearingMatch> matches;
    std::vector<char> local;
    std::vector<Bearing> observed;
    std::vector<char> synthetic;
    int synthetic_inliers = 0;
    // The direction to a viewframe ahead (direction_lookahead_viewframes),
    // route frame, with its inliers; zero when none was needed or found.
    Eigen::Vector3d lookahead_direction = Eigen::Vector3d::Zero();
    int lookahead_n = 0;
    // The direction to the pursuit viewframe, route frame; zero for none.
    Eigen::Vector3d pursuit_direction = Eigen::Vector3d::Zero();
  };
  // The direction to the nearest viewframe ahead that gives one.
  Status LookaheadDirection(const std::vector<Descriptor>& current,
                            const Observation& observation,
                            FrameEstimate& frame);
  // Z∞ (twice, with synthetic far landmarks where the far set is missing);
  // updates the rotation, fills out.matches, local_matches, zinf_status and
  // used.
  Result<FrameEstimate> Estimate(const Observation& observation,
                                 RepeatTelemetry& out);
  // Z∞ of `matches` with synthetic far landmarks placed where
  // `route_from_body` predicts them; replaces the frame's matches and
  // estimate when it gives a rotation (true).
  Result<bool> EstimateAnchored(const Eigen::Matrix3d& route_from_body,
                                std::vector<BearingMatch>& matches,
                                std::vector<Bearing>& observed,
                                std::vector<char>& local,
                                std::vector<char>& synthetic,
                                ZinfEstimate& estimate);
  // The rotation against the nearest neighbouring viewframe that gives one
  // (RepeaterOptions::neighbour_rotation_viewframes), with its map index.
  Result<std::optional<std::pair<Eigen::Matrix3d, int>>> NeighbourRotation(
      const std::vector<Descriptor>& current, const Observation& observation);
  // The frame's direction into the median window.
  void PushDirection(const FrameEstimate& frame, Timestamp stamp);
  // δ_t against the target into out.delta_t; false when there is none.
  bool DeltaT(const FrameEstimate& frame, RepeatTelemetry& out) const;

  // The leg's δ_t (repeater_arrival.cc): smoothed, its start, its minimum,
  // whether the robot is near; the frames below the absolute threshold.
  // True once δ_t passed its minimum near the target.
  bool TrackLeg(bool have_delta, Timestamp stamp, RepeatTelemetry& out);
  // Whether this frame reaches the target, and how (kNone: not yet).
  SwitchReason Arrival(ZinfStatus status, bool have_delta, bool passed_minimum,
                       double error_rad, Timestamp stamp, RepeatTelemetry& out);
  bool at_goal_target() const {
    return step_ + 1 == static_cast<int>(order_.size());
  }

  // Motion (repeater_motion.cc). The median direction (Eq. 7–8) as a
  // heading error in the body frame, with out.k, n, has_direction and the
  // homing angles; 0 without one. The median of the steering directions
  // (RepeaterOptions::pursuit_m) goes to steer_error_rad_.
  double MedianDirection(RepeatTelemetry& out);
  // The direction to the pursuit viewframe (RepeaterOptions::pursuit_m),
  // route frame, into `frame`, with out.pursuit_viewframe; none where the
  // target is far enough ahead or pursuit is off.
  Status PursuitDirection(const Observation& observation, FrameEstimate& frame,
                          RepeatTelemetry& out);
  // A viewframe's landmarks, loaded once for the pursuit.
  const Reference& PursuitReference(int viewframe);
  // max_linear_mps, or goal_approach_mps on the last legs.
  double SpeedLimit() const;
  // The distance left to the goal along the route by the teach's
  // positions (see RepeaterOptions::goal_slow_distance_m); none without
  // positions or odometry.
  std::optional<double> RouteLeftM() const;
  // What the wheels have still to drive of the current leg (its length,
  // plus what earlier legs left undriven, less the distance driven since it
  // began); 0 without positions or odometry.
  double LegLeftM() const;
  // Eq. 9 (with the goal slowing) and the PID heading controller.
  void FollowCommand(double error_rad, double dt_s, RepeatTelemetry& out);
  // Coasting's command for this tick (see RepeaterOptions::coast_max_m);
  // false when it cannot coast.
  bool CoastCommand(RepeatTelemetry& out);
  // The search pattern's command for this tick; false when it is over.
  bool SearchCommand(double dt_s, RepeatTelemetry& out);
  void StopAndGoCommand(double error_rad, double dt_s, RepeatTelemetry& out);
  // The reaction to a stall (RepeaterOptions::stall_timeout) this tick:
  // kBlocked, yielding or backing off (true: this tick's command is
  // theirs), else following, gently while a retry lasts.
  bool StallCommand(const std::optional<Timestamp>& stalled_since,
                    Timestamp stamp, RepeatTelemetry& out);
  // Whether the stall has been held for stall_timeout, counted from no
  // earlier than `from` (see RepeaterOptions::stall_slide_m).
  bool StallHeld(const std::optional<Timestamp>& stalled_since, Timestamp stamp,
                 Timestamp from);
  // A gentle retry from this tick on, over `distance_m`.
  void BeginRetry(Timestamp stamp, double distance_m);
  // Caps this tick's forward command at stall_retry_mps during a retry.
  void CapRetrySpeed(RepeatTelemetry& out) const;

  struct WindowEntry {
    bool valid = false;
    AzEl direction_in_route;
    // Where to steer (RepeaterOptions::pursuit_m): the direction to the
    // pursuit viewframe, else direction_in_route.
    AzEl steer_in_route;
    int n = 0;
    int step = 0;  // the target it pointed to
  };

  const LtMap* map_;
  RepeaterOptions options_;
  ZinfEstimator zinf_;
  std::vector<int> order_;  // viewframe indices in travel order
  int step_ = 0;            // index into order_
  RepeatMode mode_ = RepeatMode::kFollowing;
  // The current viewframe's landmarks.
  Reference target_;
  // Its neighbours along the route (map index, landmarks), nearest first;
  // loaded when first needed on this leg.
  std::vector<std::pair<int, Reference>> neighbours_;
  bool neighbours_loaded_ = false;
  // The viewframes ahead (direction_lookahead_viewframes), nearest first.
  std::vector<Reference> ahead_;
  bool ahead_loaded_ = false;
  std::deque<WindowEntry> window_;
  Eigen::Matrix3d route_from_body_ = Eigen::Matrix3d::Identity();
  bool have_rotation_ = false;
  std::optional<Timestamp> last_stamp_;
  std::optional<Timestamp> last_direction_stamp_;
  Timestamp switch_stamp_{};
  bool turn_back_blocked_ = true;
  double integral_ = 0.0;
  std::optional<double> last_error_rad_;
  // The steering median as a heading error, body frame (pursuit_m).
  double steer_error_rad_ = 0.0;
  // The pursuit's viewframes (map index, landmarks), the latest last.
  std::deque<std::pair<int, Reference>> pursuit_refs_;
  bool indistinct_target_ = false;  // same end node as the one reached
  // The search pattern.
  bool searching_ = false;
  double search_elapsed_s_ = 0.0;
  // A stall: where its count runs from (its start, moved on when the
  // wheels slid stall_slide_m) and the reading there; the base's own
  // start of it, to tell a new one.
  std::optional<Timestamp> stall_since_;
  std::optional<Timestamp> stall_count_from_;
  std::optional<TeachOdometry> stall_count_odometry_;
  // Yielding since yield_start_; in a gentle retry since retry_start_,
  // from retry_odometry_, over retry_m_; backing off since
  // back_off_start_, from back_off_odometry_; back-offs made on this leg.
  bool yielding_ = false;
  Timestamp yield_start_{};
  bool retrying_ = false;
  Timestamp retry_start_{};
  std::optional<TeachOdometry> retry_odometry_;
  double retry_m_ = 0.0;
  bool backing_off_ = false;
  Timestamp back_off_start_{};
  std::optional<TeachOdometry> back_off_odometry_;
  int stall_back_offs_ = 0;
  // Stop-and-go.
  DrivePhase phase_ = DrivePhase::kContinuous;
  double leg_remaining_m_ = 0.0;
  MotionCommand last_command_;
  // The leg to the current target (the relative arrival rules).
  std::deque<double> delta_history_;
  double leg_start_delta_ = 0.0;
  int leg_frames_ = 0;
  int below_switch_frames_ = 0;  // in a row, δ_t < switch_delta_t
  int at_reference_run_ = 0;     // in a row, Z∞ saw no translation
  std::optional<double> leg_min_delta_;
  std::optional<double> leg_mark_delta_;  // the last clear new minimum
  Timestamp leg_min_stamp_{};
  std::optional<TeachOdometry> leg_min_odometry_;  // the reading there
  bool leg_near_ = false;  // near enough for the minimum to count
  // Odometry: the reading at the last rotation estimate, and at the last
  // direction (coasting).
  std::optional<TeachOdometry> odometry_;
  std::optional<TeachOdometry> rotation_odometry_;
  Eigen::Matrix3d route_from_body_at_rotation_ = Eigen::Matrix3d::Identity();
  std::optional<TeachOdometry> direction_odometry_;
  // The reading where the current leg began (the previous switch, or the
  // repeat's first reading).
  std::optional<TeachOdometry> leg_odometry_;
  // Per step, the distance from that target to the goal along the
  // viewframes' positions (metres); empty when a viewframe has none.
  std::vector<double> route_left_m_;
  // The part of the legs before this one that the wheels had not driven
  // when their viewframes were announced (metres): carried on, because in
  // the open a viewframe is announced metres short of it.
  double leg_owed_m_ = 0.0;
  std::optional<double> last_median_azimuth_in_route_;
  double last_speed_scale_ = 0.0;
};

}  // namespace ltnav::engine
