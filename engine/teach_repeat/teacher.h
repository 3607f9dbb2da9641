#pragma once

// Teaching (paper §V-A, engine/README.md): the robot is driven once along a
// route and the route is learnt as an LT-map. Per frame: landmarks are tracked
// frame to frame (Hamming matching, ratio test, mutual check; a track
// survives a few missed detections), and a track whose bearing has moved
// more than max_stored_parallax_rad since it was stored is stored again
// (so upper nodes keep the far landmarks, paper §III); every stored bearing
// is rotation-compensated into the route frame; δ_t (Eq. 1) between the last
// viewframe and now, the landmarks of it seen now (by track; a landmark
// whose track ended, re-identified by descriptor against the viewframe and
// known by its id from then on, so a robot standing still does not run out
// of them and the map does not store them twice) and whether Z∞
// relates this frame to it decide the next viewframe (ViewframeTrigger,
// viewframe_trigger.h); a triggered viewframe keeps
// only the landmarks also matched in the previous image (volatile ones are
// rejected); the map prunes itself online when LtMap::Options::budget_bytes
// is set.
//
// The route frame, per frame, in this order:
//  1. Averaged links (with ground_motion and route_link_viewframes > 1; off
//     by default, see that option): Z∞ against each of
//     the last route_link_viewframes viewframes that still shares at least
//     route_link_min_matches tracked landmarks (the last one always takes
//     part when Z∞ relates this frame to it), each link's yaw refined as
//     ground motion (below) and times that viewframe's orientation; the
//     route frame's yaw is their mean weighted by Z∞'s inliers, those more
//     than route_link_gate_rad from the best-supported one left out. Each
//     link's body bearings are the viewframe's own, so Z∞ models the
//     parallax of its near landmarks with one translation. A link through
//     an older viewframe skips the links in between, so the rotation error
//     each link adds (0.3–0.5° of yaw per viewframe where few landmarks
//     are shared) is averaged rather than summed. Used only when at least
//     two viewframes take part.
//  2. Chaining (the default, and the fallback of step 1): Z∞ against the
//     last viewframe alone, times its orientation. Step 1 falls back to it
//     where no older viewframe shares enough landmarks: in sparse halls and
//     corridors tracks rarely outlive two viewframes, and there the route
//     frame chains from viewframe to viewframe even with step 1 on.
//  3. Fallback: Z∞ frame to frame, then the wheels' yaw change (when the
//     base reports odometry and use_odometry_yaw is on), else the
//     orientation is held.
//  4. The route frame is the last viewframe's orientation turned by the
//     yaw change steps 1–3 give since that viewframe.
//  5. With route_window_refinement (the default), at each new viewframe,
//     before its landmarks are stored: the viewframe enters a sliding
//     window of route_window.viewframes viewframes (RouteWindow,
//     route_window.h; the newest few every viewframe, older ones at least
//     route_window.keyframe_spacing_m apart, so the window spans metres
//     where viewframes come every frame), with every landmark it sees
//     (window_all_landmarks: also those the map does not keep), whose
//     planar poses and the landmarks seen from two
//     or more of them are estimated together (a bearing-only bundle
//     adjustment, the oldest pose fixed, scale from the distances the base
//     drove where it reports odometry); the route frame turns by the yaw
//     correction it finds for the new viewframe, and the frames after it
//     chain from the refined viewframe (steps 1–4). A landmark tracked over
//     several viewframes ties their yaws together, so a link's error does
//     not stay in the chain, and a near landmark's parallax is its position
//     rather than a rotation. Where the window's viewframes share too few
//     landmarks, or the correction would exceed
//     route_window.max_yaw_correction_rad, the viewframe keeps the yaw its
//     link gave it (chaining).
//  6. Loop closure (loop_closure, on by default; needs odometry): the first
//     loop_closure_viewframes viewframes are kept as references (their
//     body bearings, descriptors and route-frame yaw) together with where
//     the route frame puts them (the base's driven distances turned by the
//     route frame's yaw). Once the base has driven loop_closure_min_driven_m
//     and, by that same estimate, is within loop_closure_radius_m of a
//     reference, every new viewframe (the goal at Finish included) is
//     matched by descriptor against it before the window refines it
//     (step 5): with at least loop_closure_min_matches matches, as many Z∞
//     inliers and those at least half the matches (a link of mostly wrong
//     matches turned tune-atrium-loop seed 3 the wrong way by 3°) and
//     loop_closure_min_far_inliers of them in Z∞'s far set, the
//     reference with the most inliers wins, and the yaw Z∞ finds against
//     it (as ground motion) times the reference's orientation is the route
//     frame's: the route frame turns to it when that is within
//     loop_closure_gate_rad of where it was; the window turns with it, so
//     the viewframes after it chain from the start's landmarks again
//     instead of from the drift accumulated round the loop. The viewframes
//     taught before stay as they were, and the re-seen landmarks are stored
//     as new ones: the LT-map's tree has no node shared by the start and
//     the end of a route.
// So the route frame chains from viewframe to viewframe (step 2) wherever
// step 1 is off or finds too few shared landmarks, which is the default
// and, in sparse halls, always; step 5 then corrects each
// viewframe of the chain against the window.
// Not done, and why: estimating against the route-frame bearings stored
// for the tracked landmarks. A stored bearing stands for its track only
// while it stays within max_stored_parallax_rad (0.8°) of it, so in the
// shipped and tuning worlds a tracked landmark's stored bearing hardly ever
// outlives two viewframes (0–3 such landmarks per frame on indoor-lab and
// tune-warehouse): too few to anchor on. And against the stored bearings of
// all tracked landmarks at once (stored at different places, so their
// parallax is no one translation and biases the rotation, and each newly
// stored landmark inherits the bias) it drifted 62° on indoor-lab.
// Nor the wheels as more than a gate and a fallback: fused with every link
// (weighted by variance, their bias learnt from the links), as a yaw prior
// in the route window where a link has fewer than 20 inliers, or as a
// bound on the route frame's turn over the last 2 m, none held the drift
// to 2° where it is larger (`ltnav experiment --seeds 3 --seed-base 1
// --trims 0 --predict-only`, largest drift over the seeds, as is / fused /
// prior / bound: tune-lobby-corridor mild 7.6 / 7.6 / 7.5 / 7.6°,
// tune-warehouse mild 2.9 / 2.5 / 2.2 / 2.6°, tune-corridor mild 2.6 /
// 2.5 / 2.6 / 2.6°, tune-atrium-loop clean 6.5 / 6.9 / 6.5 / 6.5°). There
// the window's yaw wanders by 0.1–0.2°/m with 10–70 inliers a link, and
// the simulated wheels' by as much or more (0.1–0.8°/m, 28° round
// tune-atrium-loop seed 2), so over the metres it takes to drift 2° they
// are no better; those options were removed.
// Each link's rotation (steps 1–3) is, with ground_motion (the default),
// refined as the motion of a ground robot: Z∞'s inliers (far and near) fix
// the rotation about the vertical and the horizontal travel direction
// together, by the epipolar constraint, Gauss-Newton to convergence; pitch
// and roll are not chained. Z∞'s 3-D rotation alone absorbs part of the
// translational parallax of near landmarks into a spurious rotation, about
// 0.6° of yaw and a growing tilt per indoor-lab viewframe, always the same
// way (26° by the end of indoor-lab seed 1). Without ground_motion the route
// frame chains Z∞'s 3-D rotation (step 1 is skipped), as maps were taught
// before. With odometry and use_odometry_yaw (the default), every
// estimate must turn by what the wheels turned since its reference, within
// a gate, or it is refused (a frame turned by wrong matches), and the
// wheels stand in as step 3. Odometry is optional: without it the gate and
// the wheel fallback are off. With it, viewframes are also spaced by
// distance driven (TeacherOptions::min_viewframe_spacing_m).
//
// Frames: the route frame is the body frame at the first observation.

