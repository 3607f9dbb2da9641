#include "engine/ltmap/lt_map_value.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <numeric>
#include <optional>
#include <string>
#include <utility>

#include "engine/common/angles.h"
#include "engine/common/check.h"
#include "engine/common/validate.h"
#include "engine/geometry/bearing.h"
#include "engine/ltmap/internal/fold_viewframe.h"

namespace ltnav::engine {

// Fitted to `ltnav experiment --budget-pct 100,60,40,25 --seeds 3
// --seed-base 1 --change mild --json` (forward and reverse; the per-seed,
// per-viewframe parts under seed_runs) on tuning worlds only (indoor-lab,
// tune-corridor, outdoor-campus forward: 60 repeats), by the least Brier
// score plus the per-budget gap, over a grid (scale 1.5..6, weights
// 0.25..1, factor 1..1.5). Predicted against observed success there:
// 100 % 0.99/1.00, 60 % 0.96/1.00, 40 % 0.79/0.80, 25 % 0.59/0.53. The
// time factor is also what full-map repeats take over the Eq. 9 estimate
// (1.36 forward, 1.64 reverse, on the runs that arrived).
//
// The floors were measured the same way (`--budget-pct 60,40,25` with
// `--branch-floor` and `--homing-value-floor`, forward and reverse, on
// indoor-lab, outdoor-campus, tune-corridor and tune-park; tune-warehouse
// fails untrimmed, so no floor can be judged there). A branch floor of 60
// valid landmarks (the Repeater trusts a direction fully at 50 inliers;
// the margin is a fifth) lifted the one viewframe a corridor repeat was
// lost at in reverse at 40 % (effective homing landmarks 6.2 to 7.5,
// branch 25 to 30: 1 of 3 goals to 2 of 3); over the four worlds it
// reached one goal more at 60 % and at 40 % and one fewer at 25 %
// (indoor-lab in reverse), a small gain that three seeds cannot tell
// from noise. A homing value floor of 10 or 20 on top of it changed no
// outcome (the 50 landmarks every end node keeps already hold it), so it
// stays off.
// Where floors do not help: a route with so many viewframes that the 50
// per end node do not fit (the corridor at 25 %: MergeViewframesForBudget).
//
// The ends kept whole (keep_endpoints): tune-park in reverse at 40 %
// (`--budget-pct 100,40 --direction reverse`, seeds 1-3, the legs of each
// run under seed_runs) reached 0 of 3 goals, the goal announced 0.6, 3.9
// and 4.3 m early: the goal (the first viewframe) kept 60 branch and about
// 40 matched landmarks against 120-140 and 90-100 untrimmed, and in a scene
// of far trees the goal leg's δ_t minimum was met metres short, after
// viewframes 2 and 1 were switched in two frames each. The same leg
// happens on the full map (viewframe 1 taken 1.4 m early) and the goal is
// then reached. With both ends kept whole: 3 of 3 (0.02-0.32 m), tune-park
// forward 3 of 3, tune-corridor in reverse 3 of 3 at 40 %.
//
// Merging and the floors (`--budget-pct 100,40 --seeds 3 --seed-base 1
// --change mild`, both directions, the tuning worlds). At 40 % a park of
// 40 viewframes holds 50 landmarks per viewframe: the homing floors and
// the whole ends exceed the capacity, so the branch floor held nothing
// (--branch-floor 0 and 100 gave the same map) and the first viewframes of
// new subtrees kept 46-50 branch landmarks against 125-167 untrimmed, the
// legs at them matching 18-35 (a third of their untrimmed matches, the
// others two thirds). Counting the whole ends and branch_floor -
// homing_floor per viewframe in merging, and preferring a merged map whose
// floors fit, lifted those to 60-66 but merged 40 viewframes to 31 and
// cut corners (path error 4.5x the untrimmed map's, one run 0.34 m), and
// in tune-doorways merged 99 to 71 viewframes and lost goals (forward 2/3
// to 1/3, reverse 1/3 to 0/3) while the prediction rose from 0.40 and 0.16
// to 0.89 and 0.75. So merging counts the homing floors only, never folds
// a viewframe at a bend (merge_max_offset_m). Letting the whole ends give
// way first when the floors do not fit (to spare the viewframes beside
// them) took tune-park in reverse at 40 % from 3/3 to 1/3 goals (0/3
// within 25 cm) and its forward path error from 1.3x to 2.9x: the floors
// shrink in proportion, the ends' whole nodes with the rest.
//
// Measured again on these defaults (`--budget-pct 100,60,40,25 --seeds 3
// --seed-base 1 --change mild`, both directions, tune-atrium-loop,
// tune-corridor, tune-doorways, tune-park, indoor-lab, outdoor-campus;
// tune-warehouse left out, its teach does not finish under mild change).
// Predicted against observed success, forward / reverse (18 repeats
// each): 100 % 0.96/0.94 and 0.95/0.94, 60 % 0.98/1.00 and 0.96/1.00,
// 40 % 0.85/0.83 and 0.79/0.72, 25 % 0.66/0.72 and 0.53/0.78. The prediction is
// set almost wholly by its time term (every viewframe's homing probability is
// above 0.97 except in tune-doorways): at 25 % in reverse it predicts 3.4-3.7
// times the teach where the corridor and the atrium took 2.1-2.3. The reverse
// misses at 40 % are not in E or B: a two-level cut of the atrium (132 to 97
// viewframes, predicted 0.97) whose homing sets near the reverse start held
// almost no landmark of measured parallax (the repeat switched on "at
// reference" with its error growing to 5 m), a park goal announced 1.03 m early
// with 87 matches, and a corridor and two doorways repeats out of time. A refit
// (reverse unseen weight 1 in B only, or scale 4.5) narrows 25 % reverse to -14
// points but widens 40 % reverse to +15: not taken. Rating cut maps with the
// parallax the uncut map showed (same descriptor) changed no map chosen at 40 %
// (atrium and doorways forward): not taken. Without level cuts
// (`--max-level-cuts 0`) the atrium reverse at 40 % stays 2/3 (the cut seed
// reached, another lost); the doorways reverse falls from 1/3 to 0/3.
//
// Why the 40 % repeats end short (`--budget-pct 100,40,25 --seeds 3
// --seed-base 1 --change mild --json`, both directions, the six worlds
// above; 40 %: forward 15/18, reverse 14/18; 25 %: 14/18, 13/18): five of
// the seven 40 % misses are the time limit in tune-doorways (forward 0/3,
// reverse 1/3, at 3.0 times the teach, progress 0.85-1.0; the full map
// already takes 2.2-3.0 times), one is the corridor in reverse out of
// time, one a park goal announced early in reverse. In the doorways map
// cut to 101 viewframes the homing floors (50 per end node, the ends
// whole) hold more than the budget, so they shrink and take all of it:
// every landmark outside them goes, viewframes 1-4 and many later ones
// keep a branch of 47 (the shrunk floor alone), the legs match 23 a frame
// against 34 on the full map, and single legs take 50-117 frames. Letting
// the floors take only part of the budget (floor_share 0.75, the rest by
// value; 0.5 gave the same doorways forward 40 % on the two seeds it ran),
// on the five worlds it ran (outdoor-campus not run; 3/3 everywhere on
// these defaults): 40 % forward 14/15 (from 12/15: doorways 0/3 to 2/3),
// reverse 10/15 (from 11/15: the atrium 3/3 to 2/3); 25 % forward 9/15
// (from 11/15), reverse 7/15 (from 10/15): the homing sets starved there,
// park reverse 3/3 to 0/3 (every goal announced early), atrium forward 3/3
// to 1/3 with its path error 0.04 to 0.17 m, and the doorways 25 % runs
// were lost (searching, collisions) rather than out of time; corridor and
// indoor-lab as before. Not taken: floor_share stays 1.
//
// floor_share as it is now (the viewframes' floors give way to at most
// their share, the ends whole, only beyond the share of the budget),
// measured on the tree with the route window's 0.5 m keyframes
// (`--budget-pct 100,40,25 --seeds 3 --seed-base 1 --change mild --json`,
// both directions, tune-atrium-loop, tune-corridor, tune-doorways,
// tune-park, indoor-lab, outdoor-campus; 18 repeats per cell, the full maps
// 18/18 forward and 16/18 reverse either way). Goals at 40 % / 25 %, share
// 1 against 0.75: forward 13/18 and 12/18 against 16/18 and 14/18, reverse
// 13/18 and 11/18 against 14/18 and 14/18. The atrium 40 % forward 1/3 to
// 3/3 (repeat time 2.71 to 2.25 times the teach: with the floors holding
// the whole budget its upper nodes had kept nothing), 25 % 0/3 to 3/3;
// indoor-lab reverse 25 % 1/3 to 3/3; the doorways forward 40 % 0/3 to
// 1/3; lost: the corridor forward 25 % 3/3 to 2/3 (time limit). Where the
// floors fit within the budget but not its share (indoor-lab and
// outdoor-campus at 25 %) the viewframes' floors give way too and those
// repeats took longer (1.36 to 2.20 and 1.30 to 1.68 times the teach),
// every goal still reached: giving way only where the floors do not fit
// the budget at all would spare them, not measured. Predicted against
// observed with 0.75, forward / reverse: 100 % 0.96/1.00 and 0.95/0.89,
// 40 % 0.92/0.89 and 0.85/0.78, 25 % 0.75/0.78 and 0.59/0.78 (not refitted).
// 0.5 on the atrium and the doorways forward: 40 % 3/3 and 2/3, 25 % 1/3
// and 0/3 (0.75: 3/3, 1/3, 3/3, 0/3). So 0.75.
const ValueCalibration kValueCalibration = {
    .forward_unseen_weight = 1.0,
    .reverse_unseen_weight = 0.5,
    .effective_landmarks_scale = 3.5,
    .time_base_factor = 1.4,
    .homing_value_floor = 0.0,
    .branch_floor = 60,
    .keep_endpoints = true,
    .floor_share = 0.75,
};

namespace {

// A landmark pruning should keep as long as any other can go instead.
constexpr double kLastResortLoss = 1e6;
// A landmark a floor (ValueOptions::homing_value_floor, branch_floor)
// holds: it goes only after every landmark that no floor holds.
constexpr double kFloorLoss = 1e4;

// The azimuth sector of a landmark, 0..sectors-1.
int Sector(const Landmark& l, int sectors) {
  const double u = (WrapToPi(l.azimuth_rad) + kPi) / (2.0 * kPi);
  return std::clamp(static_cast<int>(u * sectors), 0, sectors - 1);
}

// Node n's landmarks in keeping order: round after round, the most
// valuable remaining landmark of every azimuth sector (sectors whose best
// is worth more first), so any prefix is spread over azimuth and holds
// the most valuable landmarks of each sector.
std::vector<int32_t> KeepingOrder(std::span<const Landmark> landmarks,
                                  const std::vector<double>& values,
                                  int sectors) {
  std::vector<std::vector<int32_t>> by_sector(sectors);
  for (std::size_t i = 0; i < landmarks.size(); ++i) {
    by_sector[Sector(landmarks[i], sectors)].push_back(static_cast<int32_t>(i));
  }
  for (std::vector<int32_t>& s : by_sector) {
    std::stable_sort(s.begin(), s.end(), [&values](int32_t a, int32_t b) {
      return values[a] > values[b];
    });
  }
  std::vector<int32_t> order;
  order.reserve(landmarks.size());
  for (std::size_t round = 0; order.size() < landmarks.size(); ++round) {
    std::vector<int32_t> picks;
    for (const std::vector<int32_t>& s : by_sector) {
      if (round < s.size()) picks.push_back(s[round]);
    }
    std::stable_sort(
        picks.begin(), picks.end(),
        [&values](int32_t a, int32_t b) { return values[a] > values[b]; });
    order.insert(order.end(), picks.begin(), picks.end());
  }
  return order;
}

// What KeepingOrder ranks node n's landmarks by: their value.
std::vector<double> Values(const MapValue& value, int n) {
  std::vector<double> keys;
  keys.reserve(value.nodes[n].size());
  for (const LandmarkValue& v : value.nodes[n]) keys.push_back(v.value);
  return keys;
}

}  // namespace

Status ValueOptions::Validate() const {
  return FirstError({
      RequireInRange("same_landmark_max_bits", same_landmark_max_bits, 0, 512),
      RequireAtLeast("search_viewframes", search_viewframes, 0),
      RequirePositive("near_parallax_rad_per_viewframe",
                      near_parallax_rad_per_viewframe),
      RequireInRange("unknown_homing_value", unknown_homing_value,
                     Closed(0.0, 1.0)),
      RequireAtLeast("azimuth_sectors", azimuth_sectors, 1),
      RequireAtLeast("homing_floor", homing_floor, 0),
      RequireAtLeast("branch_target", branch_target, 1),
      RequireNonNegative("homing_value_floor", homing_value_floor),
      RequireAtLeast("branch_floor", branch_floor, 0),
      RequireInRange("floor_share", floor_share, Closed(0.0, 1.0)),
  });
}

MapValue MeasureValue(const LtMap& map, const ValueOptions& options) {
  LTNAV_CHECK(options.Validate().has_value()) << "invalid ValueOptions";
  const int nodes = map.node_count();
  MapValue out;
  out.nodes.resize(nodes);
  out.owner.assign(nodes, -1);
  // The viewframes through each node are consecutive (CheckInvariants):
  // [first, last].
  std::vector<int> first(nodes, -1), last(nodes, -1);
  for (int k = 0; k < map.viewframe_count(); ++k) {
    const int e = map.viewframe(k).end_node;
    if (out.owner[e] < 0) out.owner[e] = k;
    for (int n = e; n >= 0; n = map.node_parent(n)) {
      if (first[n] < 0) first[n] = k;
      last[n] = k;
    }
  }
  // The viewframe a node's bearings were measured at: its own, else the
  // first through it.
  out.born.assign(nodes, 0);
  std::vector<int>& born = out.born;
  for (int n = 0; n < nodes; ++n) {
    born[n] = out.owner[n] >= 0 ? out.owner[n] : std::max(0, first[n]);
    out.nodes[n].assign(map.node_landmarks(n).size(), LandmarkValue{});
    for (LandmarkValue& v : out.nodes[n]) v.parallax_rad = std::nan("");
  }
  const auto is_below = [&map](int node, int ancestor) {
    while (map.node_depth(node) > map.node_depth(ancestor)) {
      node = map.node_parent(node);
    }
    return node == ancestor;
  };
  // Re-stored copies: for each landmark, the nearest descriptor within
  // same_landmark_max_bits in the nodes below it born within
  // search_viewframes after it. The first such copy ends the stored
  // bearing's validity (the teach stored it again because it moved).
  std::vector<std::vector<int>> valid_until(nodes);
  for (int n = 0; n < nodes; ++n) {
    valid_until[n].assign(out.nodes[n].size(), last[n]);
    for (LandmarkValue& v : out.nodes[n]) {
      v.seen_from_viewframe = born[n];
      v.seen_until_viewframe = std::max(born[n], last[n]);
    }
  }
  for (int n = 0; n < nodes; ++n) {
    const std::span<const Landmark> here = map.node_landmarks(n);
    if (here.empty()) continue;
    for (int c = n + 1; c < nodes; ++c) {
      if (born[c] <= born[n] || born[c] > born[n] + options.search_viewframes) {
        continue;
      }
      if (!is_below(c, n)) {
        // Stored again on a later branch: the same landmark, still seen
        // where that node was born (its bearings were measured at another
        // place, so they say nothing of this copy's validity).
        const std::span<const Landmark> later = map.node_landmarks(c);
        for (std::size_t i = 0; i < here.size(); ++i) {
          int best_bits = options.same_landmark_max_bits + 1;
          int best = -1;
          for (std::size_t j = 0; j < later.size(); ++j) {
            const int bits =
                HammingDistance(here[i].descriptor, later[j].descriptor);
            if (bits < best_bits) {
              best_bits = bits;
              best = static_cast<int>(j);
            }
          }
          if (best < 0) continue;
          LandmarkValue& mine = out.nodes[n][i];
          mine.seen_until_viewframe =
              std::max(mine.seen_until_viewframe, born[c]);
          LandmarkValue& theirs = out.nodes[c][best];
          theirs.seen_from_viewframe =
              std::min(theirs.seen_from_viewframe, born[n]);
        }
        continue;
      }
      const std::span<const Landmark> below = map.node_landmarks(c);
      for (std::size_t i = 0; i < here.size(); ++i) {
        int best_bits = options.same_landmark_max_bits + 1;
        int best = -1;
        for (std::size_t j = 0; j < below.size(); ++j) {
          const int bits =
              HammingDistance(here[i].descriptor, below[j].descriptor);
          if (bits < best_bits) {
            best_bits = bits;
            best = static_cast<int>(j);
          }
        }
        if (best < 0) continue;
        const double angle = AngleBetween(here[i].bearing_in_route(),
                                          below[best].bearing_in_route());
        const int steps = std::max(1, born[c] - born[n]);
        LandmarkValue& mine = out.nodes[n][i];
        if (born[c] - 1 < valid_until[n][i]) valid_until[n][i] = born[c] - 1;
        mine.seen_until_viewframe =
            std::max(mine.seen_until_viewframe, born[c]);
        out.nodes[c][best].seen_from_viewframe =
            std::min(out.nodes[c][best].seen_from_viewframe, born[n]);
        if (std::isnan(mine.parallax_rad) || steps < mine.parallax_viewframes) {
          mine.parallax_rad = angle;
          mine.parallax_viewframes = steps;
        }
        LandmarkValue& theirs = out.nodes[c][best];
        if (std::isnan(theirs.parallax_rad) ||
            steps < theirs.parallax_viewframes) {
          theirs.parallax_rad = angle;
          theirs.parallax_viewframes = steps;
        }
      }
    }
  }
  for (int n = 0; n < nodes; ++n) {
    const int span = std::max(1, last[n] - born[n] + 1);
    for (std::size_t i = 0; i < out.nodes[n].size(); ++i) {
      LandmarkValue& v = out.nodes[n][i];
      v.homing = std::isnan(v.parallax_rad)
                     ? options.unknown_homing_value
                     : std::clamp(v.parallax_rad / v.parallax_viewframes /
                                      options.near_parallax_rad_per_viewframe,
                                  0.0, 1.0);
      v.valid_until_viewframe = valid_until[n][i];
      const int valid = std::max(1, valid_until[n][i] - born[n] + 1);
      v.rotation = std::clamp(static_cast<double>(valid) / span, 0.0, 1.0);
      // The node's own viewframe homes on it; the viewframes below use it
      // for the rotation only. Weighted by how many viewframes each is for.
      const double below = static_cast<double>(span - 1);
      v.value = (v.homing + below * v.rotation) / (1.0 + below);
    }
  }
  return out;
}

namespace {

// The landmarks of each node pruning keeps as a hard floor: homing_floor
// of each node a viewframe ends at (`owner` >= 0), and with
// keep_endpoints the whole end nodes of the first and (once taught) the
// last viewframe (flagged in `end`).
std::vector<int64_t> HomingFloors(const LtMap& map, const ValueOptions& options,
                                  std::vector<bool>& end) {
  const int nodes = map.node_count();
  const int viewframes = map.viewframe_count();
  std::vector<bool> owned(nodes, false);
  for (int k = 0; k < viewframes; ++k) owned[map.viewframe(k).end_node] = true;
  const int end_first =
      options.keep_endpoints && viewframes > 0 ? map.viewframe(0).end_node : -1;
  const int end_last =
      options.keep_endpoints && viewframes > 1 && map.complete()
          ? map.viewframe(viewframes - 1).end_node
          : -1;
  std::vector<int64_t> floor(nodes, 0);
  end.assign(nodes, false);
  for (int n = 0; n < nodes; ++n) {
    const auto size = static_cast<int64_t>(map.node_landmarks(n).size());
    floor[n] = owned[n] ? std::min<int64_t>(size, options.homing_floor) : 0;
    if (n == end_first || n == end_last) {
      floor[n] = size;
      end[n] = true;
    }
  }
  return floor;
}

// Fits the floors to `capacity` landmarks. With share s, the floors may
// take max(min(all, s × capacity), min(reduced, capacity)), where
// `reduced` is the floors with every viewframe's own (not the route's
// whole ends) at s of itself: floors that fit within s of the capacity
// stay whole; beyond it the viewframes' floors give way, down to s of
// themselves at most, so that part of the capacity goes by value (to the
// landmarks of upper nodes that serve many branches); the ends stay whole
// then. Where even the reduced floors do not fit, every floor shrinks in
// proportion to the capacity, the whole ends with the rest, as at s = 1
// (shrinking the ends first, to spare the viewframes beside them, lost
// the park's reverse goal: measured in the calibration notes above).
void FitFloors(std::vector<int64_t>& floor, const std::vector<bool>& end,
               int64_t capacity, double share) {
  const int64_t sum = std::accumulate(floor.begin(), floor.end(), int64_t{0});
  std::vector<int64_t> reduced = floor;
  for (std::size_t n = 0; n < floor.size(); ++n) {
    if (!end[n]) {
      reduced[n] = static_cast<int64_t>(
          std::ceil(share * static_cast<double>(floor[n]) - 1e-9));
    }
  }
  const int64_t reduced_sum =
      std::accumulate(reduced.begin(), reduced.end(), int64_t{0});
  const auto cap = static_cast<double>(capacity);
  const double allowed =
      std::max(std::min(static_cast<double>(sum), share * cap),
               std::min(static_cast<double>(reduced_sum), cap));
  if (static_cast<double>(sum) <= allowed) return;
  if (static_cast<double>(reduced_sum) <= allowed) {
    // The viewframes' floors give way in proportion to what they hold
    // beyond their reduced part.
    const double t = (allowed - static_cast<double>(reduced_sum)) /
                     static_cast<double>(sum - reduced_sum);
    for (std::size_t n = 0; n < floor.size(); ++n) {
      floor[n] =
          reduced[n] + static_cast<int64_t>(std::floor(
                           t * static_cast<double>(floor[n] - reduced[n])));
    }
    return;
  }
  const double scale = cap / static_cast<double>(sum);
  for (int64_t& f : floor) f = static_cast<int64_t>(std::floor(f * scale));
}

// PruneByValue; a landmark flagged in `last_resort` (when given) goes only
// after every unflagged one.
Status PruneByValueImpl(LtMap& map, int64_t budget_bytes,
                        const MapByteCost& cost, const ValueOptions& options,
                        const std::vector<std::vector<bool>>* last_resort) {
  if (Status s = cost.Validate(); !s) return s;
  if (Status s = options.Validate(); !s) return s;
  MemoryUsage usage = map.Memory();
  if (cost.Of(usage) <= budget_bytes) return OkStatus();
  MemoryUsage bare = usage;
  bare.landmark_count = 0;
  const int64_t bare_bytes = cost.Of(bare);
  if (budget_bytes < bare_bytes) {
    return InvalidArgument(
        "budget_bytes " + FormatNumber(budget_bytes) +
            " is below the map's nodes and viewframes without landmarks, " +
            FormatNumber(bare_bytes) + " bytes",
        "/budget_bytes");
  }
  const int64_t capacity = (budget_bytes - bare_bytes) / cost.landmark_bytes;
  const MapValue value = MeasureValue(map, options);
  const int nodes = map.node_count();

  const int sectors = options.azimuth_sectors;

  // Floors: the first homing_floor of each owned node's keeping order
  // (the route's ends: their whole end nodes), shrunk to the capacity.
  std::vector<bool> end;
  std::vector<int64_t> floor = HomingFloors(map, options, end);
  FitFloors(floor, end, capacity, options.floor_share);
  const int viewframes = map.viewframe_count();

  // The viewframes each node's landmarks serve: [first, last] through it.
  std::vector<int> first(nodes, -1), last(nodes, -1);
  for (int k = 0; k < viewframes; ++k) {
    for (int n = map.viewframe(k).end_node; n >= 0; n = map.node_parent(n)) {
      if (first[n] < 0) first[n] = k;
      last[n] = k;
    }
  }
  struct Item {
    int32_t node;
    int32_t index;
    int32_t from;  // viewframes served: [from, to]; empty when to < from
    int32_t to;
    int32_t sector;
    bool floor;
    bool kept;
  };
  std::vector<Item> items;
  std::vector<std::vector<bool>> keep(nodes);
  // valid[k]: valid landmarks on viewframe k's branch; by_sector[k][s] of
  // them in sector s; home[k]: landmarks of viewframe k's own end node.
  std::vector<int64_t> valid(viewframes, 0);
  std::vector<std::vector<int64_t>> by_sector(viewframes,
                                              std::vector<int64_t>(sectors, 0));
  std::vector<int64_t> home(nodes, 0);
  // home_value[n]: the homing values of node n's kept landmarks.
  std::vector<double> home_value(nodes, 0.0);
  for (int n = 0; n < nodes; ++n) {
    const std::span<const Landmark> landmarks = map.node_landmarks(n);
    keep[n].assign(landmarks.size(), true);
    home[n] = static_cast<int64_t>(landmarks.size());
    for (const LandmarkValue& v : value.nodes[n]) home_value[n] += v.homing;
    const std::vector<int32_t> order =
        KeepingOrder(landmarks, Values(value, n), sectors);
    for (std::size_t r = 0; r < order.size(); ++r) {
      const int32_t i = order[r];
      Item item{n,
                i,
                first[n],
                std::min(last[n], value.nodes[n][i].valid_until_viewframe),
                Sector(landmarks[i], sectors),
                static_cast<int64_t>(r) < floor[n],
                true};
      if (item.from < 0) item.to = item.from - 1;  // serves no viewframe
      for (int k = item.from; k <= item.to; ++k) {
        ++valid[k];
        ++by_sector[k][item.sector];
      }
      items.push_back(item);
    }
  }
  const int64_t sector_target =
      std::max<int64_t>(1, options.branch_target / sectors);
  const auto loss = [&](const Item& item) {
    double l = 0.0;
    bool below_floor = false;
    for (int k = item.from; k <= item.to; ++k) {
      if (valid[k] <= options.branch_target) l += 1.0;
      if (by_sector[k][item.sector] <= sector_target) l += 1.0;
      below_floor = below_floor || valid[k] <= options.branch_floor;
    }
    const LandmarkValue& v = value.nodes[item.node][item.index];
    if (value.owner[item.node] >= 0) {
      if (home[item.node] <= options.branch_target) l += 1.0 + v.homing;
      // Removing it would take the end node below its homing floor.
      below_floor =
          below_floor ||
          (options.homing_value_floor > 0.0 && v.homing > 0.0 &&
           home_value[item.node] - v.homing < options.homing_value_floor);
    }
    if (below_floor) l += kFloorLoss;
    if (last_resort != nullptr && (*last_resort)[item.node][item.index])
      l += kLastResortLoss;
    // Ties (nothing left to lose): the least valuable first.
    return l + 1e-3 * v.value;
  };
  // Lazy greedy: losses only grow as landmarks go, so a popped loss that
  // is still the smallest after recomputing is the true minimum.
  using Entry = std::pair<double, int32_t>;
  std::vector<Entry> heap;
  for (std::size_t j = 0; j < items.size(); ++j) {
    if (!items[j].floor)
      heap.emplace_back(loss(items[j]), static_cast<int32_t>(j));
  }
  const auto greater = [](const Entry& a, const Entry& b) {
    return a.first > b.first;
  };
  std::make_heap(heap.begin(), heap.end(), greater);
  int64_t kept = static_cast<int64_t>(items.size());
  while (kept > capacity && !heap.empty()) {
    std::pop_heap(heap.begin(), heap.end(), greater);
    Entry top = heap.back();
    heap.pop_back();
    Item& item = items[top.second];
    const double now = loss(item);
    if (!heap.empty() && now > heap.front().first) {
      heap.emplace_back(now, top.second);
      std::push_heap(heap.begin(), heap.end(), greater);
      continue;
    }
    item.kept = false;
    keep[item.node][item.index] = false;
    --home[item.node];
    home_value[item.node] -= value.nodes[item.node][item.index].homing;
    --kept;
    for (int k = item.from; k <= item.to; ++k) {
      --valid[k];
      --by_sector[k][item.sector];
    }
  }
  if (Status s = map.KeepLandmarks(keep); !s) return s;
  LTNAV_CHECK(cost.Of(map) <= budget_bytes)
      << "value pruning left " << cost.Of(map) << " bytes over budget "
      << budget_bytes;
  return OkStatus();
}

}  // namespace

Status PruneByValue(LtMap& map, int64_t budget_bytes, const MapByteCost& cost,
                    const ValueOptions& options) {
  return PruneByValueImpl(map, budget_bytes, cost, options, nullptr);
}

Status OnlineValueOptions::Validate() const {
  return FirstError({
      RequireInRange("headroom", headroom, ClosedOpen(0.0, 1.0)),
      RequireAtLeast("far_depth", far_depth, -1),
      value.Validate(),
  });
}

Status PruneByValueWhileTeaching(LtMap& map, int64_t budget_bytes,
                                 const OnlineValueOptions& options,
                                 const MapByteCost& cost) {
  if (Status s = cost.Validate(); !s) return s;
  if (Status s = options.Validate(); !s) return s;
  if (cost.Of(map) <= budget_bytes) return OkStatus();
  if (map.complete())
    return PruneByValue(map, budget_bytes, cost, options.value);
  const auto target = std::max<int64_t>(
      0, static_cast<int64_t>(std::floor(static_cast<double>(budget_bytes) *
                                         (1.0 - options.headroom))));
  const auto bare_bytes = [&cost](const LtMap& m) {
    MemoryUsage bare = m.Memory();
    bare.landmark_count = 0;
    return cost.Of(bare);
  };
  // Too many viewframes for even their bare bookkeeping: merge some by
  // cutting whole levels (as level pruning would), on a copy.
  LtMap pruned = map;
  while (bare_bytes(pruned) > target && pruned.height() > 1) {
    if (Status s = pruned.PruneLevels(1); !s) return s;
  }
  if (bare_bytes(pruned) > budget_bytes) {
    return InvalidArgument(
        "budget_bytes " + FormatNumber(budget_bytes) +
            " is below the map's nodes and viewframes without landmarks, " +
            FormatNumber(bare_bytes(pruned)) + " bytes, even cut to its root",
        "/budget_bytes");
  }
  // What teach stop still needs goes last: the branches of the first
  // viewframe (the start, which the goal is matched against) and of the
  // last (still tracked: removing it would only store it again), and the
  // far landmarks of the upper levels that gap filling merges.
  const int nodes = pruned.node_count();
  std::vector<bool> needed(nodes, false);
  std::vector<int32_t> branch;
  for (int k : {0, pruned.viewframe_count() - 1}) {
    if (k < 0) continue;
    pruned.BranchNodes(k, &branch);
    for (int32_t n : branch) needed[n] = true;
  }
  std::vector<std::vector<bool>> last_resort(nodes);
  for (int n = 0; n < nodes; ++n) {
    last_resort[n].assign(
        pruned.node_landmarks(n).size(),
        needed[n] || pruned.node_depth(n) <= options.far_depth);
  }
  if (Status s = PruneByValueImpl(pruned, std::max(target, bare_bytes(pruned)),
                                  cost, options.value, &last_resort);
      !s) {
    return s;
  }
  map = std::move(pruned);
  return OkStatus();
}

Status FollowabilityOptions::Validate() const {
  return FirstError({
      RequireAtLeast("min_translation_landmarks", min_translation_landmarks, 0),
      RequireAtLeast("n_max", n_max, 1),
      RequireInRange("forward_unseen_weight", forward_unseen_weight,
                     Closed(0.0, 1.0)),
      RequireInRange("reverse_unseen_weight", reverse_unseen_weight,
                     Closed(0.0, 1.0)),
      RequirePositive("effective_landmarks_scale", effective_landmarks_scale),
      RequireInRange("match_rate", match_rate, OpenClosed(0.0, 1.0)),
      RequireAtLeast("time_base_factor", time_base_factor, 1.0),
      RequirePositive("time_limit_ratio", time_limit_ratio),
      RequirePositive("time_softness", time_softness),
      Nested("value", value.Validate()),
  });
}

Followability PredictFollowability(const LtMap& map,
                                   const FollowabilityOptions& options) {
  LTNAV_CHECK(options.Validate().has_value()) << "invalid FollowabilityOptions";
  const MapValue value = MeasureValue(map, options.value);
  const int viewframes = map.viewframe_count();
  if (viewframes == 0) return Followability{};
  // Per direction: the landmarks of viewframe k's branch seen from where
  // the leg to k starts (the viewframe before k along that direction) count
  // fully, the others (their validity begins or ends at k) with that
  // direction's unseen weight.
  const auto predict = [&](bool reverse) {
    const double unseen_weight =
        reverse ? options.reverse_unseen_weight : options.forward_unseen_weight;
    Followability out;
    double homing = 1.0;
    double slowness = 0.0;
    double weakest = 2.0;
    for (int k = 0; k < viewframes; ++k) {
      double effective = 0.0;
      double effective_unseen = 0.0;
      double branch = 0.0;
      double branch_unseen = 0.0;
      double effective_measured = 0.0;
      int64_t taken = 0;
      bool homing_set = true;
      const int approach = reverse ? k + 1 : k - 1;
      const bool has_approach = approach >= 0 && approach < viewframes;
      for (int n = map.viewframe(k).end_node; n >= 0; n = map.node_parent(n)) {
        const std::span<const Landmark> landmarks = map.node_landmarks(n);
        for (std::size_t i = 0; i < landmarks.size(); ++i) {
          const LandmarkValue& v = value.nodes[n][i];
          if (v.valid_until_viewframe < k) continue;
          const bool seen =
              !has_approach || (reverse ? v.seen_until_viewframe >= approach
                                        : v.seen_from_viewframe <= approach);
          if (homing_set && !std::isnan(v.parallax_rad))
            effective_measured += v.homing;
          if (seen) {
            branch += 1.0;
            if (homing_set) effective += v.homing;
          } else {
            branch_unseen += 1.0;
            if (homing_set) effective_unseen += v.homing;
          }
        }
        taken += static_cast<int64_t>(landmarks.size());
        if (taken >= options.min_translation_landmarks) homing_set = false;
      }
      effective += unseen_weight * effective_unseen;
      branch += unseen_weight * branch_unseen;
      const double x = effective / options.effective_landmarks_scale;
      const double p = 1.0 - std::exp(-x * x);
      const double speed =
          std::clamp(options.match_rate * branch / options.n_max, 1e-3, 1.0);
      slowness += 1.0 / speed;
      out.effective_landmarks.push_back(effective);
      out.effective_unseen.push_back(effective_unseen);
      out.effective_measured.push_back(effective_measured);
      out.branch_landmarks.push_back(static_cast<int64_t>(std::lround(branch)));
      out.branch_unseen.push_back(
          static_cast<int64_t>(std::lround(branch_unseen)));
      out.viewframe_success.push_back(p);
      homing *= p;
      if (p < weakest) {
        weakest = p;
        out.weakest_viewframe = k;
      }
    }
    out.time_ratio = options.time_base_factor * slowness / viewframes;
    const double in_time =
        1.0 / (1.0 + std::exp((out.time_ratio - options.time_limit_ratio) /
                              options.time_softness));
    out.success = homing * in_time;
    return out;
  };
  if (options.direction == FollowDirection::kForward) return predict(false);
  if (options.direction == FollowDirection::kReverse) return predict(true);
  Followability forward = predict(false);
  Followability reverse = predict(true);
  return forward.success <= reverse.success ? forward : reverse;
}

namespace {

using NodeData = LtMapSnapshot::NodeData;

// Moves the landmarks of `from` to `to`; one whose descriptor `to` holds
// already is the same landmark and goes.
void MoveLandmarks(NodeData& from, NodeData& to) {
  const bool ids = !from.track_ids.empty() || !to.track_ids.empty();
  if (ids) {
    from.track_ids.resize(from.landmarks.size(), 0);
    to.track_ids.resize(to.landmarks.size(), 0);
  }
  const std::size_t held = to.landmarks.size();
  for (std::size_t i = 0; i < from.landmarks.size(); ++i) {
    bool copy = false;
    for (std::size_t j = 0; j < held && !copy; ++j)
      copy = to.landmarks[j].descriptor == from.landmarks[i].descriptor;
    if (copy) continue;
    to.landmarks.push_back(from.landmarks[i]);
    if (ids) to.track_ids.push_back(from.track_ids[i]);
  }
  from.landmarks.clear();
  from.track_ids.clear();
}

// Drops the nodes flagged in `removed` (never the root; their children
// were re-parented before) and renumbers parents and end nodes.
void RemoveNodes(LtMapSnapshot& s, const std::vector<bool>& removed) {
  std::vector<int32_t> index(s.nodes.size(), -1);
  std::vector<NodeData> kept;
  for (std::size_t i = 0; i < s.nodes.size(); ++i) {
    if (removed[i]) continue;
    index[i] = static_cast<int32_t>(kept.size());
    kept.push_back(std::move(s.nodes[i]));
  }
  for (std::size_t i = 1; i < kept.size(); ++i)
    kept[i].parent = index[kept[i].parent];
  s.nodes = std::move(kept);
  for (Viewframe& v : s.viewframes) v.end_node = index[v.end_node];
}

// The tree tidied as after pruning: a node (not the root) with one child
// and no viewframe of its own takes in its child's landmarks, children and
// viewframes; then neighbouring viewframes left with one end node merge
// (the first and the last keep their places).
void Tidy(LtMapSnapshot& s) {
  for (bool changed = true; changed;) {
    changed = false;
    const std::size_t n = s.nodes.size();
    std::vector<int> children(n, 0), ending(n, 0);
    std::vector<int32_t> only_child(n, -1);
    for (std::size_t i = 1; i < n; ++i) {
      ++children[s.nodes[i].parent];
      only_child[s.nodes[i].parent] = static_cast<int32_t>(i);
    }
    for (const Viewframe& v : s.viewframes) ++ending[v.end_node];
    for (std::size_t p = n; p-- > 1;) {
      if (children[p] != 1 || ending[p] != 0) continue;
      const int32_t c = only_child[p];
      MoveLandmarks(s.nodes[c], s.nodes[p]);
      for (std::size_t i = c + 1; i < n; ++i)
        if (s.nodes[i].parent == c) s.nodes[i].parent = static_cast<int32_t>(p);
      for (Viewframe& v : s.viewframes)
        if (v.end_node == c) v.end_node = static_cast<int32_t>(p);
      std::vector<bool> removed(n, false);
      removed[c] = true;
      RemoveNodes(s, removed);
      changed = true;
      break;
    }
  }
  internal::MergeViewframesSharingEndNode(s.viewframes, s.complete);
}

}  // namespace

Status MergeViewframe(LtMap& map, int k, int into) {
  const int count = map.viewframe_count();
  const int last = map.complete() ? count - 2 : count - 1;
  if (k < 1 || k > last) {
    return InvalidArgument(
        "viewframe " + std::to_string(k) + " cannot be merged: it must be in " +
            "[1, " + std::to_string(last) +
            "] (the first and, once complete, the last viewframe stay)",
        "/viewframe");
  }
  if ((into != k - 1 && into != k + 1) || into >= count) {
    return InvalidArgument(
        "into " + std::to_string(into) + " must be a neighbour of viewframe " +
            std::to_string(k) + " in [0, " + std::to_string(count - 1) + "]",
        "/into");
  }
  LtMapSnapshot s = map.Snapshot();
  const int32_t end = s.viewframes[k].end_node;
  const int32_t neighbour_end = s.viewframes[into].end_node;
  bool leaf = end != 0 && end != neighbour_end;
  for (int j = 0; j < count && leaf; ++j)
    leaf = j == k || s.viewframes[j].end_node != end;
  for (std::size_t i = 1; i < s.nodes.size() && leaf; ++i)
    leaf = s.nodes[i].parent != end;
  if (into == 0 || (s.complete && into == count - 1)) {
    // The start and the goal keep their places, as when viewframes that
    // share an end node collapse.
    internal::FoldIntoEndpoint(s.viewframes[k], s.viewframes[into]);
  } else {
    internal::FoldViewframe(s.viewframes[k], s.viewframes[into]);
  }
  s.viewframes.erase(s.viewframes.begin() + k);
  if (leaf) {
    MoveLandmarks(s.nodes[end], s.nodes[neighbour_end]);
    std::vector<bool> removed(s.nodes.size(), false);
    removed[end] = true;
    RemoveNodes(s, removed);
  }
  Tidy(s);
  for (NodeData& node : s.nodes) node.landmarks.shrink_to_fit();
  Result<LtMap> merged = LtMap::FromSnapshot(s);
  // The edits keep every invariant; a failure here is a bug.
  LTNAV_CHECK(merged.has_value()) << merged.error().message;
  map = std::move(merged).value();
  return OkStatus();
}

namespace {

// E of viewframe `target` for a leg that starts at viewframe `approach`
// (PredictFollowability's count, with approach in place of the
// neighbour), scaled to the `keep` landmarks pruning leaves its homing set.
double LegHoming(const LtMap& map, const MapValue& value,
                 const FollowabilityOptions& options, int target, int approach,
                 int64_t keep) {
  const bool reverse = approach > target;
  const double unseen_weight =
      reverse ? options.reverse_unseen_weight : options.forward_unseen_weight;
  double effective = 0.0;
  int64_t taken = 0;
  for (int n = map.viewframe(target).end_node;
       n >= 0 && taken < options.min_translation_landmarks;
       n = map.node_parent(n)) {
    const std::span<const Landmark> landmarks = map.node_landmarks(n);
    for (std::size_t i = 0; i < landmarks.size(); ++i) {
      const LandmarkValue& v = value.nodes[n][i];
      if (v.valid_until_viewframe < target) continue;
      const bool seen = reverse ? v.seen_until_viewframe >= approach
                                : v.seen_from_viewframe <= approach;
      effective += (seen ? 1.0 : unseen_weight) * v.homing;
    }
    taken += static_cast<int64_t>(landmarks.size());
  }
  if (taken > keep && taken > 0)
    effective *= static_cast<double>(keep) / static_cast<double>(taken);
  return effective;
}

// Whether viewframe k lies within max_offset_m of the chord between its
// neighbours' places (true without places, or with no limit).
bool Straight(const LtMap& map, int k, double max_offset_m) {
  if (max_offset_m < 0.0) return true;
  const Viewframe& before = map.viewframe(k - 1);
  const Viewframe& here = map.viewframe(k);
  const Viewframe& after = map.viewframe(k + 1);
  if (!before.has_position || !here.has_position || !after.has_position)
    return true;
  const Eigen::Vector3d chord =
      after.position_in_route - before.position_in_route;
  const Eigen::Vector3d off = here.position_in_route - before.position_in_route;
  const double length = chord.norm();
  const double offset =
      length > 0.0 ? chord.cross(off).norm() / length : off.norm();
  return offset <= max_offset_m;
}

}  // namespace

Result<int> MergeViewframesForBudget(LtMap& map, int64_t budget_bytes,
                                     const MapByteCost& cost,
                                     const FollowabilityOptions& options,
                                     double min_success) {
  if (Status s = options.Validate(); !s) return s.error();
  if (Status s = cost.Validate(); !s) return s.error();
  if (Status s = RequireInRange("min_success", min_success, Closed(0.0, 1.0));
      !s) {
    return s.error();
  }
  const ValueOptions& value_options = options.value;
  int merged = 0;
  for (;;) {
    MemoryUsage bare = map.Memory();
    bare.landmark_count = 0;
    if (budget_bytes < cost.Of(bare)) break;  // PruneByValue says why
    const int64_t capacity =
        (budget_bytes - cost.Of(bare)) / cost.landmark_bytes;
    const int count = map.viewframe_count();
    // The homing floors only (homing_floor per end node, the route's ends
    // too): merging does not make room for the whole ends nor for the
    // branch floor. Counting them (the whole ends, and branch_floor -
    // homing_floor per viewframe) merged deeper and lost goals on the
    // tuning worlds (measured in the calibration notes above).
    std::vector<bool> owned(map.node_count(), false);
    for (int k = 0; k < count; ++k) owned[map.viewframe(k).end_node] = true;
    int64_t floors = 0;
    for (int n = 0; n < map.node_count(); ++n) {
      if (owned[n]) {
        floors += std::min<int64_t>(
            static_cast<int64_t>(map.node_landmarks(n).size()),
            value_options.homing_floor);
      }
    }
    if (floors <= capacity || value_options.homing_floor == 0) break;
    const int64_t wanted =
        (floors - capacity + value_options.homing_floor - 1) /
        value_options.homing_floor;
    const MapValue value = MeasureValue(map, value_options);
    const auto success = [&options](double effective) {
      const double x = effective / options.effective_landmarks_scale;
      return 1.0 - std::exp(-x * x);
    };
    std::vector<std::pair<double, int>> candidates;  // (success, k)
    const int last = map.complete() ? count - 2 : count - 1;
    for (int k = 1; k + 1 < count && k <= last; ++k) {
      double p = 1.0;
      if (options.direction != FollowDirection::kReverse) {
        p = std::min(p, success(LegHoming(map, value, options, k + 1, k - 1,
                                          value_options.homing_floor)));
      }
      if (options.direction != FollowDirection::kForward) {
        p = std::min(p, success(LegHoming(map, value, options, k - 1, k + 1,
                                          value_options.homing_floor)));
      }
      if (p >= min_success &&
          Straight(map, k, value_options.merge_max_offset_m))
        candidates.emplace_back(p, k);
    }
    std::stable_sort(
        candidates.begin(), candidates.end(),
        [](const auto& a, const auto& b) { return a.first > b.first; });
    std::vector<bool> taken(count, false);
    std::vector<int> round;
    for (const auto& [p, k] : candidates) {
      if (static_cast<int64_t>(round.size()) >= wanted) break;
      if (taken[k - 1] || taken[k] || taken[k + 1]) continue;
      taken[k] = true;
      round.push_back(k);
    }
    if (round.empty()) break;
    // Highest first, so the indices of the others stay.
    std::sort(round.rbegin(), round.rend());
    for (int k : round) {
      // Into the neighbour with the smaller end node; a landmark it holds
      // already (a copy within same_landmark_max_bits) is dropped first, so
      // no node holds one landmark twice.
      const auto size_of = [&map](int j) {
        return map.node_landmarks(map.viewframe(j).end_node).size();
      };
      const int into = size_of(k + 1) <= size_of(k - 1) ? k + 1 : k - 1;
      const int from_node = map.viewframe(k).end_node;
      const int into_node = map.viewframe(into).end_node;
      bool leaf = from_node != into_node && from_node != 0;
      for (int j = 0; j < map.viewframe_count() && leaf; ++j)
        leaf = j == k || map.viewframe(j).end_node != from_node;
      for (int n = 1; n < map.node_count() && leaf; ++n)
        leaf = map.node_parent(n) != from_node;
      if (leaf) {
        std::vector<std::vector<bool>> keep(map.node_count());
        for (int n = 0; n < map.node_count(); ++n)
          keep[n].assign(map.node_landmarks(n).size(), true);
        const std::span<const Landmark> from = map.node_landmarks(from_node);
        const std::span<const Landmark> to = map.node_landmarks(into_node);
        for (std::size_t i = 0; i < from.size(); ++i) {
          for (const Landmark& l : to) {
            if (HammingDistance(from[i].descriptor, l.descriptor) <=
                value_options.same_landmark_max_bits) {
              keep[from_node][i] = false;
              break;
            }
          }
        }
        if (Status s = map.KeepLandmarks(keep); !s) return s.error();
      }
      if (Status s = MergeViewframe(map, k, into); !s) return s.error();
      ++merged;
    }
  }
  return merged;
}

Result<int> PruneByValueMerging(LtMap& map, int64_t budget_bytes,
                                const MapByteCost& cost,
                                const FollowabilityOptions& options,
                                int max_level_cuts) {
  if (Status s = options.Validate(); !s) return s.error();
  if (Status s = RequireAtLeast("max_level_cuts", max_level_cuts, 0); !s)
    return s.error();
  if (Status s = cost.Validate(); !s) return s.error();
  if (cost.Of(map) <= budget_bytes) return 0;  // it fits: nothing to cut
  std::optional<LtMap> best;
  int best_cuts = 0;
  double best_success = -1.0;
  std::optional<Error> first_error;
  for (int cuts = 0; cuts <= max_level_cuts; ++cuts) {
    if (cuts > 0 && cuts >= map.height()) break;
    LtMap cut = map;
    if (Status s = cut.PruneLevels(cuts); !s) return s.error();
    // Thinned as cut, and thinned after merging the viewframes homing
    // survives without (when any).
    for (const bool merge : {false, true}) {
      LtMap candidate = cut;
      if (merge) {
        Result<int> merged =
            MergeViewframesForBudget(candidate, budget_bytes, cost, options);
        if (!merged) return merged.error();
        if (*merged == 0) continue;
      }
      if (Status s = PruneByValue(candidate, budget_bytes, cost, options.value);
          !s) {
        if (!first_error) first_error = s.error();
        continue;
      }
      const double success = PredictFollowability(candidate, options).success;
      if (!best || success > best_success + 0.02) {
        best = std::move(candidate);
        best_cuts = cuts;
        best_success = success;
      }
    }
  }
  if (!best) return *first_error;
  map = std::move(*best);
  return best_cuts;
}

}  // namespace ltnav::engine
