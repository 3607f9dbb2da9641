#include "engine/ltmap/lt_map.h"

#include <gtest/gtest.h>

#include <vector>

#include "tests/support/lt_map_builders.h"

namespace ltnav::engine {
namespace {

using test::Concat;
using test::ExpectValid;
using test::IdRange;
using test::Tracked;
using test::Union;
using test::ViewframeIds;

LtMap NewMap(LtMap::Options options = {}) {
  Result<LtMap> map = LtMap::Create(options);
  EXPECT_TRUE(map.has_value());
  return std::move(map).value();
}

TEST(LtMap, FirstViewframeFormsOneNodeUnderTheRoot) {
  LtMap map = NewMap();

  ASSERT_TRUE(map.AddViewframe(Tracked(1, 100), Eigen::Vector3d(1, 2, 0)));

  ExpectValid(map);
  EXPECT_EQ(map.viewframe_count(), 1);
  EXPECT_EQ(map.node_count(), 2);
  EXPECT_EQ(map.height(), 2);
  EXPECT_TRUE(map.node_landmarks(0).empty());
  EXPECT_EQ(ViewframeIds(map, 0), IdRange(1, 100));
  EXPECT_TRUE(map.viewframe(0).has_position);
  EXPECT_EQ(map.viewframe(0).position_in_route, Eigen::Vector3d(1, 2, 0));
}

TEST(LtMap, StillTrackedLandmarksKeepTheirNodes) {
  LtMap map = NewMap();
  ASSERT_TRUE(map.AddViewframe(Tracked(1, 100)));

  // 90 % still tracked (alive), 20 new.
  ASSERT_TRUE(map.AddViewframe(Concat({Tracked(1, 90), Tracked(101, 20)})));

  ExpectValid(map);
  EXPECT_EQ(map.node_count(), 3);
  EXPECT_EQ(map.node_parent(2), 1);
  EXPECT_EQ(map.Memory().landmark_count, 120);
  EXPECT_EQ(ViewframeIds(map, 1), Union({IdRange(1, 100), IdRange(101, 20)}));
}

TEST(LtMap, BranchIsCutBelowTheDeepestAliveNode) {
  LtMap map = NewMap();
  ASSERT_TRUE(map.AddViewframe(Tracked(1, 100)));
  ASSERT_TRUE(map.AddViewframe(Concat({Tracked(1, 100), Tracked(101, 100)})));

  // Node 2 (ids 101..200) is no longer tracked at all: cut below node 1.
  ASSERT_TRUE(map.AddViewframe(Concat({Tracked(1, 100), Tracked(201, 60)})));

  ExpectValid(map);
  EXPECT_EQ(map.node_parent(3), 1);
  EXPECT_EQ(ViewframeIds(map, 1), IdRange(1, 200));
  EXPECT_EQ(ViewframeIds(map, 2), Union({IdRange(1, 100), IdRange(201, 60)}));
}

TEST(LtMap, TrackedLandmarksOfACutNodeAreStoredAgainInTheNewNode) {
  LtMap map = NewMap();
  ASSERT_TRUE(map.AddViewframe(Tracked(1, 100)));
  ASSERT_TRUE(map.AddViewframe(Concat({Tracked(1, 100), Tracked(101, 100)})));

  // Only 10 % of node 2 still tracked: dead, its 10 survivors move on.
  ASSERT_TRUE(map.AddViewframe(
      Concat({Tracked(1, 100), Tracked(101, 10), Tracked(201, 60)})));

  ExpectValid(map);
  EXPECT_EQ(map.node_parent(3), 1);
  EXPECT_EQ(ViewframeIds(map, 2),
            Union({IdRange(1, 100), IdRange(101, 10), IdRange(201, 60)}));
  EXPECT_EQ(ViewframeIds(map, 1), IdRange(1, 200));  // unchanged
}

TEST(LtMap, WithoutRehomingTrackedLandmarksOfACutNodeMissTheViewframe) {
  LtMap::Options options;
  options.rehome_tracked = false;
  LtMap map = NewMap(options);
  ASSERT_TRUE(map.AddViewframe(Tracked(1, 100)));
  ASSERT_TRUE(map.AddViewframe(Concat({Tracked(1, 100), Tracked(101, 100)})));

  ASSERT_TRUE(map.AddViewframe(
      Concat({Tracked(1, 100), Tracked(101, 10), Tracked(201, 60)})));

  ExpectValid(map);
  EXPECT_EQ(ViewframeIds(map, 2), Union({IdRange(1, 100), IdRange(201, 60)}));
}

TEST(LtMap, ANodeWithADeadParentIsNotAlive) {
  LtMap map = NewMap();
  ASSERT_TRUE(map.AddViewframe(Tracked(1, 100)));
  ASSERT_TRUE(map.AddViewframe(Concat({Tracked(1, 80), Tracked(101, 100)})));
  const std::vector<TrackedLandmark> third =
      Concat({Tracked(1, 10), Tracked(101, 100), Tracked(201, 10)});

  ASSERT_TRUE(map.AddViewframe(third));

  // Node 1 is 10 % tracked, so node 2 (100 %) cannot carry on below it.
  ExpectValid(map);
  EXPECT_EQ(map.node_parent(3), 0);
  EXPECT_EQ(ViewframeIds(map, 2),
            Union({IdRange(1, 10), IdRange(101, 100), IdRange(201, 10)}));
}

TEST(LtMap, DeepestAliveAnyNodeRuleKeepsTheBranchThroughADeadParent) {
  LtMap::Options options;
  options.alive_needs_alive_parent = false;
  LtMap map = NewMap(options);
  ASSERT_TRUE(map.AddViewframe(Tracked(1, 100)));
  ASSERT_TRUE(map.AddViewframe(Concat({Tracked(1, 80), Tracked(101, 100)})));

  ASSERT_TRUE(map.AddViewframe(
      Concat({Tracked(1, 10), Tracked(101, 100), Tracked(201, 10)})));

  ExpectValid(map);
  EXPECT_EQ(map.node_parent(3), 2);
  EXPECT_EQ(ViewframeIds(map, 2), Union({IdRange(1, 210)}));
}

TEST(LtMap, ViewframeWithNothingNewMergesIntoThePreviousOne) {
  LtMap map = NewMap();
  ASSERT_TRUE(map.AddViewframe(Tracked(1, 100), Eigen::Vector3d(0, 0, 0)));

  ASSERT_TRUE(map.AddViewframe(Tracked(1, 100), Eigen::Vector3d(2, 0, 0)));

  ExpectValid(map);
  EXPECT_EQ(map.viewframe_count(), 1);
  EXPECT_EQ(map.viewframe(0).merged_count, 2);
  EXPECT_EQ(map.viewframe(0).position_in_route, Eigen::Vector3d(1, 0, 0));
}

TEST(LtMap, RejectsBadTrackedLandmarksAndLeavesTheMapUnchanged) {
  LtMap map = NewMap();
  ASSERT_TRUE(map.AddViewframe(Tracked(1, 10)));
  const LtMapSnapshot before = map.Snapshot();
  std::vector<TrackedLandmark> zero_id = Tracked(20, 3);
  zero_id[1].track_id = 0;
  std::vector<TrackedLandmark> repeated = Tracked(20, 3);
  repeated[2].track_id = repeated[0].track_id;
  std::vector<TrackedLandmark> not_unit = Tracked(20, 3);
  not_unit[0].bearing_in_route *= 2.0;

  const Status a = map.AddViewframe(zero_id);
  const Status b = map.AddViewframe(repeated);
  const Status c = map.AddViewframe(not_unit);

  EXPECT_EQ(a.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(a.error().pointer, "/tracked/1/track_id");
  EXPECT_EQ(b.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(b.error().message.find("appears twice"), std::string::npos);
  EXPECT_EQ(c.error().pointer, "/tracked/0/bearing_in_route");
  EXPECT_TRUE(map.Snapshot() == before);
}

TEST(LtMap, CompleteMapTakesNoMoreViewframes) {
  LtMap map = NewMap();
  ASSERT_TRUE(map.AddViewframe(Tracked(1, 10)));
  map.FinishTeach();

  const Status added = map.AddViewframe(Tracked(1, 10));

  EXPECT_EQ(added.error().code, ErrorCode::kFailedPrecondition);
  EXPECT_TRUE(map.complete());
  ExpectValid(map);
}

TEST(LtMap, OptionsNameTheOffendingField) {
  LtMap::Options fraction;
  fraction.alive_fraction = 1.5;
  LtMap::Options minimum;
  minimum.min_homing_landmarks = -1;
  LtMap::Options budget;
  budget.budget_bytes = -5;

  EXPECT_EQ(LtMap::Create(fraction).error().pointer, "/alive_fraction");
  EXPECT_EQ(LtMap::Create(minimum).error().pointer, "/min_homing_landmarks");
  EXPECT_EQ(LtMap::Create(budget).error().pointer, "/budget_bytes");
}

TEST(LtMap, ReadAccessPointsIntoTheNodesWithoutCopying) {
  LtMap map = NewMap();
  ASSERT_TRUE(map.AddViewframe(Tracked(1, 100)));
  ASSERT_TRUE(map.AddViewframe(Concat({Tracked(1, 100), Tracked(101, 30)})));
  std::vector<std::span<const Landmark>> spans;

  map.ViewframeLandmarks(1, &spans);
  ASSERT_EQ(spans.size(), 3u);  // root, node 1, node 2
  EXPECT_EQ(spans[1].data(), map.node_landmarks(1).data());
  EXPECT_EQ(spans[2].data(), map.node_landmarks(2).data());
  map.UpperLevelLandmarks(1, /*levels=*/2, &spans);

  ASSERT_EQ(spans.size(), 2u);
  EXPECT_EQ(spans[1].size(), 100u);
}

TEST(LtMap, AccountingCountsPayloadAndOverhead) {
  LtMap map = NewMap();
  ASSERT_TRUE(map.AddViewframe(Tracked(1, 300)));
  ASSERT_TRUE(map.AddViewframe(Concat({Tracked(1, 280), Tracked(301, 100)})));

  const MemoryUsage usage = map.Memory();

  EXPECT_EQ(usage.landmark_count, 400);
  EXPECT_EQ(usage.landmark_bytes, 400 * 72);
  EXPECT_EQ(usage.node_bytes, 3 * LtMap::NodeBytes(0));
  EXPECT_EQ(usage.viewframe_bytes, 2 * LtMap::ViewframeBytes());
  EXPECT_LE(static_cast<double>(usage.total_bytes()) / 400.0, 80.0);
  ExpectValid(map);
}

TEST(LtMap, LandmarkStoresRotationCompensatedAzimuthAndElevation) {
  const Bearing b = BearingFromAzEl(-2.5, 0.4);

  const Landmark l = MakeLandmark(test::DescriptorFor(7), b);

  EXPECT_NEAR(l.azimuth_rad, -2.5, 1e-6);
  EXPECT_NEAR(l.elevation_rad, 0.4, 1e-6);
  EXPECT_NEAR((l.bearing_in_route() - b).norm(), 0.0, 1e-6);
}

TEST(LtMapDeathTest, ReadingAViewframeOrNodeThatDoesNotExistIsABug) {
  LtMap map = NewMap();
  ASSERT_TRUE(map.AddViewframe(Tracked(1, 10)));

  EXPECT_DEATH((void)map.viewframe(1), "viewframe 1");
  EXPECT_DEATH((void)map.node_landmarks(-1), "node -1");
}

}  // namespace
}  // namespace ltnav::engine