#include <Eigen/Core>
#include <cmath>
#include <cstdint>
#include <deque>
#include <optional>
#include <unordered_map>
#include <vector>

#include "engine/common/observation.h"
#include "engine/common/result.h"
#include "engine/ltmap/lt_map.h"
#include "engine/teach_repeat/route_frame.h"
#include "engine/teach_repeat/route_window.h"
#include "engine/teach_repeat/viewframe_trigger.h"
#include "engine/vision/matcher.h"
#include "engine/zinf/zinf_estimator.h"

namespace ltnav::engine {

// The viewframe trigger's options (delta_t_threshold, min_tracked_fraction,
// min_tracked_from_viewframe, min/max_viewframe_spacing_m) are the base:
// see viewframe_trigger.h.
struct TeacherOptions : ViewframeTriggerOptions {
  MatchOptions match;
  // A track missed by the detector is held this many frames and re-matched
  // by descriptor (FeatureTracker): one missed detection must not end a
  // landmark's life in the LT-map. indoor-lab, 3 seeds, trim 0 viewframe /
  // path error and memory at trim -4: 1 frame 0.068 / 0.049 m, 49 %;
  // 2 frames 0.043 / 0.021 m, 71 %; 3 frames 0.065 / 0.051 m, 76 %.
  int max_missed_frames = 2;
  ZinfEstimator::Options zinf;
  // alive_fraction 0 (a node lives while any of its landmarks is tracked):
  // with max_stored_parallax_rad bounding how stale a shared landmark's
  // bearing gets, nothing forces a cut, and far landmarks rise into upper
  // nodes shared by many viewframes (a deep tree, paper Fig. 2). indoor-lab,
  // 2 seeds (experiment_test TeachRepeatSim.DISABLED_IndoorLabForwardTable):
  // alive 0.75 height 2, trim -1 leaves 4 % and fails; 0.25 height 4;
  // 0.05 height 5; 0 height 9.5, trims 0..-4 reach the goal.
  LtMap::Options map = [] {
    LtMap::Options o;
    o.alive_fraction = 0.0;
    return o;
  }();
  double huber_b = 0.01;  // b of the Pseudo-Huber cost in Eq. 1 (δ_t)
  // A viewframe needs at least this many landmarks that survived the
  // volatile check; a trigger with fewer waits for a better frame.
  int min_viewframe_landmarks = 20;
  // A stored landmark stands for its track only while the track's
  // rotation-compensated bearing stays within this angle of the stored
  // one; beyond it (a near landmark the robot has moved past) the track
  // enters the map again as a new landmark, with the bearing of now. So an
  // upper node's landmark, shared by the viewframes below it, is off by at
  // most this at any of them: upper nodes hold the far landmarks (§III).
  // π: never (a stored bearing stands for the whole track). A smaller angle
  // puts more landmarks into the lowest levels, so trimming saves more, at
  // the cost of a shallower tree. `ltnav experiment --world indoor-lab
  // --trims 0,1,2,3,4 --seeds 10`, trim 0 viewframe / path error, memory and
  // goals at trim -4: 2° 0.049 / 0.035 m, 67.1 %, 10/10; 0.8° 0.046 /
  // 0.027 m, 57.8 %, 9/10 (the paper: 57.3 %); outdoor-campus reverse
  // reaches the origin 10/10 at trims 0, -2, -4 with either.
  double max_stored_parallax_rad = 0.014;  // 0.8°

