#include "engine/ltmap/lt_map_value.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <set>
#include <span>
#include <vector>

#include "engine/ltmap/internal/fold_viewframe.h"
#include "engine/ltmap/lt_map.h"
#include "engine/ltmap/synthetic_route.h"
#include "tests/support/lt_map_builders.h"

namespace ltnav::engine {
namespace {

using test::DescriptorFor;
using test::ExpectValid;
using test::IdOf;
using test::Tracked;

// A synthetic teach with real depth and many landmarks per node.
LtMap SyntheticMap() {
  SyntheticRouteOptions route_options;
  route_options.length_m = 30.0;
  route_options.landmark_count = 1500;
  const SyntheticRoute route = MakeSyntheticRoute(route_options);
  Result<LtMap> map = TeachSyntheticRoute(route, LtMap::Options{});
  EXPECT_TRUE(map.has_value()) << map.error().message;
  return std::move(map).value();
}

// Three viewframes. The first tracks ids 1..100; at the second, ids 1..20
// have moved by 0.1 rad and are stored again (new track ids, the same
// descriptors, as the teach re-stores a near landmark), ids 21..100 are
// still tracked, and ids 200..259 are new; the third tracks 21..100 and
// 200..259 and adds 300..359.
LtMap RestoredMap() {
  LtMap map = LtMap::Create(LtMap::Options{}).value();
  std::vector<TrackedLandmark> first = Tracked(1, 100);
  EXPECT_TRUE(map.AddViewframe(first, Eigen::Vector3d(0, 0, 0)));
  std::vector<TrackedLandmark> second = Tracked(21, 80);
  for (int32_t id = 1; id <= 20; ++id) {
    const Bearing b = test::BearingFor(id);
    const AzEl az_el = AzElFromBearing(b);
    second.push_back(
        {static_cast<uint64_t>(1000 + id), DescriptorFor(id),
         BearingFromAzEl(az_el.azimuth_rad + 0.1, az_el.elevation_rad)});
  }
  for (const TrackedLandmark& t : Tracked(200, 60)) second.push_back(t);
  EXPECT_TRUE(map.AddViewframe(second, Eigen::Vector3d(1, 0, 0)));
  std::vector<TrackedLandmark> third = Tracked(21, 80);
  for (const TrackedLandmark& t : Tracked(200, 60)) third.push_back(t);
  for (const TrackedLandmark& t : Tracked(300, 60)) third.push_back(t);
  EXPECT_TRUE(map.AddViewframe(third, Eigen::Vector3d(2, 0, 0)));
  map.FinishTeach();
  // (Not ExpectValid: a re-stored landmark is on one branch twice, as the
  // teach stores it.)
  EXPECT_TRUE(map.CheckInvariants());
  return map;
}

// Three viewframes. The first tracks ids 1..100 (node A); the second
// adds 200..259 (node B, below A); at the third only 200..219 of B are
// still tracked, so B ends and the teach stores them again in the third
// viewframe's node C (a sibling of B), with 300..359 new there.
LtMap RehomedMap() {
  LtMap map = LtMap::Create(LtMap::Options{}).value();
  EXPECT_TRUE(map.AddViewframe(Tracked(1, 100), Eigen::Vector3d(0, 0, 0)));
  EXPECT_TRUE(
      map.AddViewframe(test::Concat({Tracked(1, 100), Tracked(200, 60)}),
                       Eigen::Vector3d(1, 0, 0)));
  EXPECT_TRUE(map.AddViewframe(
      test::Concat({Tracked(1, 100), Tracked(200, 20), Tracked(300, 60)}),
      Eigen::Vector3d(2, 0, 0)));
  map.FinishTeach();
  EXPECT_TRUE(map.CheckInvariants());
  return map;
}

int64_t EndNodeLandmarks(const LtMap& map, int k) {
  return static_cast<int64_t>(
      map.node_landmarks(map.viewframe(k).end_node).size());
}

TEST(LtMapValue, ByteCostCountsLikeMemoryByDefault) {
  const LtMap map = SyntheticMap();
  EXPECT_EQ(MapByteCost{}.Of(map), map.Memory().total_bytes());
  const MapByteCost cost{100, 72, 13, 33};
  const MemoryUsage u = map.Memory();
  EXPECT_EQ(cost.Of(map), 100 + 72 * u.landmark_count + 13 * u.node_count +
                              33 * u.viewframe_count);
  EXPECT_FALSE(MapByteCost({0, 0, 1, 1}).Validate());
}

TEST(LtMapValue, ARestoredLandmarkShowsItsParallaxAndItsStaleCopyLosesValue) {
  const LtMap map = RestoredMap();
  const MapValue value = MeasureValue(map);
  const int n0 = map.viewframe(0).end_node;
  const int n1 = map.viewframe(1).end_node;
  ASSERT_NE(n0, n1);
  const auto lm0 = map.node_landmarks(n0);
  const auto lm1 = map.node_landmarks(n1);
  for (std::size_t i = 0; i < lm0.size(); ++i) {
    const LandmarkValue& v = value.nodes[n0][i];
    if (IdOf(lm0[i]) <= 20) {
      // Stored again one viewframe later, 0.1 rad away: near, and its
      // stored bearing is stale below.
      // 0.1 rad of azimuth: 0.1 · cos(elevation) of angle.
      EXPECT_GT(v.parallax_rad, 0.07) << IdOf(lm0[i]);
      EXPECT_LE(v.parallax_rad, 0.1 + 1e-6) << IdOf(lm0[i]);
      EXPECT_EQ(v.parallax_viewframes, 1);
      EXPECT_DOUBLE_EQ(v.homing, 1.0);
      EXPECT_LT(v.rotation, 1.0);
    } else {
      EXPECT_TRUE(std::isnan(v.parallax_rad)) << IdOf(lm0[i]);
      EXPECT_DOUBLE_EQ(v.rotation, 1.0);
    }
  }
  int restored = 0;
  for (std::size_t i = 0; i < lm1.size(); ++i) {
    if (IdOf(lm1[i]) <= 20) {
      ++restored;
      EXPECT_GT(value.nodes[n1][i].parallax_rad, 0.07);
    }
  }
  EXPECT_EQ(restored, 20);
}

// A landmark of viewframe 1's node that the teach stored again at
// viewframe 2 (its node had ended) was seen there: a reverse repeat
// coming from viewframe 2 finds it. One lost before viewframe 2 was not.
TEST(LtMapValue, ALandmarkStoredAgainOnTheNextBranchIsSeenThere) {
  const LtMap map = RehomedMap();
  const int b = map.viewframe(1).end_node;
  const int c = map.viewframe(2).end_node;
  ASSERT_NE(map.node_parent(c), b) << "the third branch must not pass B";
  const MapValue value = MeasureValue(map);
  const auto in_b = map.node_landmarks(b);
  ASSERT_EQ(in_b.size(), 60u);
  for (std::size_t i = 0; i < in_b.size(); ++i) {
    const LandmarkValue& v = value.nodes[b][i];
    EXPECT_EQ(v.seen_from_viewframe, 1) << IdOf(in_b[i]);
    EXPECT_EQ(v.seen_until_viewframe, IdOf(in_b[i]) < 220 ? 2 : 1)
        << IdOf(in_b[i]);
    EXPECT_EQ(v.valid_until_viewframe, 1) << IdOf(in_b[i]);
  }
  const auto in_c = map.node_landmarks(c);
  for (std::size_t i = 0; i < in_c.size(); ++i) {
    EXPECT_EQ(value.nodes[c][i].seen_from_viewframe,
              IdOf(in_c[i]) < 300 ? 1 : 2)
        << IdOf(in_c[i]);
  }
  // Reverse, at viewframe 1 (the leg from viewframe 2): the 40 of B lost
  // before viewframe 2 are the unseen part, at their unknown homing value.
  FollowabilityOptions reverse;
  reverse.direction = FollowDirection::kReverse;
  const Followability f = PredictFollowability(map, reverse);
  EXPECT_NEAR(f.effective_unseen[1], 40 * ValueOptions{}.unknown_homing_value,
              1e-9);
  EXPECT_EQ(f.branch_unseen[1], 40);
}

TEST(LtMapValue, ALandmarkThatServesManyViewframesOutlivesALeafs) {
  LtMap map = RestoredMap();
  const int n0 = map.viewframe(0).end_node;
  const int n1 = map.viewframe(1).end_node;
  const int n2 = map.viewframe(2).end_node;
  // The stale copies' bearings hold for their own viewframe only.
  const MapValue value = MeasureValue(map);
  for (std::size_t i = 0; i < map.node_landmarks(n0).size(); ++i) {
    EXPECT_EQ(value.nodes[n0][i].valid_until_viewframe,
              IdOf(map.node_landmarks(n0)[i]) <= 20 ? 0 : 2);
  }
  const std::size_t s0 = map.node_landmarks(n0).size();
  const std::size_t s1 = map.node_landmarks(n1).size();
  const std::size_t s2 = map.node_landmarks(n2).size();
  const int64_t budget =
      MapByteCost{}.Of(map) - 20 * static_cast<int64_t>(sizeof(Landmark));
  ValueOptions options;
  options.homing_floor = 0;
  options.keep_endpoints = false;  // n0 and n2 are the route's ends

  ASSERT_TRUE(PruneByValue(map, budget, {}, options));

  EXPECT_TRUE(map.CheckInvariants());
  // n0 serves three viewframes, n1 two, the leaf n2 one: the leaf pays.
  EXPECT_EQ(map.node_landmarks(n0).size(), s0);
  EXPECT_EQ(map.node_landmarks(n1).size(), s1);
  EXPECT_EQ(map.node_landmarks(n2).size(), s2 - 20);
}

TEST(LtMapValue, PruningIsExactToTheBudgetAndKeepsEveryViewframe) {
  const LtMap full = SyntheticMap();
  const MapByteCost cost{120, 72, 13, 33};
  for (double share : {0.8, 0.6, 0.4, 0.25}) {
    LtMap map = full;
    const auto budget = static_cast<int64_t>(share * cost.Of(full));

    ASSERT_TRUE(PruneByValue(map, budget, cost)) << share;

    ExpectValid(map);
    EXPECT_LE(cost.Of(map), budget) << share;
    EXPECT_LT(budget - cost.Of(map), cost.landmark_bytes) << share;
    EXPECT_EQ(map.viewframe_count(), full.viewframe_count());
    EXPECT_EQ(map.node_count(), full.node_count());
    for (int k = 0; k < map.viewframe_count(); ++k) {
      EXPECT_EQ(map.viewframe(k).position_in_route,
                full.viewframe(k).position_in_route);
    }
  }
}

TEST(LtMapValue, EveryViewframeKeepsItsHomingFloorWhenTheBudgetAllows) {
  const LtMap full = SyntheticMap();
  LtMap map = full;
  ValueOptions options;
  options.homing_floor = 40;
  options.keep_endpoints = false;  // a floor of their own, tested below
  const auto budget = static_cast<int64_t>(0.4 * MapByteCost{}.Of(full));

  ASSERT_TRUE(PruneByValue(map, budget, {}, options));

  for (int k = 0; k < map.viewframe_count(); ++k) {
    EXPECT_GE(EndNodeLandmarks(map, k),
              std::min<int64_t>(40, EndNodeLandmarks(full, k)))
        << "viewframe " << k;
  }
}

// What the floors count, measured on the full map (the pruner's own
// measure): per viewframe, the landmarks `pruned` kept on its branch whose
// bearing is valid there, and the homing values its end node kept.
struct FloorCounts {
  std::vector<int64_t> branch_valid;
  std::vector<double> home_value;
};

FloorCounts CountFloors(const LtMap& full, const LtMap& pruned) {
  const MapValue value = MeasureValue(full);
  // Which of the full map's landmarks each node kept (pruning keeps the
  // nodes; a node holds a descriptor once).
  std::vector<std::vector<bool>> kept(full.node_count());
  for (int n = 0; n < full.node_count(); ++n) {
    const std::span<const Landmark> before = full.node_landmarks(n);
    kept[n].assign(before.size(), false);
    for (const Landmark& l : pruned.node_landmarks(n)) {
      for (std::size_t i = 0; i < before.size(); ++i) {
        if (before[i].descriptor == l.descriptor) kept[n][i] = true;
      }
    }
  }
  FloorCounts out;
  for (int k = 0; k < full.viewframe_count(); ++k) {
    int64_t valid = 0;
    for (int n = full.viewframe(k).end_node; n >= 0; n = full.node_parent(n)) {
      for (std::size_t i = 0; i < kept[n].size(); ++i) {
        if (kept[n][i] && value.nodes[n][i].valid_until_viewframe >= k) ++valid;
      }
    }
    double home = 0.0;
    const int e = full.viewframe(k).end_node;
    for (std::size_t i = 0; i < kept[e].size(); ++i) {
      if (kept[e][i]) home += value.nodes[e][i].homing;
    }
    out.branch_valid.push_back(valid);
    out.home_value.push_back(home);
  }
  return out;
}

TEST(LtMapValue, TheBranchFloorHoldsEveryViewframesValidLandmarks) {
  const LtMap full = SyntheticMap();
  const auto budget = static_cast<int64_t>(0.25 * MapByteCost{}.Of(full));
  ValueOptions options;
  options.branch_floor = 0;
  LtMap unfloored = full;
  ASSERT_TRUE(PruneByValue(unfloored, budget, {}, options));
  const FloorCounts before = CountFloors(full, unfloored);
  const int64_t weakest =
      *std::min_element(before.branch_valid.begin(), before.branch_valid.end());
  const FloorCounts untouched = CountFloors(full, full);
  const int64_t full_weakest = *std::min_element(untouched.branch_valid.begin(),
                                                 untouched.branch_valid.end());
  ASSERT_LT(weakest + 10, full_weakest) << "the budget thins no branch";

  options.branch_floor = static_cast<int>(weakest + 10);
  LtMap map = full;
  ASSERT_TRUE(PruneByValue(map, budget, {}, options));

  EXPECT_LE(MapByteCost{}.Of(map), budget);
  EXPECT_LT(budget - MapByteCost{}.Of(map), MapByteCost{}.landmark_bytes);
  const FloorCounts after = CountFloors(full, map);
  for (int k = 0; k < map.viewframe_count(); ++k) {
    EXPECT_GE(after.branch_valid[k], options.branch_floor) << "viewframe " << k;
  }
}

TEST(LtMapValue, TheHomingValueFloorHoldsEveryEndNodesHomingValues) {
  const LtMap full = SyntheticMap();
  const auto budget = static_cast<int64_t>(0.25 * MapByteCost{}.Of(full));
  // Without the landmark-count floor, which would hold the end nodes on
  // its own.
  ValueOptions options;
  options.homing_floor = 0;
  options.branch_floor = 0;
  options.keep_endpoints = false;
  LtMap unfloored = full;
  ASSERT_TRUE(PruneByValue(unfloored, budget, {}, options));
  const FloorCounts before = CountFloors(full, unfloored);
  const FloorCounts untouched = CountFloors(full, full);
  // A floor every end node can meet, and that the unfloored prune leaves
  // some end node below.
  double floor = 1e9;
  for (double v : untouched.home_value) floor = std::min(floor, v);
  floor *= 0.9;
  const int short_nodes = static_cast<int>(
      std::count_if(before.home_value.begin(), before.home_value.end(),
                    [floor](double v) { return v < floor; }));
  ASSERT_GT(short_nodes, 0) << "no end node short of " << floor;

  options.homing_value_floor = floor;
  LtMap map = full;
  ASSERT_TRUE(PruneByValue(map, budget, {}, options));

  EXPECT_LE(MapByteCost{}.Of(map), budget);
  const FloorCounts after = CountFloors(full, map);
  for (int k = 0; k < map.viewframe_count(); ++k) {
    EXPECT_GE(after.home_value[k], floor - 1e-9) << "viewframe " << k;
  }
}

// The first and the last viewframe are the goals of a repeat either way:
// their end nodes keep every landmark (a hard floor), where without it
// value pruning thins them like any other.
TEST(LtMapValue, TheRoutesEndsKeepTheirWholeEndNodes) {
  const LtMap full = SyntheticMap();
  const int last = full.viewframe_count() - 1;
  const int64_t budget = MapByteCost{}.Of(full) * 6 / 10;
  for (const bool keep : {true, false}) {
    LtMap map = full;
    ValueOptions options;
    options.keep_endpoints = keep;
    ASSERT_TRUE(PruneByValue(map, budget, {}, options));
    EXPECT_LE(MapByteCost{}.Of(map), budget);
    const bool first_whole =
        EndNodeLandmarks(map, 0) == EndNodeLandmarks(full, 0);
    const bool last_whole =
        EndNodeLandmarks(map, last) == EndNodeLandmarks(full, last);
    EXPECT_EQ(first_whole && last_whole, keep)
        << "first " << EndNodeLandmarks(map, 0) << " of "
        << EndNodeLandmarks(full, 0) << ", last " << EndNodeLandmarks(map, last)
        << " of " << EndNodeLandmarks(full, last);
  }
}

TEST(LtMapValue, KeptLandmarksStaySpreadOverAzimuth) {
  const LtMap full = SyntheticMap();
  LtMap map = full;
  const auto budget = static_cast<int64_t>(0.25 * MapByteCost{}.Of(full));
  ASSERT_TRUE(PruneByValue(map, budget));
  const auto sectors = [](std::span<const Landmark> landmarks) {
    std::set<int> s;
    for (const Landmark& l : landmarks) {
      s.insert(static_cast<int>((WrapToPi(l.azimuth_rad) + kPi) / (2.0 * kPi) *
                                12.0));
    }
    return s.size();
  };
  for (int n = 0; n < map.node_count(); ++n) {
    const std::size_t kept = map.node_landmarks(n).size();
    const std::size_t before = sectors(full.node_landmarks(n));
    // A node that keeps at least one landmark per sector it had covers them.
    if (kept >= 12) {
      EXPECT_EQ(sectors(map.node_landmarks(n)), before) << "node " << n;
    }
  }
}

TEST(LtMapValue, ABudgetBelowTheBareStructureIsRefusedAndTheMapUnchanged) {
  LtMap map = SyntheticMap();
  const LtMapSnapshot before = map.Snapshot();
  const Status s = PruneByValue(map, 10);
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(s.error().pointer, "/budget_bytes");
  EXPECT_EQ(map.Snapshot(), before);
}

TEST(LtMapValue, AValuePrunedMapRoundTripsThroughItsSnapshot) {
  LtMap map = SyntheticMap();
  ASSERT_TRUE(PruneByValue(map, MapByteCost{}.Of(map) / 3));
  Result<LtMap> restored = LtMap::FromSnapshot(map.Snapshot());
  ASSERT_TRUE(restored.has_value()) << restored.error().message;
  EXPECT_EQ(restored->Snapshot(), map.Snapshot());
  EXPECT_EQ(restored->Memory().total_bytes(), map.Memory().total_bytes());
}

TEST(LtMapValue, LevelPruningToABudgetCutsAsFewLevelsAsFit) {
  const LtMap full = SyntheticMap();
  const MapByteCost cost;
  LtMap one = full;
  ASSERT_TRUE(one.PruneLevels(1));
  LtMap two = full;
  ASSERT_TRUE(two.PruneLevels(2));
  // Between one and two levels cut: two levels.
  LtMap map = full;
  ASSERT_TRUE(map.PruneToBudget(cost.Of(one) - 1, cost));
  EXPECT_EQ(map.Snapshot(), two.Snapshot());
  LtMap unchanged = full;
  ASSERT_TRUE(unchanged.PruneToBudget(cost.Of(full), cost));
  EXPECT_EQ(unchanged.Snapshot(), full.Snapshot());
  LtMap refused = full;
  EXPECT_FALSE(refused.PruneToBudget(10, cost));
  EXPECT_EQ(refused.Snapshot(), full.Snapshot());
}

TEST(LtMapValue, KeepLandmarksRefusesAMaskOfTheWrongShape) {
  LtMap map = RestoredMap();
  std::vector<std::vector<bool>> keep(map.node_count());
  const Status s = map.KeepLandmarks(keep);
  ASSERT_FALSE(s);
  EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
  EXPECT_FALSE(map.KeepLandmarks({}));
}

TEST(LtMapValue, PredictedFollowabilityFallsAsTheBudgetShrinks) {
  const LtMap full = SyntheticMap();
  double previous = 2.0;
  double previous_fewest = 1e9;
  for (double share : {1.0, 0.6, 0.3, 0.1}) {
    LtMap map = full;
    ASSERT_TRUE(PruneByValue(
        map, static_cast<int64_t>(share * MapByteCost{}.Of(full))));
    const Followability f = PredictFollowability(map);
    ASSERT_EQ(f.viewframe_success.size(),
              static_cast<std::size_t>(map.viewframe_count()));
    ASSERT_EQ(f.effective_landmarks.size(), f.viewframe_success.size());
    const double fewest = *std::min_element(f.effective_landmarks.begin(),
                                            f.effective_landmarks.end());
    EXPECT_LE(f.success, previous) << share;
    EXPECT_LE(fewest, previous_fewest) << share;
    EXPECT_GE(f.success, 0.0);
    EXPECT_GE(f.weakest_viewframe, 0);
    previous = f.success;
    previous_fewest = fewest;
  }
  // A map thinned to a tenth is predicted to fail.
  EXPECT_LT(previous, 0.5);
}

// E and B are the seen landmarks plus the direction's unseen weight times
// the unseen ones; forward, a landmark born at k (tracked on the way to k)
// is the unseen part, and with the default weight it counts fully.
TEST(LtMapValue, PredictionWeighsLandmarksNotSeenOnTheApproach) {
  const LtMap map = SyntheticMap();
  for (const FollowDirection direction :
       {FollowDirection::kForward, FollowDirection::kReverse}) {
    FollowabilityOptions none;
    none.direction = direction;
    none.forward_unseen_weight = 0.0;
    none.reverse_unseen_weight = 0.0;
    FollowabilityOptions full = none;
    full.forward_unseen_weight = 1.0;
    full.reverse_unseen_weight = 1.0;
    const Followability seen_only = PredictFollowability(map, none);
    const Followability all = PredictFollowability(map, full);
    ASSERT_EQ(all.effective_unseen.size(),
              static_cast<std::size_t>(map.viewframe_count()));
    ASSERT_EQ(all.branch_unseen.size(), all.effective_unseen.size());
    double unseen = 0.0;
    for (int k = 0; k < map.viewframe_count(); ++k) {
      EXPECT_NEAR(all.effective_landmarks[k],
                  seen_only.effective_landmarks[k] + all.effective_unseen[k],
                  1e-9)
          << k;
      EXPECT_NEAR(all.branch_landmarks[k],
                  seen_only.branch_landmarks[k] + all.branch_unseen[k], 1.0)
          << k;
      EXPECT_EQ(all.effective_unseen[k], seen_only.effective_unseen[k]) << k;
      unseen += all.effective_unseen[k];
    }
    // The synthetic teach stores new landmarks along the way: some are not
    // seen where a leg starts, and counting them cannot lower the success.
    EXPECT_GT(unseen, 0.0);
    EXPECT_GE(all.success, seen_only.success);
  }
  // Forward by default: landmarks born at k count fully.
  FollowabilityOptions forward;
  forward.direction = FollowDirection::kForward;
  FollowabilityOptions counted = forward;
  counted.forward_unseen_weight = 1.0;
  EXPECT_EQ(PredictFollowability(map, forward).effective_landmarks,
            PredictFollowability(map, counted).effective_landmarks);
}

// The predicted time is the Eq. 9 estimate times time_base_factor.
TEST(LtMapValue, PredictedTimeScalesWithTheBaseFactor) {
  const LtMap map = SyntheticMap();
  FollowabilityOptions one;
  one.time_base_factor = 1.0;
  FollowabilityOptions two = one;
  two.time_base_factor = 2.0;
  const Followability a = PredictFollowability(map, one);
  const Followability b = PredictFollowability(map, two);
  EXPECT_GE(a.time_ratio, 1.0);
  EXPECT_NEAR(b.time_ratio, 2.0 * a.time_ratio, 1e-9);
  EXPECT_LE(b.success, a.success);
}

TEST(LtMapValue, FollowabilityOptionsNameTheFieldAndTheRule) {
  FollowabilityOptions o;
  o.time_base_factor = 0.5;
  Status s = o.Validate();
  ASSERT_FALSE(s.has_value());
  EXPECT_EQ(s.error().pointer, "/time_base_factor");
  EXPECT_EQ(s.error().message, "time_base_factor must be >= 1, got 0.5");
  o = {};
  o.reverse_unseen_weight = 1.5;
  s = o.Validate();
  ASSERT_FALSE(s.has_value());
  EXPECT_EQ(s.error().message,
            "reverse_unseen_weight must be in [0, 1], got 1.5");
  o = {};
  o.value.branch_target = 0;
  s = o.Validate();
  ASSERT_FALSE(s.has_value());
  EXPECT_EQ(s.error().pointer, "/value/branch_target");
}

TEST(LtMapValue, MergingPruneFitsTheBudgetAndLeavesAFittingMapAlone) {
  const LtMap full = SyntheticMap();
  LtMap same = full;
  Result<int> none = PruneByValueMerging(same, MapByteCost{}.Of(full));
  ASSERT_TRUE(none.has_value()) << none.error().message;
  EXPECT_EQ(*none, 0);
  EXPECT_EQ(same.Snapshot(), full.Snapshot());

  LtMap map = full;
  const int64_t budget = MapByteCost{}.Of(full) / 4;
  Result<int> cuts = PruneByValueMerging(map, budget);
  ASSERT_TRUE(cuts.has_value()) << cuts.error().message;
  EXPECT_GE(*cuts, 0);
  EXPECT_LE(*cuts, 2);
  EXPECT_LE(MapByteCost{}.Of(map), budget);
  EXPECT_TRUE(map.CheckInvariants());
}

// Viewframe 1 folded into viewframe 2: its node's landmarks go to the
// neighbour's end node (those it already holds once), the node goes, the
// neighbour stands for both places.
TEST(LtMapValue, MergingAViewframeGivesItsLandmarksToItsNeighbour) {
  LtMap map = RehomedMap();
  const int64_t bytes = MapByteCost{}.Of(map);
  const int64_t landmarks = map.Memory().landmark_count;
  const Eigen::Vector3d taught_goal = map.viewframe(2).position_in_route;
  ASSERT_TRUE(map.complete());

  ASSERT_TRUE(MergeViewframe(map, 1, 2));

  EXPECT_TRUE(map.CheckInvariants());
  ASSERT_EQ(map.viewframe_count(), 2);
  const Viewframe& goal = map.viewframe(1);
  EXPECT_EQ(goal.merged_count, 2);
  // The goal stands for both and keeps its place (the start would too).
  EXPECT_EQ(goal.position_in_route, taught_goal);
  std::set<int32_t> ids;
  for (const Landmark& l : map.node_landmarks(goal.end_node))
    ids.insert(IdOf(l));
  EXPECT_EQ(ids.size(), map.node_landmarks(goal.end_node).size());
  for (int32_t id : {200, 219, 220, 259, 300, 359})
    EXPECT_TRUE(ids.count(id)) << id;
  EXPECT_EQ(ids.size(), 120u);
  // The 20 landmarks both nodes held are kept once.
  EXPECT_EQ(map.Memory().landmark_count, landmarks - 20);
  EXPECT_LT(MapByteCost{}.Of(map), bytes);
}

TEST(LtMapValue, MergingRefusesTheEndsAndAViewframeThatIsNoNeighbour) {
  LtMap map = RehomedMap();
  const LtMapSnapshot before = map.Snapshot();
  EXPECT_EQ(MergeViewframe(map, 0, 1).error().pointer, "/viewframe");
  EXPECT_EQ(MergeViewframe(map, 2, 1).error().pointer, "/viewframe");
  EXPECT_EQ(MergeViewframe(map, 3, 2).error().pointer, "/viewframe");
  const Status far = MergeViewframe(map, 1, 3);
  ASSERT_FALSE(far.has_value());
  EXPECT_EQ(far.error().pointer, "/into");
  EXPECT_EQ(far.error().message,
            "into 3 must be a neighbour of viewframe 1 in [0, 2]");
  EXPECT_EQ(map.Snapshot(), before);
}

// The synthetic teach's bare structure plus a landmark budget of
// `floor_share` of its end nodes' homing floors.
int64_t BudgetForFloors(const LtMap& map, double floor_share) {
  std::vector<bool> owned(map.node_count(), false);
  for (int k = 0; k < map.viewframe_count(); ++k)
    owned[map.viewframe(k).end_node] = true;
  int64_t floors = 0;
  for (int n = 0; n < map.node_count(); ++n) {
    if (owned[n]) {
      floors +=
          std::min<int64_t>(static_cast<int64_t>(map.node_landmarks(n).size()),
                            ValueOptions{}.homing_floor);
    }
  }
  MemoryUsage bare = map.Memory();
  bare.landmark_count = 0;
  const MapByteCost cost;
  return cost.Of(bare) +
         cost.landmark_bytes *
             static_cast<int64_t>(floor_share * static_cast<double>(floors));
}

// Where the homing floors do not fit, viewframes go where their neighbours
// home across them; the merged map is still pruned exactly to the budget.
TEST(LtMapValue, MergingViewframesMakesTheHomingFloorsFit) {
  const LtMap full = SyntheticMap();
  const int64_t budget = BudgetForFloors(full, 0.6);
  LtMap map = full;

  Result<int> merged = MergeViewframesForBudget(map, budget);

  ASSERT_TRUE(merged.has_value()) << merged.error().message;
  EXPECT_GT(*merged, 0);
  EXPECT_EQ(map.viewframe_count(), full.viewframe_count() - *merged);
  EXPECT_TRUE(map.CheckInvariants());
  EXPECT_LE(MapByteCost{}.Of(map), MapByteCost{}.Of(full));
  // The first and the last viewframe stay where they were taught.
  EXPECT_EQ(map.viewframe(0).position_in_route,
            full.viewframe(0).position_in_route);
  ASSERT_TRUE(PruneByValue(map, budget));
  const int64_t bytes = MapByteCost{}.Of(map);
  EXPECT_LE(bytes, budget);
  EXPECT_LT(budget - bytes, MapByteCost{}.landmark_bytes);
  // Fewer viewframes, each keeping more of its homing floor.
  LtMap thinned = full;
  ASSERT_TRUE(PruneByValue(thinned, budget));
  int64_t fewest_merged = std::numeric_limits<int64_t>::max();
  int64_t fewest_thinned = std::numeric_limits<int64_t>::max();
  for (int k = 0; k < map.viewframe_count(); ++k)
    fewest_merged = std::min(fewest_merged, EndNodeLandmarks(map, k));
  for (int k = 0; k < thinned.viewframe_count(); ++k)
    fewest_thinned = std::min(fewest_thinned, EndNodeLandmarks(thinned, k));
  EXPECT_GT(fewest_merged, fewest_thinned);
}

// Room for every homing floor with the route's ends at homing_floor, not
// for the ends whole: every floor shrinks in proportion, so the start's end
// node keeps more than homing_floor (its goal in reverse needs its homing
// set; shrinking the ends first lost a park's reverse goal at 40 %).
TEST(LtMapValue, TheWholeEndsShrinkInProportionWithTheOtherFloors) {
  const LtMap full = SyntheticMap();
  const int64_t homing_floor = ValueOptions{}.homing_floor;
  ASSERT_GT(EndNodeLandmarks(full, 0), homing_floor + 20);
  ValueOptions options;
  options.branch_floor = 0;
  LtMap map = full;

  ASSERT_TRUE(PruneByValue(map, BudgetForFloors(full, 1.0), {}, options));

  EXPECT_GT(EndNodeLandmarks(map, 0), homing_floor + 10);
  EXPECT_LT(EndNodeLandmarks(map, 0), EndNodeLandmarks(full, 0));
}

// The hard homing floors as pruning counts them: homing_floor of each end
// node, the route's ends whole; `interior` gets the part of the viewframes
// between the ends.
int64_t HomingFloorsWithWholeEnds(const LtMap& map,
                                  int64_t* interior = nullptr) {
  std::vector<bool> owned(map.node_count(), false);
  for (int k = 0; k < map.viewframe_count(); ++k)
    owned[map.viewframe(k).end_node] = true;
  const int32_t first = map.viewframe(0).end_node;
  const int32_t last = map.viewframe(map.viewframe_count() - 1).end_node;
  int64_t floors = 0;
  int64_t between = 0;
  for (int n = 0; n < map.node_count(); ++n) {
    const auto size = static_cast<int64_t>(map.node_landmarks(n).size());
    if (n == first || n == last) {
      floors += size;
    } else if (owned[n]) {
      between += std::min<int64_t>(size, ValueOptions{}.homing_floor);
    }
  }
  if (interior != nullptr) *interior = between;
  return floors + between;
}

// Where the homing floors hold more than the budget, a floor_share below 1
// lets every viewframe's floor give way, down to that share of itself, so
// that part of the budget goes by value; the route's ends stay whole then.
// With a share of 1 the floors take the whole budget and the ends shrink
// with them.
TEST(LtMapValue, FloorShareLetsTheViewframesFloorsGiveWayToValue) {
  const LtMap full = SyntheticMap();
  ValueOptions options;
  options.branch_floor = 0;
  options.floor_share = 1.0;
  // Room for the floors with the viewframes' at 7/8 of themselves: more
  // than they hold at a share of 3/4, less than all of them.
  int64_t interior = 0;
  const int64_t floors = HomingFloorsWithWholeEnds(full, &interior);
  MemoryUsage bare = full.Memory();
  bare.landmark_count = 0;
  const int64_t budget = MapByteCost{}.Of(bare) +
                         MapByteCost{}.landmark_bytes * (floors - interior / 8);
  ValueOptions shared = options;
  shared.floor_share = 0.75;
  LtMap by_share = full;
  LtMap by_default = full;

  ASSERT_TRUE(PruneByValue(by_share, budget, {}, shared));
  ASSERT_TRUE(PruneByValue(by_default, budget, {}, options));

  const int last = full.viewframe_count() - 1;
  EXPECT_EQ(EndNodeLandmarks(by_share, 0), EndNodeLandmarks(full, 0));
  EXPECT_EQ(EndNodeLandmarks(by_share, last), EndNodeLandmarks(full, last));
  EXPECT_LT(EndNodeLandmarks(by_default, 0), EndNodeLandmarks(full, 0));
  for (int k = 1; k < last; ++k) {
    const int64_t floor = std::min<int64_t>(EndNodeLandmarks(full, k),
                                            ValueOptions{}.homing_floor);
    EXPECT_GE(EndNodeLandmarks(by_share, k), (3 * floor + 3) / 4)
        << "viewframe " << k;
  }
  EXPECT_LE(MapByteCost{}.Of(by_share), budget);
  EXPECT_LT(budget - MapByteCost{}.Of(by_share), MapByteCost{}.landmark_bytes);
}

// The share changes nothing where the floors fit within it, nor where
// even the viewframes' floors at that share of themselves do not fit the
// budget (every floor then shrinks in proportion, as with a share of 1).
TEST(LtMapValue, FloorShareChangesNothingWhereTheFloorsFitOrCannotGiveWay) {
  const LtMap full = SyntheticMap();
  ValueOptions options;
  options.branch_floor = 0;
  options.floor_share = 1.0;
  ValueOptions shared = options;
  shared.floor_share = 0.75;
  MemoryUsage bare = full.Memory();
  bare.landmark_count = 0;
  const MapByteCost cost;
  const int64_t roomy =
      cost.Of(bare) +
      cost.landmark_bytes * (HomingFloorsWithWholeEnds(full) * 4 / 3 + 10);
  ASSERT_LT(roomy, cost.Of(full));
  for (const int64_t budget : {roomy, BudgetForFloors(full, 0.5)}) {
    LtMap by_share = full;
    LtMap by_default = full;
    ASSERT_TRUE(PruneByValue(by_share, budget, {}, shared));
    ASSERT_TRUE(PruneByValue(by_default, budget, {}, options));
    EXPECT_EQ(by_share.Snapshot(), by_default.Snapshot())
        << "budget " << budget;
  }
}

TEST(LtMapValue, FloorShareOutsideZeroToOneIsRejected) {
  ValueOptions options;
  options.floor_share = 1.5;
  EXPECT_FALSE(options.Validate());
  options.floor_share = -0.1;
  EXPECT_FALSE(options.Validate());
  options.floor_share = 0.0;
  EXPECT_TRUE(options.Validate());
}

// Merging is driven by the homing floors alone: where they fit (the
// route's ends counted at homing_floor), neither keeping the ends whole nor
// a branch floor above the homing floor merges a viewframe (counting them
// merged deeper and lost goals on the tuning worlds).
TEST(LtMapValue, NeitherTheWholeEndsNorTheBranchFloorDriveMerging) {
  const LtMap full = SyntheticMap();
  const int64_t budget = BudgetForFloors(full, 1.0);
  FollowabilityOptions plain;
  plain.value.keep_endpoints = false;
  plain.value.branch_floor = 0;
  FollowabilityOptions ends = plain;
  ends.value.keep_endpoints = true;
  FollowabilityOptions branch = plain;
  branch.value.branch_floor = plain.value.homing_floor + 20;
  for (const FollowabilityOptions& options : {plain, ends, branch}) {
    LtMap map = full;
    const Result<int> merged =
        MergeViewframesForBudget(map, budget, {}, options);
    ASSERT_TRUE(merged.has_value()) << merged.error().message;
    EXPECT_EQ(*merged, 0) << "keep_endpoints " << options.value.keep_endpoints
                          << ", branch_floor " << options.value.branch_floor;
  }
  // Just below, they do not fit and viewframes go.
  LtMap map = full;
  const Result<int> merged = MergeViewframesForBudget(
      map, budget - MapByteCost{}.landmark_bytes * 60, {}, plain);
  ASSERT_TRUE(merged.has_value());
  EXPECT_GT(*merged, 0);
}

// A viewframe at a bend holds the path's shape: merging folds only those
// within merge_max_offset_m of the chord between their neighbours.
TEST(LtMapValue, MergingKeepsTheViewframesAtBends) {
  const LtMap full = SyntheticMap();
  double straightest = std::numeric_limits<double>::infinity();
  for (int k = 1; k + 1 < full.viewframe_count(); ++k) {
    const Eigen::Vector3d a = full.viewframe(k - 1).position_in_route;
    const Eigen::Vector3d b = full.viewframe(k + 1).position_in_route;
    const Eigen::Vector3d p = full.viewframe(k).position_in_route;
    straightest =
        std::min(straightest, (b - a).cross(p - a).norm() / (b - a).norm());
  }
  ASSERT_GT(straightest, 0.0);
  const int64_t budget = BudgetForFloors(full, 0.6);
  FollowabilityOptions options;
  for (const double limit : {-1.0, straightest / 2}) {
    options.value.merge_max_offset_m = limit;
    LtMap map = full;
    const Result<int> merged =
        MergeViewframesForBudget(map, budget, {}, options);
    ASSERT_TRUE(merged.has_value());
    EXPECT_EQ(*merged > 0, limit < 0.0) << *merged << " at limit " << limit;
  }
}

TEST(LtMapValue, NoViewframeIsMergedWhereTheFloorsFitOrHomingWouldNot) {
  const LtMap full = SyntheticMap();
  LtMap fits = full;
  Result<int> none = MergeViewframesForBudget(fits, MapByteCost{}.Of(full));
  ASSERT_TRUE(none.has_value());
  EXPECT_EQ(*none, 0);
  EXPECT_EQ(fits.Snapshot(), full.Snapshot());
  // A scale no leg reaches: the prediction says no homing survives.
  FollowabilityOptions hopeless;
  hopeless.effective_landmarks_scale = 1e6;
  LtMap map = full;
  Result<int> merged =
      MergeViewframesForBudget(map, BudgetForFloors(full, 0.6), {}, hopeless);
  ASSERT_TRUE(merged.has_value());
  EXPECT_EQ(*merged, 0);
  EXPECT_EQ(map.Snapshot(), full.Snapshot());
  const Result<int> bad =
      MergeViewframesForBudget(map, MapByteCost{}.Of(full), {}, {}, 1.5);
  ASSERT_FALSE(bad.has_value());
  EXPECT_EQ(bad.error().message, "min_success must be in [0, 1], got 1.5");
}

Viewframe At(int32_t end_node, double x, int32_t merged_count = 1) {
  Viewframe v;
  v.end_node = end_node;
  v.merged_count = merged_count;
  v.has_position = true;
  v.position_in_route = Eigen::Vector3d(x, 0.0, 0.0);
  return v;
}

// One collapse for level pruning (LtMap::MergeAdjacentViewframes) and value
// pruning's merging on a snapshot: the start keeps its place, the goal
// keeps its place once the route is complete, the rest fold to their
// centroid, and a start and goal on one node stay two viewframes.
TEST(LtMapValue, ViewframesSharingAnEndNodeCollapseKeepingStartAndGoal) {
  std::vector<Viewframe> route = {At(1, 0.0),    At(1, 1.0), At(2, 2.0),
                                  At(2, 4.0, 3), At(3, 5.0), At(3, 6.0)};
  internal::MergeViewframesSharingEndNode(route, /*complete=*/true);
  ASSERT_EQ(route.size(), 3u);
  EXPECT_EQ(route[0].end_node, 1);
  EXPECT_EQ(route[0].position_in_route.x(), 0.0);  // the start stays
  EXPECT_EQ(route[0].merged_count, 2);
  EXPECT_EQ(route[1].end_node, 2);
  EXPECT_DOUBLE_EQ(route[1].position_in_route.x(), 3.5);  // (2 + 3 * 4) / 4
  EXPECT_EQ(route[1].merged_count, 4);
  EXPECT_EQ(route[2].position_in_route.x(), 6.0);  // the goal stays
  EXPECT_EQ(route[2].merged_count, 2);

  // Still being taught: the last viewframe is no goal yet and folds.
  std::vector<Viewframe> teaching = {At(1, 0.0), At(2, 2.0), At(2, 4.0)};
  internal::MergeViewframesSharingEndNode(teaching, /*complete=*/false);
  ASSERT_EQ(teaching.size(), 2u);
  EXPECT_DOUBLE_EQ(teaching[1].position_in_route.x(), 3.0);

  // A route cut to one node: start and goal stay two viewframes.
  std::vector<Viewframe> root = {At(0, 0.0), At(0, 1.0), At(0, 2.0)};
  internal::MergeViewframesSharingEndNode(root, /*complete=*/true);
  ASSERT_EQ(root.size(), 2u);
  EXPECT_EQ(root[0].position_in_route.x(), 0.0);
  EXPECT_EQ(root[0].merged_count, 2);
  EXPECT_EQ(root[1].position_in_route.x(), 2.0);
  EXPECT_EQ(root[1].merged_count, 1);
}

}  // namespace
}  // namespace ltnav::engine

