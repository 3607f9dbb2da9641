#include <gtest/gtest.h>

#include <algorithm>
#include <set>
#include <vector>

#include "engine/ltmap/lt_map.h"
#include "engine/ltmap/synthetic_route.h"
#include "tests/support/lt_map_builders.h"

namespace ltnav::engine {
namespace {

using test::BuildMap;
using test::ExpectValid;
using test::IdRange;
using test::Union;
using test::ViewframeIds;

constexpr double kPositionTolM = 1e-12;

// The tree of Fig. 3 (first ids in brackets, 60 landmarks per node):
//   root ─ A[1] ─ N3[121] ─ N4[181]  V0 (start)
//        │      │         └ N5[241]  V1
//        │      └ N6[301]            V2
//        └ B[361] ─ N7[601]          V3
//                 └ N11[421] ─ N12[481]  V4
//                            └ N13[541]  V5 (goal)
LtMap Figure3Map(bool complete) {
  return BuildMap({{-1, 0, 0},
                   {0, 1, 60},
                   {1, 121, 60},
                   {2, 181, 60},
                   {2, 241, 60},
                   {1, 301, 60},
                   {0, 361, 60},
                   {6, 601, 60},
                   {6, 421, 60},
                   {8, 481, 60},
                   {8, 541, 60}},
                  {3, 4, 5, 7, 9, 10}, complete);
}

TEST(LtMapPrune, LowestLevelGoesAndEndpointsShiftIntoTheirParents) {
  LtMap map = Figure3Map(/*complete=*/true);
  const auto first = ViewframeIds(map, 0);
  const auto last = ViewframeIds(map, 5);

  ASSERT_TRUE(map.PruneLevels(1));

  ExpectValid(map);
  // V1 merged into V0 at N'3 = N3 ∪ N4; V4 into V5 at N'11 = N11 ∪ N13.
  ASSERT_EQ(map.viewframe_count(), 4);
  EXPECT_EQ(ViewframeIds(map, 0), first);
  EXPECT_EQ(ViewframeIds(map, 1), Union({IdRange(1, 60), IdRange(301, 60)}));
  EXPECT_EQ(ViewframeIds(map, 2), Union({IdRange(361, 60), IdRange(601, 60)}));
  EXPECT_EQ(ViewframeIds(map, 3), last);
  EXPECT_EQ(last, Union({IdRange(361, 120), IdRange(541, 60)}));
  EXPECT_EQ(map.viewframe(0).merged_count, 2);
  EXPECT_EQ(map.viewframe(3).merged_count, 2);
  EXPECT_EQ(map.Memory().landmark_count, 8 * 60);
  EXPECT_EQ(map.height(), 3);
}

TEST(LtMapPrune, EndpointsKeepTheirPlaceAfterMerging) {
  LtMap map = Figure3Map(/*complete=*/true);

  ASSERT_TRUE(map.PruneLevels(1));

  EXPECT_EQ(map.viewframe(0).position_in_route, Eigen::Vector3d(0, 0, 0));
  EXPECT_EQ(map.viewframe(3).position_in_route, Eigen::Vector3d(5, 0, 0));
}

TEST(LtMapPrune, WhileTeachingTheLastBranchIsTrimmedToo) {
  LtMap map = Figure3Map(/*complete=*/false);

  ASSERT_TRUE(map.PruneLevels(1));

  ExpectValid(map);
  ASSERT_EQ(map.viewframe_count(), 4);
  EXPECT_EQ(ViewframeIds(map, 3), IdRange(361, 120));
  // V4 (at 4 m) and V5 (at 5 m) merged: the centroid.
  EXPECT_NEAR(
      (map.viewframe(3).position_in_route - Eigen::Vector3d(4.5, 0, 0)).norm(),
      0.0, kPositionTolM);
}

TEST(LtMapPrune, MergedViewframesSitAtTheCentroidOfTheMergedOnes) {
  //   root ─ P[1] V0 ; root ─ A[61] ─ C1[121] V1, C2[181] V2 ; root ─ Q[241] V3
  LtMap map = BuildMap({{-1, 0, 0},
                        {0, 1, 60},
                        {0, 61, 60},
                        {2, 121, 60},
                        {2, 181, 60},
                        {0, 241, 60}},
                       {1, 3, 4, 5});

  ASSERT_TRUE(map.PruneLevels(1));

  ExpectValid(map);
  ASSERT_EQ(map.viewframe_count(), 3);
  EXPECT_EQ(map.viewframe(1).merged_count, 2);
  EXPECT_NEAR(
      (map.viewframe(1).position_in_route - Eigen::Vector3d(1.5, 0, 0)).norm(),
      0.0, kPositionTolM);
  EXPECT_EQ(ViewframeIds(map, 1), IdRange(61, 60));
}

TEST(LtMapPrune, ViewframesTooShortForHomingAreMergedAway) {
  //   root ─ A[1] ─ B[61] ─ C[121]    V0
  //        │      │       └ D[181]    V1
  //        │      └ H[461]            V2
  //        ├ E[241, 30] ─ X[271, 10] ─ F[281]  V3
  //        │            │            └ I[341]  V4
  //        │            └ J[501]               V5
  //        └ G[401]                   V6
  LtMap map = BuildMap({{-1, 0, 0},
                        {0, 1, 60},
                        {1, 61, 60},
                        {2, 121, 60},
                        {2, 181, 60},
                        {1, 461, 60},
                        {0, 241, 30},
                        {6, 271, 10},
                        {7, 281, 60},
                        {7, 341, 60},
                        {6, 501, 60},
                        {0, 401, 60}},
                       {3, 4, 5, 8, 9, 10, 11});

  ASSERT_TRUE(map.PruneLevels(1));

  // V3 and V4 meet at X with 40 < 50 landmarks: X goes, and the viewframe,
  // left at E (30), folds into its neighbour below E, V5.
  ExpectValid(map);
  ASSERT_EQ(map.viewframe_count(), 4) << map.DebugString();
  EXPECT_EQ(ViewframeIds(map, 0), IdRange(1, 180));
  EXPECT_EQ(ViewframeIds(map, 1), Union({IdRange(1, 60), IdRange(461, 60)}));
  EXPECT_EQ(ViewframeIds(map, 2), Union({IdRange(241, 30), IdRange(501, 60)}));
  EXPECT_EQ(ViewframeIds(map, 3), IdRange(401, 60));
  EXPECT_EQ(map.viewframe(2).merged_count, 3);
  EXPECT_NEAR(
      (map.viewframe(2).position_in_route - Eigen::Vector3d(4, 0, 0)).norm(),
      0.0, kPositionTolM);
  EXPECT_EQ(map.Memory().landmark_count, 390);
}

TEST(LtMapPrune, RejectsMoreLevelsThanTheTreeHasAndLeavesItUnchanged) {
  LtMap map = Figure3Map(/*complete=*/true);
  const LtMapSnapshot before = map.Snapshot();

  const Status too_many = map.PruneLevels(map.height());
  const Status negative = map.PruneLevels(-1);

  EXPECT_EQ(too_many.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(too_many.error().pointer, "/levels");
  EXPECT_EQ(negative.error().code, ErrorCode::kInvalidArgument);
  EXPECT_TRUE(map.Snapshot() == before);
}

class LtMapRoutePrune : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    route_ = new SyntheticRoute(MakeSyntheticRoute({}));
    Result<LtMap> map = TeachSyntheticRoute(*route_, {});
    ASSERT_TRUE(map.has_value()) << map.error().message;
    map_ = new LtMap(std::move(map).value());
  }
  static void TearDownTestSuite() {
    delete map_;
    delete route_;
  }
  static SyntheticRoute* route_;
  static LtMap* map_;
};
SyntheticRoute* LtMapRoutePrune::route_ = nullptr;
LtMap* LtMapRoutePrune::map_ = nullptr;

std::set<int32_t> IdSet(const LtMap& map, int k) {
  const std::multiset<int32_t> ids = ViewframeIds(map, k);
  return std::set<int32_t>(ids.begin(), ids.end());
}

TEST_F(LtMapRoutePrune, PruneKeepsLandmarksOfFirstAndLastViewframe) {
  LtMap map = *map_;
  const std::set<int32_t> first = IdSet(map, 0);
  const std::set<int32_t> last = IdSet(map, map.viewframe_count() - 1);

  for (int trim = 1; map.height() > 1; ++trim) {
    ASSERT_TRUE(map.PruneLevels(1));

    ExpectValid(map);
    const std::set<int32_t> now_first = IdSet(map, 0);
    const std::set<int32_t> now_last = IdSet(map, map.viewframe_count() - 1);
    EXPECT_TRUE(std::includes(now_first.begin(), now_first.end(), first.begin(),
                              first.end()))
        << "trim " << trim;
    EXPECT_TRUE(std::includes(now_last.begin(), now_last.end(), last.begin(),
                              last.end()))
        << "trim " << trim;
  }
}

TEST_F(LtMapRoutePrune, PruningToTheEndReachesTheMinimumSize) {
  LtMap map = *map_;
  const int64_t minimum = map.MinimumBytes();

  ASSERT_TRUE(map.PruneLevels(map.height() - 1));

  ExpectValid(map);
  EXPECT_EQ(map.height(), 1);
  EXPECT_EQ(map.viewframe_count(), 2);
  EXPECT_EQ(map.Memory().total_bytes(), minimum);
}

TEST_F(LtMapRoutePrune, PruneToBudgetFitsByWholeLevels) {
  LtMap map = *map_;
  const int64_t full = map.Memory().total_bytes();

  ASSERT_TRUE(map.PruneToBudget(full * 7 / 10));

  ExpectValid(map);
  EXPECT_LE(map.Memory().total_bytes(), full * 7 / 10);
  // One level fewer would not have fitted.
  LtMap one_less = *map_;
  const int height_lost = map_->height() - map.height();
  ASSERT_GE(height_lost, 1);
  ASSERT_TRUE(one_less.PruneLevels(height_lost - 1));
  EXPECT_GT(one_less.Memory().total_bytes(), full * 7 / 10);
}

TEST_F(LtMapRoutePrune, ExactModeLandsJustUnderTheBudget) {
  LtMap whole = *map_;
  LtMap exact = *map_;
  const int64_t budget = map_->Memory().total_bytes() * 7 / 10;

  ASSERT_TRUE(whole.PruneToBudget(budget));
  ASSERT_TRUE(exact.PruneToBudget(budget, LtMap::PruneMode::kExact));

  ExpectValid(exact);
  EXPECT_LE(exact.Memory().total_bytes(), budget);
  EXPECT_GE(exact.Memory().total_bytes(), whole.Memory().total_bytes());
  // Within one lowest-level node of the budget.
  EXPECT_GT(exact.Memory().total_bytes(), budget * 95 / 100);
  const std::set<int32_t> first = IdSet(*map_, 0);
  const std::set<int32_t> now = IdSet(exact, 0);
  EXPECT_TRUE(
      std::includes(now.begin(), now.end(), first.begin(), first.end()));
}

TEST_F(LtMapRoutePrune, RefusesABudgetBelowTheMinimumAndLeavesTheMapUnchanged) {
  LtMap map = *map_;
  const LtMapSnapshot before = map.Snapshot();
  const int64_t minimum = map.MinimumBytes();

  const Status whole = map.PruneToBudget(minimum - 1);
  const Status exact = map.PruneToBudget(minimum - 1, LtMap::PruneMode::kExact);

  EXPECT_EQ(whole.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(whole.error().pointer, "/budget_bytes");
  EXPECT_NE(whole.error().message.find(std::to_string(minimum)),
            std::string::npos);
  EXPECT_FALSE(exact.has_value());
  EXPECT_TRUE(map.Snapshot() == before);
  EXPECT_TRUE(map.PruneToBudget(minimum));
}

TEST_F(LtMapRoutePrune, PruneToBudgetCountsBytesByTheCostItIsGiven) {
  // A serializer's accounting, unlike the in-memory one: heavy nodes.
  const MapByteCost cost{1000, 100, 400, 50};
  const int64_t budget = cost.Of(*map_) * 6 / 10;
  LtMap whole = *map_;
  LtMap exact = *map_;
  ASSERT_TRUE(whole.PruneToBudget(budget, cost));
  ASSERT_TRUE(exact.PruneToBudget(budget, cost, LtMap::PruneMode::kExact));
  ExpectValid(whole);
  ExpectValid(exact);
  EXPECT_LE(cost.Of(whole), budget);
  EXPECT_LE(cost.Of(exact), budget);
  EXPECT_GE(cost.Of(exact), cost.Of(whole));
  // As few whole levels as fit under this cost.
  LtMap one_less = *map_;
  ASSERT_TRUE(one_less.PruneLevels(map_->height() - whole.height() - 1));
  EXPECT_GT(cost.Of(one_less), budget);

  // The minimum counted the same way: refused one byte below, the map
  // unchanged; reached exactly at it.
  const int64_t minimum = cost.Of(map_->MinimumUsage());
  LtMap map = *map_;
  const Status refused = map.PruneToBudget(minimum - 1, cost);
  ASSERT_FALSE(refused.has_value());
  EXPECT_EQ(refused.error().pointer, "/budget_bytes");
  EXPECT_TRUE(map.Snapshot() == map_->Snapshot());
  ASSERT_TRUE(map.PruneToBudget(minimum, cost));
  EXPECT_EQ(cost.Of(map), minimum);
  EXPECT_EQ(map.MinimumBytes(), map.Memory().total_bytes());
  EXPECT_FALSE(map.PruneToBudget(minimum, MapByteCost{0, 0, 1, 1}));
}

TEST_F(LtMapRoutePrune, PreviewTellsWhatEachTrimLeaves) {
  const std::vector<LtMap::PrunePreviewRow> rows = map_->PreviewPrune();

  ASSERT_GE(rows.size(), 3u);
  EXPECT_EQ(rows[0].memory_percent, 100.0);
  EXPECT_EQ(rows[0].viewframe_count, map_->viewframe_count());
  for (const LtMap::PrunePreviewRow& row : rows) {
    LtMap trimmed = *map_;
    ASSERT_TRUE(trimmed.PruneLevels(row.trim));
    EXPECT_EQ(row.bytes, trimmed.Memory().total_bytes());
    EXPECT_EQ(row.landmark_count, trimmed.Memory().landmark_count);
    EXPECT_EQ(row.viewframe_count, trimmed.viewframe_count());
    EXPECT_EQ(row.height, trimmed.height());
    int64_t smallest = trimmed.ViewframeLandmarkCount(0);
    for (int k = 1; k < trimmed.viewframe_count(); ++k) {
      smallest = std::min(smallest, trimmed.ViewframeLandmarkCount(k));
    }
    EXPECT_EQ(row.min_viewframe_landmarks, smallest);
  }
  for (std::size_t i = 1; i < rows.size(); ++i) {
    EXPECT_LE(rows[i].bytes, rows[i - 1].bytes);
  }
  EXPECT_EQ(rows.back().height, 1);
}

TEST_F(LtMapRoutePrune, OnlineBudgetKeepsTeachingUnderIt) {
  LtMap::Options options;
  options.budget_bytes = map_->Memory().total_bytes() / 3;
  LtMap map = *LtMap::Create(options);
  std::multiset<int32_t> first;

  for (const SyntheticViewframe& v : route_->viewframes) {
    ASSERT_TRUE(map.AddViewframe(v.tracked, v.position_in_route));

    ExpectValid(map);
    EXPECT_LE(map.Memory().total_bytes(), options.budget_bytes);
    if (first.empty()) first = ViewframeIds(map, 0);
    EXPECT_EQ(ViewframeIds(map, 0), first);
  }
  map.FinishTeach();
  EXPECT_LT(map.viewframe_count(), map_->viewframe_count());
}

TEST(LtMapOnlineBudget,
     RefusesAViewframeThatCannotFitAndLeavesTheMapUnchanged) {
  LtMap::Options options;
  options.budget_bytes = 1000;  // not even 13 landmarks
  LtMap map = *LtMap::Create(options);

  const Status added = map.AddViewframe(test::Tracked(1, 100));

  EXPECT_EQ(added.error().code, ErrorCode::kFailedPrecondition);
  EXPECT_NE(added.error().message.find("1000"), std::string::npos);
  EXPECT_EQ(map.viewframe_count(), 0);
  ExpectValid(map);
}

}  // namespace
}  // namespace ltnav::engine