  // Refine every link of the route frame as ground motion (see the class
  // comment). Without (chaining Z∞'s 3-D rotation): indoor-lab 26° of teach
  // drift at seed 1. false: Z∞'s own 3-D rotation, chained, as maps were
  // taught before.
  bool ground_motion = true;
  // Averaged links for the route frame (step 1 of the class comment): the
  // last this many viewframes are kept (1: chaining to the last viewframe
  // only, as before), a link needs this many tracked landmarks shared with
  // its viewframe, and a link's yaw further than route_link_gate_rad from
  // the best-supported one is left out. Largest teach yaw drift
  // (`teach_drift_deg`) over seeds 1..4 (tuning), chaining → 4 averaged
  // links with 12 matches: indoor-lab 1.6, 2.2, 4.8, 2.8° → 0.7, 1.7, 3.5,
  // 2.5°; outdoor-campus 1.8, 2.1, 1.5, 1.4° → 1.3, 1.2, 1.0, 0.8°;
  // tune-park 2.9, 1.7, 1.9, 1.4° → 0.9, 1.3, 1.4, 0.6°; tune-corridor 2.9,
  // 4.8, 7.0, 2.3° → 2.6, 4.0, 4.8, 2.2°; tune-warehouse 5.3, 10.5, 5.1,
  // 5.5° → 5.3, 8.5, 4.8, 5.0° (its tracks rarely outlive two viewframes:
  // chaining). 8 viewframes gave the same; 40 matches (the oldest link
  // only, not averaged) left the drift where chaining had it. Off by
  // default (1) because the repeats of the deepest trim got worse:
  // `ltnav experiment --world indoor-lab --trims 0,1,2,3,4 --seeds 10
  // --seed-base 5001 --start-offset-m 0` reached the goal 10, 10, 10, 10,
  // 7 of 10 with 4 links (chaining: 10, 10, 10, 10, 9; largest drift 4.0°
  // against 4.9°; memory left at trim -4 47 % against 54 %, path error at
  // trim 0 0.019 m against 0.020 m); outdoor-campus reverse at trims 0,
  // -2, -4 stayed 10/10 at 0 and -2 with either.
  int route_link_viewframes = 1;
  int route_link_min_matches = 12;
  double route_link_gate_rad = 0.0523598775598298873;  // 3°
  // Use the odometry given to Observe for the yaw gate and the wheel
  // fallback below (without odometry both are off). On by default: where a
  // person walks close past the camera, hiding much of the scene, and the
  // descriptors match as loosely as real BRISK does, Z∞ against the
  // viewframe fails and the frame-to-frame fallback can take a wrong
  // rotation (12° in 0.6 s at indoor-lab seed 4's corner, `--change mild`),
  // which no later viewframe undoes; the wheels refuse it. `ltnav experiment
  // --world W --trims 0,2 --seeds 3 --seed-base 1` and `--direction reverse
  // --trims 0` (tuning, with the route window), largest teach yaw drift off
  // → on, `--change mild`: indoor-lab 9.2° → 0.9°, tune-atrium-loop 11.5° →
  // 8.0°, outdoor-campus 1.8°, tune-corridor 3.8°, tune-doorways 3.8°,
  // tune-park 1.0°, tune-warehouse 4.1° unchanged; `--change none`:
  // tune-warehouse 5.4° → 4.6°, tune-atrium-loop 4.3° → 4.6°, the others
  // unchanged. Goals of 3 (forward trim 0, trim -2, reverse trim 0) 114 →
  // 115 of 126: tune-warehouse clean reverse 2 → 3, tune-doorways mild
  // forward 2 → 3 and reverse 3 → 2; the rest equal.
  bool use_odometry_yaw = true;
  // With odometry: a rotation estimate whose yaw change since its
  // reference (the linked viewframe, or the previous frame) differs from the
  // wheels' by more than odometry_yaw_gate_rad + odometry_yaw_gate_per_m ·
  // distance driven + odometry_yaw_gate_per_rad · |wheels' turn| is refused
  // (wrong matches, too few landmarks). Wheels whose radii are off by 0.5 %
  // each on a 0.33 m track turn about 1.2°/m (1σ) too much or too little.
  double odometry_yaw_gate_rad = 0.0174532925199432958;    // 1°
  double odometry_yaw_gate_per_m = 0.0523598775598298873;  // 3°/m
  double odometry_yaw_gate_per_rad = 0.05;
  // Refine each new viewframe's yaw by a sliding-window bundle adjustment
  // over the last route_window.viewframes viewframes (step 5 of the class
  // comment, route_window.h): the poses and the landmarks seen from two or
  // more of them estimated together, bearing-only, the first pose of the
  // window fixed, scale from the distances the base drove (when it reports
  // odometry); the route frame then chains from the refined viewframe.
  // Needs ground_motion. false: each viewframe keeps the yaw its link gave
  // it, as maps were taught before. `ltnav experiment --world W --trims 0,2
  // --seeds 3 --seed-base 1` and `--direction reverse --trims 0` (tuning),
  // largest teach yaw drift (`teach_drift_deg`) and goals of 3 at forward
  // trim 0 / trim -2 / reverse trim 0, off → on (8 viewframes):
  // indoor-lab 4.7° 3/3/3 → 1.0° 3/3/3; outdoor-campus 2.9° 3/3/3 → 1.8°
  // 3/3/3; tune-corridor 10.1° 3/3/3 → 5.7° 3/3/3; tune-park 3.7° 3/2/3 →
  // 2.1° 3/3/3; tune-warehouse 12.8° 2/3/2 → 4.0° 3/2/1 (every warehouse
  // repeat takes 2.4–3× the teach's time, the harness's limit, and its
  // failures move from seed to seed: lost, or stopped at the limit);
  // tune-atrium-loop 8.2° 3/3/3 → 3.0° 3/3/3: 51 goals of 54 either way.
  // Path error at trim 0 within 0.004 m either way except the warehouse
  // forward, 0.071 → 0.027 m. Table I (`--world indoor-lab
  // --trims 0,1,2,3,4 --seeds 10 --seed-base 5001`): 10/10 at every trim
  // either way, drift 4.8° → 0.8°, memory left at trim -4 48.3 → 55.5 %
  // (far landmarks stay within max_stored_parallax_rad longer, so fewer are
  // stored again), path error at trim 0 0.039 → 0.040 m. Still over 2° where
  // tracks rarely outlive two viewframes (corridor, warehouse): the window
  // then has little to tie the yaws together with. Since then the window
  // re-identifies broken tracks by descriptor and spans 12 viewframes
  // (RouteWindowOptions, measured there).
  bool route_window_refinement = true;
  RouteWindowOptions route_window;
  // The window sees every landmark of a new viewframe, not only those also
  // matched in the previous image (the ones its map keeps): a landmark the
  // detector finds only now and then (far, small) is re-identified by
  // descriptor against the window's (route_window.reidentify) and ties
  // viewframes metres apart. false: the viewframe's kept landmarks only
  // (as before). Where the drift came from (tune-lobby-corridor, frame by
  // frame against the truth): in the open lobby every frame is a viewframe
  // (0.1 m), the window's kept landmarks are the few the detector finds in
  // consecutive frames, and its corrections went the same way for tens of
  // viewframes after each of the two turns (6° after the first, 4-9°
  // after the second); the lobby's far walls, found in one frame of several,
  // never entered it. Together with route_window.keyframe_spacing_m 0.5
  // (off → on, `ltnav experiment --world W --seeds 3 --seed-base 1 --trims
  // 0`, tuning, largest teach yaw drift over the seeds, clean / `--change
  // mild`): tune-lobby-corridor 20.0 / 28.3° → 3.4 / 7.9°, tune-warehouse
  // 1.51 / 4.94° → 1.03 / 2.93°, tune-doorways 1.38 / 2.59° → 1.19 / 2.22°,
  // tune-corridor 0.95 / 2.45° → 0.59 / 2.60°, tune-atrium-loop 6.31 /
  // 3.08° → 6.51 / 2.59° (seed 2 clean, before its loop closes, either
  // way), tune-park 0.65 / 0.77° → 0.65 / 0.52°, indoor-lab 0.39 / 0.75° →
  // 0.28 / 0.62°, outdoor-campus 0.39 / 1.04° → 0.42 / 1.04°. Goals (forward,
  // trim 0) the same but indoor-lab clean 2 → 3 of 3 (a blocked run); the lobby
  // still 0 of 3 (the repeat runs out of time with the route frame held)
  // and tune-warehouse mild 0 of 3 either way. Alone (without the
  // spacing), tune-lobby-corridor clean 13.3, 20.0, 11.4° → 7.8, 7.7,
  // 3.9°.
  bool window_all_landmarks = true;
  // Loop closure against the route's first viewframes (step 6 of the class
  // comment): whether, how many references, how far the base must have
  // driven first and how near (route frame, from the wheels' distances)
  // the viewframe must be to a reference, the matches and inliers needed,
  // and the largest turn it may give the route frame.
  bool loop_closure = true;
  int loop_closure_viewframes = 3;
  double loop_closure_min_driven_m = 8.0;
  double loop_closure_radius_m = 4.0;
  int loop_closure_min_matches = 20;
  double loop_closure_gate_rad = 0.139626340159546366;  // 8°
  // A reference closes the loop only with at least this many far inliers
  // (Z∞'s far set: landmarks that fit the rotation alone). The references
  // are met from another heading (tune-atrium-loop returns to its start at
  // 90° to it, 0.2–0.6 m off), and with few far inliers the yaw rests on the
  // near landmarks' parallax: tune-atrium-loop seed 2 closed on 25 inliers
  // of which 4 far and turned the route frame 6.3° the wrong way (from 0.3°
  // to 6.5° off); the closures that held had 5–26. 0: no such rule.
  int loop_closure_min_far_inliers = 8;
  // At Finish, merge the copies of far landmarks the teach stored more
  // than once (LtMap::FillGaps with gap_fill): one copy moves up to the
  // nodes' common ancestor. Off by default, though it looks like a small
  // gain: `ltnav experiment --trims 0,4 --seeds 3` (tuning), goals at trim
  // -4 off → on: indoor-lab 2 → 3 of 3, tune-park 1 → 2, tune-corridor
  // 2 → 2, tune-warehouse 0 → 0; trim 0 3 of 3 on all four either way;
  // memory left at -4 up by 0.2–1.5 points; path error at -4 on tune-park
  // 0.153 → 0.070 m. Three seeds are too few to change a default on, and
  // the shipped tables have not been rerun with it.
  bool fill_gaps_at_finish = false;
  LtMap::GapFillOptions gap_fill;
  // Re-identify a viewframe landmark whose track ended (ViewframeLandmarks;
  // off: the viewframe trigger and Z∞ against the last viewframe count
  // unbroken tracks only, as maps were taught before).
  // reidentified_keep_id: the re-identified track takes the landmark's id
  // for good, so the map stores it under that id (it stays in its node,
  // subject to max_stored_parallax_rad as any track) and the averaged links
  // through older viewframes see it too. Off, it stood for the landmark
  // against the last viewframe only and entered the map as a new landmark;
  // then the viewframes were spaced by re-identified landmarks (farther
  // apart: outdoor-campus 1.1 m instead of 0.9 m, every one by δ_t instead
  // of 2 in 3 by the tracked fraction) while the links through the older
  // viewframes still shared only unbroken tracks: with
  // route_link_viewframes 4, 44 of 207 campus links (seeds 1-4) found no
  // older viewframe with route_link_min_matches and chained (6 of 260
  // counted by track alone, 4 of 207 keeping the id), the per-link yaw
  // errors stopped cancelling (lag-1 correlation -0.25, against -0.35 and
  // -0.46) and seed 2 drifted 2.98°. Largest yaw drift, campus seeds 1-4,
  // track only / re-identified / keeping the id: 1.37, 1.21, 0.76, 1.61° /
  // 0.44, 2.98, 0.91, 0.53° / 0.48, 1.39, 0.52, 0.43°; indoor-lab seeds 1,
  // 2: 0.74, 1.70° / 0.93, 1.32° / 0.69, 1.41°.
  bool reidentify_viewframe_landmarks = true;
  bool reidentified_keep_id = true;
  // Online pruning by value instead of map.budget_bytes' whole levels:
  // after each viewframe, a map over this many bytes (Memory()) is thinned
  // by PruneByValueWhileTeaching (lt_map_value.h), keeping the upper
  // gap_fill.top_levels' far landmarks for teach stop. 0: off; not with
  // map.budget_bytes.
  int64_t value_budget_bytes = 0;

