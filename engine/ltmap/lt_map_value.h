#pragma once

// What each stored landmark of an LT-map is worth to a repeat, pruning by
// that worth to a byte budget, and a prediction of how followable a
// (pruned) map is (engine/README.md, "Pruning by value").
//
// Level pruning (LtMap::PruneLevels) removes whole tree levels: coarse,
// and it removes the near landmarks of a viewframe together with the
// viewframe itself. Value pruning keeps every viewframe and thins the
// nodes instead, least valuable landmarks first, so that each viewframe
// keeps what the Repeater needs there:
//  - homing and arrival use the landmarks of the viewframe's own end node
//    (their bearings were measured there): a near landmark, whose bearing
//    changes from viewframe to viewframe, gives direction and a δ_t
//    gradient; a stored landmark that was stored again further on (the
//    teach re-stores a track whose bearing drifted) shows that parallax;
//  - the rotation uses the whole branch: a far landmark whose bearing stays
//    valid for every viewframe below its node, in as many azimuth sectors
//    as possible.
// Everything is measured from the map itself, so a stored route can be
// pruned and previewed without its teach.

#include <cstdint>
#include <vector>

#include "engine/common/result.h"
#include "engine/ltmap/lt_map.h"
#include "engine/ltmap/lt_map_types.h"