namespace ltnav::engine {
namespace {

// The synthetic route taught viewframe by viewframe, pruned by value while
// it is taught whenever it exceeds `budget`.
struct OnlineTeach {
  LtMap map;
  int64_t worst_bytes = 0;  // the most the map held after any viewframe
};

OnlineTeach TeachWithOnlineBudget(int64_t budget,
                                  const OnlineValueOptions& options) {
  SyntheticRouteOptions route_options;
  route_options.length_m = 30.0;
  route_options.landmark_count = 1500;
  const SyntheticRoute route = MakeSyntheticRoute(route_options);
  OnlineTeach out{LtMap::Create(LtMap::Options{}).value(), 0};
  for (const SyntheticViewframe& v : route.viewframes) {
    EXPECT_TRUE(out.map.AddViewframe(v.tracked, v.position_in_route));
    const Status s = PruneByValueWhileTeaching(out.map, budget, options);
    EXPECT_TRUE(s.has_value()) << s.error().message;
    out.worst_bytes = std::max(out.worst_bytes, out.map.Memory().total_bytes());
  }
  out.map.FinishTeach();
  return out;
}

// A budget whose target ((1 - headroom) of it) holds the full map's nodes
// and viewframes, its far levels (depth <= far_depth) and first branch, the
// other viewframes' homing floors and a third of the other landmarks.
int64_t RoomForTheFarLevels(const LtMap& full,
                            const OnlineValueOptions& options) {
  std::vector<int32_t> first;
  full.BranchNodes(0, &first);
  std::vector<bool> owned(full.node_count(), false);
  for (int k = 0; k < full.viewframe_count(); ++k)
    owned[full.viewframe(k).end_node] = true;
  int64_t kept = 0;
  int64_t other = 0;
  for (int n = 0; n < full.node_count(); ++n) {
    const auto size = static_cast<int64_t>(full.node_landmarks(n).size());
    const bool first_branch =
        std::find(first.begin(), first.end(), n) != first.end();
    if (full.node_depth(n) <= options.far_depth || first_branch) {
      kept += size;
    } else if (owned[n]) {
      const int64_t floor = std::min<int64_t>(size, options.value.homing_floor);
      kept += floor;
      other += size - floor;
    } else {
      other += size;
    }
  }
  MemoryUsage bare = full.Memory();
  bare.landmark_count = 0;
  const MapByteCost cost;
  const int64_t target =
      cost.Of(bare) + cost.landmark_bytes * (kept + other / 3);
  return static_cast<int64_t>(static_cast<double>(target) /
                              (1.0 - options.headroom)) +
         1;
}

// The deepest far_depth (2, 1 or 0) whose RoomForTheFarLevels leaves a
// tenth of the map to prune.
OnlineValueOptions FarLevelsThatFit(const LtMap& full) {
  OnlineValueOptions options;
  // No homing floors: they would hold most of this short route.
  options.value.homing_floor = 0;
  for (options.far_depth = 2; options.far_depth > 0; --options.far_depth) {
    if (RoomForTheFarLevels(full, options) < MapByteCost{}.Of(full) * 9 / 10)
      break;
  }
  EXPECT_LT(RoomForTheFarLevels(full, options), MapByteCost{}.Of(full) * 9 / 10)
      << "the root and the floors hold most of the map";
  int64_t far = 0;
  for (int n = 0; n < full.node_count(); ++n)
    if (full.node_depth(n) <= options.far_depth)
      far += full.node_landmarks(n).size();
  EXPECT_GT(far, 0) << "no far landmark to keep at depth <= "
                    << options.far_depth;
  return options;
}

TEST(LtMapValue, OnlinePruningKeepsTheBudgetAndWhatTeachStopNeeds) {
  const LtMap full = SyntheticMap();
  const OnlineValueOptions options = FarLevelsThatFit(full);
  const int64_t budget = RoomForTheFarLevels(full, options);
  const OnlineTeach taught = TeachWithOnlineBudget(budget, options);
  const LtMap& map = taught.map;
  EXPECT_TRUE(map.CheckInvariants());
  EXPECT_LE(taught.worst_bytes, budget);
  EXPECT_EQ(map.viewframe_count(), full.viewframe_count());
  EXPECT_LT(map.Memory().landmark_count, full.Memory().landmark_count);
  // The far levels and the first viewframe's branch are untouched.
  std::vector<int32_t> first;
  map.BranchNodes(0, &first);
  for (int n = 0; n < map.node_count(); ++n) {
    const bool first_branch =
        std::find(first.begin(), first.end(), n) != first.end();
    if (map.node_depth(n) > options.far_depth && !first_branch) continue;
    EXPECT_EQ(map.node_landmarks(n).size(), full.node_landmarks(n).size())
        << "node " << n;
  }
  // Headroom: the map is pruned below the budget, so not at every viewframe.
  EXPECT_LT(map.Memory().total_bytes(), budget);
}

TEST(LtMapValue, OnlinePruningWithoutFarLevelsThinsThemToo) {
  const LtMap full = SyntheticMap();
  const OnlineValueOptions keep_far = FarLevelsThatFit(full);
  const int64_t budget = RoomForTheFarLevels(full, keep_far);
  OnlineValueOptions no_far = keep_far;
  no_far.far_depth = -1;
  const auto depth_landmarks = [](const LtMap& m, int depth) {
    int64_t c = 0;
    for (int n = 0; n < m.node_count(); ++n)
      if (m.node_depth(n) <= depth) c += m.node_landmarks(n).size();
    return c;
  };
  const OnlineTeach kept = TeachWithOnlineBudget(budget, keep_far);
  const OnlineTeach thinned = TeachWithOnlineBudget(budget, no_far);
  EXPECT_LE(kept.worst_bytes, budget);
  EXPECT_LE(thinned.worst_bytes, budget);
  EXPECT_GT(depth_landmarks(kept.map, keep_far.far_depth),
            depth_landmarks(thinned.map, keep_far.far_depth));
}

TEST(LtMapValue, OnlinePruningRefusesWhatCannotFitAndBadOptions) {
  LtMap map = SyntheticMap();
  const LtMapSnapshot before = map.Snapshot();
  EXPECT_FALSE(PruneByValueWhileTeaching(map, 10).has_value());
  OnlineValueOptions bad;
  bad.headroom = 1.0;
  const Status s = PruneByValueWhileTeaching(map, 1 << 20, bad);
  ASSERT_FALSE(s.has_value());
  EXPECT_EQ(s.error().pointer, "/headroom");
  EXPECT_EQ(map.Snapshot(), before);
}

}  // namespace
}  // namespace ltnav::engine