  // Names the field, the value and the rule.
  Status Validate() const;
};

// What one teach frame did.
struct TeachStep {
  bool viewframe_added = false;
  int viewframe_count = 0;
  // δ_t against the last viewframe, Eq. 1, over Z∞'s inliers (0 when Z∞
  // found no rotation against it: then only the tracked count triggers).
  double delta_t = 0.0;
  int tracked_from_viewframe = 0;  // landmarks matched to the last viewframe
  // Of those, re-identified by descriptor (their tracks had ended).
  int reidentified_from_viewframe = 0;
  // Why a viewframe was asked for this frame (viewframe_trigger.h); kNone
  // when it was not. A trigger can be held back (too few survivors).
  ViewframeTriggerReason trigger = ViewframeTriggerReason::kNone;
  ZinfStatus zinf_status = ZinfStatus::kTooFewMatches;
  bool rotation_from_viewframe = false;  // else integrated frame to frame
  // The route frame came from averaged links (step 1 of the class comment)
  // through this many viewframes; 0 when it was chained or integrated (the
  // fallbacks).
  int link_viewframes = 0;
  // With route_window_refinement, at a viewframe added this frame: the
  // window refined its yaw, by this much (0 when not).
  bool window_refined = false;
  double window_yaw_correction_rad = 0.0;
  // The landmarks the window's viewframes shared (seen from two or more).
  int window_landmarks = 0;
  // With loop_closure, at a viewframe added this frame: the route frame was
  // turned by the loop closure, by this much, with this many Z∞ inliers
  // against the start's reference viewframe (loop_matches: the descriptor
  // matches tried, also when it did not close).
  bool loop_closed = false;
  double loop_yaw_correction_rad = 0.0;
  int loop_matches = 0;
  int loop_inliers = 0;
  Eigen::Matrix3d route_from_body = Eigen::Matrix3d::Identity();
  // Z∞'s inliers against the last viewframe (far set, then near set);
  // `taught_in_body` is the landmark's bearing at that viewframe. Empty
  // without a rotation against it.
  std::vector<UsedLandmark> used;
};

// Wheel odometry of the base: the body in the odometry frame (a fixed frame
// the base integrates in since it started). It drifts; the Teacher uses only
// its changes between frames and since the last viewframe.
struct TeachOdometry {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
};

// The distance the base drove from `from` to `to`, as its odometry says.
inline double DrivenBetween(const TeachOdometry& from,
                            const TeachOdometry& to) {
  return std::hypot(to.x_m - from.x_m, to.y_m - from.y_m);
}

// Robot-loop only; owns its map until Finish() hands it out.
class Teacher {
 public:
  // Fails with kInvalidArgument on invalid options.
  static Result<Teacher> Create(const TeacherOptions& options, uint64_t seed);