namespace ltnav::engine {

// The defaults that are measured rather than derived: the prediction's
// scales, fitted to repeats on the tuning worlds, and the floors pruning
// keeps with a margin over them. Defined in lt_map_value.cc together with
// how they were measured, so a recalibration changes one file.
struct ValueCalibration {
  double forward_unseen_weight;
  double reverse_unseen_weight;
  double effective_landmarks_scale;
  double time_base_factor;
  double homing_value_floor;
  int branch_floor;
  bool keep_endpoints;
  double floor_share;
};
extern const ValueCalibration kValueCalibration;

struct ValueOptions {
  // Two stored landmarks whose descriptors are at most this many bits apart
  // and whose nodes lie on one branch are one physical landmark stored
  // twice (different landmarks are about 256 bits apart).
  int same_landmark_max_bits = 80;
  // A re-stored copy is looked for in the nodes of this many later
  // viewframes.
  int search_viewframes = 8;
  // Bearing change per viewframe at which a landmark counts as fully near
  // (its homing value saturates), rad.
  double near_parallax_rad_per_viewframe = 0.05;
  // Homing value of a landmark with no measured parallax (not seen stored
  // twice: far, or near and briefly seen), in [0, 1].
  double unknown_homing_value = 0.25;
  // Azimuth sectors over which the landmarks kept in a node are spread.
  int azimuth_sectors = 12;
  // Landmarks of its own end node every viewframe keeps (the Repeater
  // homes on its end node and adds upper nodes until it has its
  // min_translation_landmarks, 50: fewer here would pull in bearings
  // measured elsewhere).
  int homing_floor = 50;
  // Valid landmarks a viewframe's branch should hold, in all and per
  // azimuth sector (this over azimuth_sectors): beyond it a landmark adds
  // little there. The Repeater trusts a direction fully at n_max (100)
  // inliers; about half the stored landmarks match after the scene
  // changed, hence twice that.
  int branch_target = 200;
  // Hard floors, kept while any other landmark can go: every viewframe's
  // end node keeps landmarks until their homing values sum to
  // homing_value_floor (the prediction's effective homing landmarks, with
  // a margin over its scale), and every viewframe's branch keeps
  // branch_floor valid landmarks (the rotation's and Eq. 9's inliers).
  // 0: none.
  double homing_value_floor = kValueCalibration.homing_value_floor;
  int branch_floor = kValueCalibration.branch_floor;
  // The end nodes of the first and (once taught) the last viewframe keep
  // every landmark, as a hard floor: each is the goal of a repeat one way,
  // where the arrival needs the homing set as taught. The first viewframe's
  // end node is high in the tree (it serves the branches of the route's
  // first stretch), so by value it keeps its far landmarks and loses its
  // near ones; thinned so, a park's goal was announced 3-4 m early in
  // reverse at 40 % (measured in lt_map_value.cc).
  bool keep_endpoints = kValueCalibration.keep_endpoints;
  // How far the hard homing floors (homing_floor per end node, the
  // route's whole ends) give way where they hold more than a budget's
  // landmarks, in [0, 1]. The floors may take max(min(all, floor_share ×
  // capacity), min(reduced, capacity)) landmarks, where `reduced` is the
  // floors with each viewframe's own at floor_share of itself: floors
  // within that share of the budget stay whole; beyond it each viewframe's
  // floor gives way, down to floor_share of itself, and the route's ends
  // stay whole, so part of the budget goes by value (to the landmarks of
  // upper nodes, which serve many branches). Where even the reduced floors
  // do not fit, every floor shrinks in proportion and takes the whole
  // budget. 1: the floors may always take the whole budget (on a route
  // with many viewframes everything outside them goes). The default, 0.75,
  // was measured on the tuning worlds (lt_map_value.cc).
  double floor_share = kValueCalibration.floor_share;
  // Viewframe merging (MergeViewframesForBudget) folds a viewframe only
  // where the route runs straight through it: it lies within this of the
  // chord between its neighbours' places, m. A viewframe at a bend holds
  // the path's shape: without it the repeat cuts the corner (tune-park at
  // 40 %, measured in lt_map_value.cc). Negative: no limit.
  double merge_max_offset_m = 0.05;
  Status Validate() const;
};

// The worth of one stored landmark; parallel to LtMap::node_landmarks.
struct LandmarkValue {
  // Angle to the other stored copy of the same landmark (stored again
  // further along the route, or stored before); NaN when none was found.
  double parallax_rad = 0.0;
  int parallax_viewframes = 0;  // viewframes between the two copies
  double homing = 0.0;          // [0, 1]: for the node's own viewframe
  // [0, 1]: share of the viewframes below its node for which its bearing is
  // still the stored one (1 when never stored again).
  double rotation = 0.0;
  double value = 0.0;  // what pruning ranks by, [0, 1]
  // The last viewframe for which the stored bearing is still the one to
  // expect (the one before it was stored again; else the last below it).
  int valid_until_viewframe = 0;
  // The viewframes at which the landmark is known to have been seen, so
  // where a repeat can match it on its way: from the first viewframe of
  // its node or of an earlier copy to the last viewframe below its node or
  // of a later copy. A copy is the same descriptor stored again within
  // search_viewframes: lower on the branch (its bearing moved), or in the
  // next branch when its node ended there and the teach stored the still
  // tracked landmark again. A landmark of viewframe k's end node that was
  // lost before k + 1 is seen until k only: a reverse repeat, coming from
  // k + 1, finds it only at k.
  int seen_from_viewframe = 0;
  int seen_until_viewframe = 0;
};

struct MapValue {
  std::vector<std::vector<LandmarkValue>> nodes;  // [node][landmark]
  // The first viewframe whose branch ends at each node (-1: none).
  std::vector<int> owner;
  // The viewframe each node's bearings were measured at: its owner, else
  // the first viewframe through it.
  std::vector<int> born;
};

MapValue MeasureValue(const LtMap& map, const ValueOptions& options = {});

// Thins the nodes of `map` until cost.Of(map) <= budget_bytes. Greedy,
// least loss first: a landmark serves the viewframes below its node for
// which its bearing is valid (an interval of the route); removing it
// costs each of those whose branch holds no more than branch_target valid
// landmarks (in all, and again in its azimuth sector), plus its homing
// value at its own viewframe while that viewframe's end node is short.
// So a far landmark high in the tree, which serves many viewframes for
// the same bytes, outlives a leaf's, and stale copies go first. Every
// viewframe keeps homing_floor landmarks of its end node (its most
// valuable, spread over azimuth), and what homing_value_floor and
// branch_floor hold goes only after everything else. The result is exact
// to one landmark:
// budget_bytes - cost.Of(map) < cost.landmark_bytes unless every landmark
// was kept. No node and no viewframe is removed, so the structure (and
// every viewframe) stays. When the floors do not fit, they give way as
// ValueOptions::floor_share says. kInvalidArgument, map unchanged, when the
// budget is below the map without any landmark, or for invalid options.
Status PruneByValue(LtMap& map, int64_t budget_bytes,
                    const MapByteCost& cost = {},
                    const ValueOptions& options = {});

// Value pruning while a map is being taught (not yet complete()), so a
// robot that does not know the route's length keeps within a budget:
// when cost.Of(map) > budget_bytes, prunes by value to (1 - headroom) of
// it, so the next prune comes some viewframes later. What teach stop still
// needs goes last, after every other landmark: the branches of the first
// viewframe (the start, which closing the route matches the goal against)
// and of the last (the landmarks still tracked: pruning them would only
// store them again), and the nodes of depth <= far_depth, whose far
// landmarks gap filling merges at teach stop (GapFillOptions::top_levels).
// When the viewframes' bare bookkeeping alone exceeds the target, whole
// levels are cut first (merging viewframes). A complete map is pruned by
// PruneByValue. kInvalidArgument, map unchanged, for invalid options or
// when even the map cut to its root without landmarks does not fit.
struct OnlineValueOptions {
  ValueOptions value;
  double headroom = 0.1;  // [0, 1)
  int far_depth = 2;      // -1: no far level is kept last
  Status Validate() const;
};

Status PruneByValueWhileTeaching(LtMap& map, int64_t budget_bytes,
                                 const OnlineValueOptions& options = {},
                                 const MapByteCost& cost = {});

// How followable a map is, predicted from the map alone, per viewframe k:
//  - E_k, the effective homing landmarks: those the Repeater homes on there
//    (its end node, then upper nodes until it has min_translation_landmarks,
//    as the Repeater takes them), each weighted by its homing value
//    (LandmarkValue::homing: the parallax it showed, saturating at
//    near_parallax_rad_per_viewframe), counted only while its stored
//    bearing is valid there. Each landmark's flow adds information in
//    proportion to its parallax, so E sets the homing direction's noise;
//    k is reached with probability 1 - exp(-(E_k /
//    effective_landmarks_scale)^2).
//  - B_k, the valid landmarks of its branch: the Repeater's inliers are
//    about match_rate of them, and it drives at min(1, inliers / n_max) of
//    its speed (Eq. 9), so the repeat takes about time_base_factor × mean_k
//    1 / that as long as the teach (the factor: what a full map already
//    takes more, for the start offset, the turns and the goal leg's
//    slow-down); past time_limit_ratio (the experiment gives up at 3) it
//    fails: probability 1 / (1 + exp((T - time_limit_ratio) / time_softness)).
// The repeat succeeds when it reaches every viewframe in time. Both counts
// are per direction: a landmark not known visible where the leg to k
// starts counts that direction's unseen weight (FollowabilityOptions). The
// scales are measured against repeats in the simulator on the tuning
// worlds (engine/README.md).
enum class FollowDirection {
  kForward,  // from the first viewframe to the last
  kReverse,  // from the last back to the first
  kBoth,     // the worse of the two (a stored map is repeated both ways)
};

struct FollowabilityOptions {
  int min_translation_landmarks = 50;  // the Repeater's
  int n_max = 50;                      // the Repeater's (Eq. 9)
  FollowDirection direction = FollowDirection::kBoth;
  // A landmark of viewframe k's branch whose stored bearing is not known
  // valid where the leg to k starts counts this much in E and B. Forward:
  // its node was born at k; the teach tracked it on the way to k before it
  // stored it there, so the robot sees it on its approach too. Reverse: its
  // validity ends at k (it was stored again, or lost, after k), so coming
  // back from k + 1 the robot sees it only late.
  double forward_unseen_weight = kValueCalibration.forward_unseen_weight;
  double reverse_unseen_weight = kValueCalibration.reverse_unseen_weight;
  double effective_landmarks_scale =
      kValueCalibration.effective_landmarks_scale;
  double match_rate = 0.4;
  // What a repeat on the full map takes over the Eq. 9 estimate, >= 1.
  double time_base_factor = kValueCalibration.time_base_factor;
  double time_limit_ratio = 3.0;
  double time_softness = 0.25;
  ValueOptions value;

