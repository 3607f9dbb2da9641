#include <gtest/gtest.h>

#include <vector>

#include "engine/common/angles.h"
#include "engine/ltmap/lt_map.h"
#include "engine/ltmap/synthetic_route.h"
#include "tests/support/lt_map_builders.h"

namespace ltnav::engine {
namespace {

using test::ExpectValid;
using test::IdRange;
using test::LandmarkFor;
using test::Union;
using test::ViewframeIds;

// Node data with ids [first, first + count), plus extra landmarks.
LtMapSnapshot::NodeData NodeWith(int32_t parent, int32_t first, int32_t count,
                                 std::vector<Landmark> extra = {}) {
  LtMapSnapshot::NodeData n;
  n.parent = parent;
  for (int32_t id = first; id < first + count; ++id) {
    n.landmarks.push_back(LandmarkFor(id));
  }
  n.landmarks.insert(n.landmarks.end(), extra.begin(), extra.end());
  return n;
}

LtMap FromNodes(std::vector<LtMapSnapshot::NodeData> nodes,
                std::vector<int32_t> ends) {
  LtMapSnapshot s;
  s.complete = true;
  s.nodes = std::move(nodes);
  for (int32_t e : ends) {
    Viewframe v;
    v.end_node = e;
    s.viewframes.push_back(v);
  }
  Result<LtMap> map = LtMap::FromSnapshot(s);
  EXPECT_TRUE(map.has_value()) << map.error().message;
  return std::move(map).value();
}

TEST(LtMapGaps, FarLandmarkSeenAgainMovesToTheCommonAncestor) {
  // V0 and V2 both stored far landmarks 1..10 (lost in between); V1 did not.
  LtMap map = FromNodes(
      {NodeWith(-1, 0, 0), NodeWith(0, 1, 60), NodeWith(0, 101, 60),
       NodeWith(0, 201, 50,
                {LandmarkFor(1), LandmarkFor(2), LandmarkFor(3), LandmarkFor(4),
                 LandmarkFor(5), LandmarkFor(6), LandmarkFor(7), LandmarkFor(8),
                 LandmarkFor(9), LandmarkFor(10)})},
      {1, 2, 3});

  const Result<int> deleted = map.FillGaps({});

  ASSERT_TRUE(deleted.has_value());
  EXPECT_EQ(*deleted, 10);
  ExpectValid(map);
  EXPECT_EQ(map.node_landmarks(0).size(), 10u);
  EXPECT_EQ(ViewframeIds(map, 0), IdRange(1, 60));
  EXPECT_EQ(ViewframeIds(map, 1), Union({IdRange(1, 10), IdRange(101, 60)}));
  EXPECT_EQ(ViewframeIds(map, 2), Union({IdRange(1, 10), IdRange(201, 50)}));
  EXPECT_EQ(map.Memory().landmark_count, 170);
}

TEST(LtMapGaps, DuplicateOnOneBranchIsMergedIntoTheUpperCopy) {
  LtMap map =
      FromNodes({NodeWith(-1, 0, 0), NodeWith(0, 1, 60),
                 NodeWith(1, 101, 60, {LandmarkFor(5)}), NodeWith(1, 201, 60)},
                {2, 3});

  ASSERT_EQ(*map.FillGaps({}), 1);

  ExpectValid(map);
  EXPECT_EQ(map.node_landmarks(1).size(), 60u);
  EXPECT_EQ(map.node_landmarks(2).size(), 60u);
}

TEST(LtMapGaps, DifferentDescriptorOrBearingIsNotTheSameLandmark) {
  Landmark other_descriptor = LandmarkFor(5);
  other_descriptor.descriptor = test::DescriptorFor(9999);
  Landmark other_bearing = LandmarkFor(6);
  other_bearing.azimuth_rad += 0.2f;
  LtMap map =
      FromNodes({NodeWith(-1, 0, 0), NodeWith(0, 1, 60),
                 NodeWith(0, 101, 60, {other_descriptor, other_bearing})},
                {1, 2});
  const LtMapSnapshot before = map.Snapshot();

  ASSERT_EQ(*map.FillGaps({}), 0);

  EXPECT_TRUE(map.Snapshot() == before);
}

TEST(LtMapGaps, MatchesAcrossTheAzimuthSeam) {
  Landmark west = LandmarkFor(1);
  west.azimuth_rad = static_cast<float>(kPi - 0.001);
  Landmark east = west;
  east.azimuth_rad = static_cast<float>(-kPi + 0.001);
  LtMapSnapshot::NodeData a = NodeWith(0, 101, 60, {west});
  LtMapSnapshot::NodeData b = NodeWith(0, 201, 60, {east});
  LtMap map = FromNodes({NodeWith(-1, 0, 0), a, b}, {1, 2});

  ASSERT_EQ(*map.FillGaps({}), 1);

  ExpectValid(map);
  EXPECT_EQ(map.node_landmarks(0).size(), 1u);
}

TEST(LtMapGaps, MergeLandmarksRejectsBadRefs) {
  LtMap map = FromNodes(
      {NodeWith(-1, 0, 0), NodeWith(0, 1, 60), NodeWith(0, 101, 60)}, {1, 2});

  EXPECT_EQ(map.MergeLandmarks({1, 0}, {2, 60}).error().code,
            ErrorCode::kInvalidArgument);
  EXPECT_EQ(map.MergeLandmarks({1, 3}, {1, 3}).error().code,
            ErrorCode::kInvalidArgument);
  ASSERT_TRUE(map.MergeLandmarks({1, 0}, {2, 0}));
  ExpectValid(map);
  EXPECT_EQ(map.node_landmarks(0).size(), 1u);
  EXPECT_EQ(map.Memory().landmark_count, 119);
}

TEST(LtMapGaps, FillGapsOptionsAreValidated) {
  LtMap map = FromNodes({NodeWith(-1, 0, 0), NodeWith(0, 1, 60)}, {1});
  LtMap::GapFillOptions levels;
  levels.top_levels = -1;
  LtMap::GapFillOptions bits;
  bits.max_hamming_bits = 600;

  EXPECT_EQ(map.FillGaps(levels).error().pointer, "/top_levels");
  EXPECT_EQ(map.FillGaps(bits).error().pointer, "/max_hamming_bits");
}

TEST(LtMapGaps, OnARouteWithLostTracksFillingGapsMergesRepeatsKeepingRecall) {
  SyntheticRouteOptions o;
  o.dropout = 0.002;  // landmarks lose their track now and then
  const SyntheticRoute route = MakeSyntheticRoute(o);
  LtMap map = *TeachSyntheticRoute(route, {});
  const RouteFidelity before = *MeasureFidelity(map, route);
  const int64_t stored = map.Memory().landmark_count;
  const int64_t repeats = test::BranchRepeats(map);

  const Result<int> deleted = map.FillGaps({});

  ASSERT_TRUE(deleted.has_value());
  ExpectValid(map, /*allow_repeats=*/true);
  EXPECT_GT(*deleted, 0);
  EXPECT_EQ(map.Memory().landmark_count, stored - *deleted);
  EXPECT_GT(repeats, 0);
  // Only far repeats (bearings within max_angle_rad) are merged; on this
  // route that is about 40 % of them.
  EXPECT_LT(test::BranchRepeats(map), repeats * 3 / 4);
  const RouteFidelity after = *MeasureFidelity(map, route);
  EXPECT_GE(after.recall_median, before.recall_median);
}

TEST(LtMapGaps, WithLostTracksPruningStillEndsAtTheMinimumSize) {
  SyntheticRouteOptions o;
  o.dropout = 0.002;
  o.length_m = 30.0;
  const SyntheticRoute route = MakeSyntheticRoute(o);
  LtMap complete = *TeachSyntheticRoute(route, {});
  const int64_t minimum = complete.MinimumBytes();
  LtMap::Options budget;
  budget.budget_bytes = complete.Memory().total_bytes() / 4;
  LtMap online = *LtMap::Create(budget);

  ASSERT_TRUE(complete.PruneLevels(complete.height() - 1));
  for (const SyntheticViewframe& v : route.viewframes) {
    ASSERT_TRUE(online.AddViewframe(v.tracked, v.position_in_route));
    EXPECT_LE(online.Memory().total_bytes(), budget.budget_bytes);
  }

  EXPECT_EQ(complete.Memory().total_bytes(), minimum);
  ExpectValid(complete, /*allow_repeats=*/true);
  ExpectValid(online, /*allow_repeats=*/true);
}

TEST(LtMapGaps, EndpointShiftStoresALandmarkRepeatedInOneNodeOnce) {
  // A lost track plus chain compression can leave one landmark twice in a
  // node; shifting that node up must not keep both.
  LtMap map =
      FromNodes({NodeWith(-1, 0, 0), NodeWith(0, 1, 60),
                 NodeWith(1, 101, 60, {LandmarkFor(500), LandmarkFor(500)}),
                 NodeWith(1, 201, 60)},
                {2, 3});
  const int64_t minimum = map.MinimumBytes();

  ASSERT_TRUE(map.PruneLevels(map.height() - 1));

  ExpectValid(map);
  EXPECT_EQ(map.Memory().total_bytes(), minimum);
  EXPECT_EQ(map.Memory().landmark_count, 60 + 61 + 60);
}

}  // namespace
}  // namespace ltnav::engine