  // Continues a teach that was interrupted: `partial` is the map
  // as it was (its viewframes are kept; not complete, at least one
  // viewframe), and the robot is near its last viewframe. The last
  // viewframe's landmarks are held as tracks under their stored ids, so the
  // first frames match them by descriptor, Z∞ against their stored
  // route-frame bearings re-establishes the rotation against the route
  // frame, and still-tracked landmarks keep their nodes. No viewframe is
  // added before that rotation is found. A map whose teach state was
  // dropped (no track ids) resumes too: its next viewframe starts a new
  // branch at the root. kInvalidArgument on invalid options,
  // kFailedPrecondition on a complete or empty map.
  static Result<Teacher> Resume(const TeacherOptions& options, LtMap partial,
                                uint64_t seed);

  // One frame. `position_in_route` is where the frame was taken when the
  // caller knows it (the server and the experiment hand it the base's wheel
  // odometry since the first frame, in the route frame; teaching never
  // reads it); stored with the viewframe. `odometry` is the base's
  // wheel odometry at the frame, when the base reports it. Fails with
  // kFailedPrecondition after Finish, kInvalidArgument on a non-unit bearing
  // or a non-finite odometry and with the map's error when adding a
  // viewframe fails.
  Result<TeachStep> Observe(
      const Observation& observation,
      const std::optional<Eigen::Vector3d>& position_in_route = std::nullopt,
      const std::optional<TeachOdometry>& odometry = std::nullopt);