  Status Validate() const;
};

struct Followability {
  std::vector<double> effective_landmarks;  // E per viewframe
  std::vector<int64_t> branch_landmarks;    // B per viewframe
  // The parts of E and B (unweighted) not known visible where the leg to
  // the viewframe starts: E = seen + unseen weight × effective_unseen.
  std::vector<double> effective_unseen;
  std::vector<int64_t> branch_unseen;
  // The part of E (seen or not, unweighted) from landmarks whose parallax
  // was measured (stored twice): what δ_t's gradient toward the viewframe
  // rests on; the rest counts ValueOptions::unknown_homing_value each.
  std::vector<double> effective_measured;
  std::vector<double> viewframe_success;  // homing reaches it, [0, 1]
  double time_ratio = 0.0;     // predicted repeat time over the teach's
  double success = 0.0;        // of a repeat along the whole map, [0, 1]
  int weakest_viewframe = -1;  // the smallest viewframe_success (-1: none)
};

Followability PredictFollowability(const LtMap& map,
                                   const FollowabilityOptions& options = {});

// Folds viewframe k into its neighbour `into` (k - 1 or k + 1): the
// neighbour stands for both (at the centroid of the places they were
// taught, as merged viewframes are; the first and, once complete, the last
// viewframe keep their places, the start and the goal) and k is gone. When k's
// end node is a leaf no other viewframe ends at, its landmarks move to the
// neighbour's end node (one whose descriptor that node holds already is the
// same landmark and goes) and the node goes; otherwise the nodes stay. The tree
// is then tidied as after pruning (a node left as a single-child link takes
// in its child, neighbours left with one end node merge). Bytes never
// grow: one viewframe less, nodes and landmarks no more. kInvalidArgument,
// map unchanged, for k outside the map, k the first viewframe or (once
// complete) the last, or `into` not next to k.
Status MergeViewframe(LtMap& map, int k, int into);

// Merging viewframes where homing survives it, so that a map with many
// viewframes keeps homing_floor landmarks at each one that stays: while
// the end nodes' homing floors (ValueOptions::homing_floor each) exceed
// what budget_bytes holds of landmarks, the viewframes whose neighbours
// home best across them are folded into a neighbour (LtMap::MergeViewframe;
// its landmarks go to the neighbour's end node, a copy of one it already
// holds dropped): viewframe k is a candidate when, with k gone, the
// prediction's homing success (1 - exp(-(E / effective_landmarks_scale)^2),
// E counted as PredictFollowability counts it, from where the longer leg
// starts, and scaled to the homing_floor the pruning will keep) is at
// least min_success for the leg from k - 1 to k + 1 and, for kBoth or
// kReverse, back. At most one of two neighbours goes per round; the best
// go first. Returns the viewframes merged (0 when the floors fit or no
// viewframe qualifies); the map then still needs PruneByValue to reach the
// budget. kInvalidArgument, map unchanged, for invalid options.
Result<int> MergeViewframesForBudget(LtMap& map, int64_t budget_bytes,
                                     const MapByteCost& cost = {},
                                     const FollowabilityOptions& options = {},
                                     double min_success = 0.95);

// Where thinning alone would leave too little per viewframe (many
// viewframes, few landmarks each), merging viewframes first helps: cuts
// 0..max_level_cuts whole levels (merging the viewframes of the cut
// leaves into their parents'), each both as cut and with
// MergeViewframesForBudget's viewframes merged, value-prunes each to the
// budget, and keeps the one PredictFollowability rates best (the fewest
// cuts, unmerged first, among those within 0.02 of the best). A map that
// fits is left alone (0). Returns the levels cut. The errors of
// PruneByValue when no cut reaches the budget; the map is unchanged then.
Result<int> PruneByValueMerging(LtMap& map, int64_t budget_bytes,
                                const MapByteCost& cost = {},
                                const FollowabilityOptions& options = {},
                                int max_level_cuts = 2);

}  // namespace ltnav::engine