  // Adds the goal viewframe at the last frame (unless that frame just was
  // one), ends teaching and returns the map. kFailedPrecondition before the
  // second frame or when called twice.
  Result<LtMap> Finish();

  const LtMap& map() const { return map_; }
  const Eigen::Matrix3d& route_from_body() const { return route_from_body_; }

 private:
  Teacher(const TeacherOptions& options, LtMap map, uint64_t seed);
  // Whether `route_from_body` turned by what the wheels say since the
  // previous frame (always true without odometry).
  // Whether `route_from_body` turned from `route_from_reference` by what the
  // wheels turned since `reference_odometry` (true without odometry).
  bool YawAgreesWithOdometry(
      const Eigen::Matrix3d& route_from_body,
      const Eigen::Matrix3d& route_from_reference,
      const std::optional<TeachOdometry>& reference_odometry) const;
  Status AddViewframe(const std::optional<Eigen::Vector3d>& position_in_route);
  // With route_window_refinement: the viewframe about to be added enters
  // the window, and the route frame turns by the yaw correction the window
  // finds for it (before its landmarks are stored).
  void RefineViewframeYaw();
  // Turns the route frame (and the vision estimate with it) about the
  // vertical by `yaw_rad`, as a correction of this frame's yaw.
  void TurnRouteFrame(double yaw_rad);
  // With loop_closure, for the viewframe about to be added: matches it
  // against the reference viewframes near it and turns the route frame (and
  // the window) to the yaw the best one gives (step 6 of the class comment).
  void CloseLoop();
  // The last viewframe's landmark each of this frame's landmarks is (its
  // track id), 0 for none: by track, or re-identified by descriptor. A
  // viewframe landmark whose track has ended (not matched for more than
  // max_missed_frames frames, so the tracker no longer holds it) is matched
  // by descriptor against this frame's landmarks that are none of the
  // viewframe's (MatchDescriptors: mutual, ratio test); a match maps the
  // new track to it from then on (with reidentified_keep_id the frame's
  // track id becomes the landmark's, see ApplyTrackAliases).
  std::vector<uint64_t> ViewframeLandmarks();
  // With reidentified_keep_id: this frame's track ids replaced by the ids
  // their tracks were re-identified as (at most one landmark per id), and
  // aliases of tracks the tracker no longer holds dropped.
  void ApplyTrackAliases();
  // The rotation a Z∞ estimate over `matches` gives the route frame: Z∞'s
  // own, or with ground_motion its yaw refined as ground motion.
  Eigen::Matrix3d LinkRotation(const std::vector<BearingMatch>& matches,
                               const ZinfEstimate& estimate) const;

  struct FrameTracks {
    std::vector<LandmarkObservation> landmarks;
    std::vector<uint64_t> track_ids;
    std::vector<char> matched_previous;  // seen in the previous image
  };

  TeacherOptions options_;
  LtMap map_;
  FeatureTracker tracker_;
  ZinfEstimator zinf_;
  ViewframeTrigger trigger_;
  std::optional<TeachOdometry> odometry_;            // at this frame
  std::optional<TeachOdometry> previous_odometry_;   // at the previous frame
  std::optional<TeachOdometry> viewframe_odometry_;  // at the last viewframe
  bool finished_ = false;
  int frames_ = 0;
  bool last_frame_added_ = false;
  // False after Resume until Z∞ against the last viewframe succeeds.
  bool rotation_established_ = true;
  std::optional<Eigen::Vector3d> last_position_;
  Eigen::Matrix3d route_from_body_ = Eigen::Matrix3d::Identity();
  FrameTracks current_;
  FrameTracks previous_;
  // Per live track: the id the map knows it by (the track id until it is
  // stored again for parallax) and the route bearing stored with it.
  struct StoredTrack {
    uint64_t map_id = 0;
    Bearing stored_in_route = Bearing::UnitX();
    int last_viewframe = 0;  // the last viewframe it was passed to the map
  };
  std::unordered_map<uint64_t, StoredTrack> stored_;
  static constexpr uint64_t kFirstMapId = uint64_t{1} << 62;
  uint64_t next_map_id_ = kFirstMapId;  // above every tracker id
  int viewframes_added_ = 0;
  // The last viewframe: body bearings by track id, and its orientation.
  std::unordered_map<uint64_t, Bearing> viewframe_bearings_;
  // Its landmarks' descriptors (as stored) and the frame each was last
  // matched in, by track id; a later track re-identified as one of them
  // (ReidentifyViewframeLandmarks) maps to its id here.
  std::unordered_map<uint64_t, Descriptor> viewframe_descriptors_;
  std::unordered_map<uint64_t, int> viewframe_matched_frame_;
  std::unordered_map<uint64_t, uint64_t> viewframe_alias_;
  // With reidentified_keep_id: a tracker id re-identified as a landmark, the
  // id it is known by instead, and the frame it was last seen in.
  struct Alias {
    uint64_t id = 0;
    int last_frame = 0;
  };
  std::unordered_map<uint64_t, Alias> track_alias_;
  // Per landmark of this frame: it stands for a landmark it was
  // re-identified as (now or before).
  std::vector<char> current_reidentified_;
  Eigen::Matrix3d route_from_viewframe_ = Eigen::Matrix3d::Identity();
  // The route frame as vision estimates it (steps 1-3 of the class
  // comment): now, at the previous frame and at the last viewframe. The
  // route frame follows its changes since the viewframe.
  Eigen::Matrix3d vision_from_body_ = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d vision_from_previous_ = Eigen::Matrix3d::Identity();
  Eigen::Matrix3d vision_from_viewframe_ = Eigen::Matrix3d::Identity();
  // The last route_link_viewframes viewframes, oldest first, for step 1.
  struct LinkViewframe {
    int index = 0;
    Eigen::Matrix3d route_from_viewframe;
    std::unordered_map<uint64_t, Bearing> bearings;  // body, by track id
    std::optional<TeachOdometry> odometry;
  };
  std::deque<LinkViewframe> links_;
  // The viewframes of route_window_refinement, and what it did at the last.
  RouteWindow window_;
  bool window_refined_ = false;
  double window_correction_rad_ = 0.0;
  int window_landmarks_ = 0;
  // Loop closure: the first viewframes, where the route frame puts the base
  // (x, y from the wheels' distances turned by its yaw) and the path driven,
  // and what it did at the last viewframe.
  struct LoopReference {
    Eigen::Matrix3d route_from_viewframe;
    Eigen::Vector2d position_m;
    std::vector<Bearing> bearings;  // body
    std::vector<Descriptor> descriptors;
  };
  std::vector<LoopReference> loop_references_;
  Eigen::Vector2d route_position_m_ = Eigen::Vector2d::Zero();
  double driven_m_ = 0.0;
  bool loop_closed_ = false;
  double loop_correction_rad_ = 0.0;
  int loop_matches_ = 0;
  int loop_inliers_ = 0;
};

}  // namespace ltnav::engine
