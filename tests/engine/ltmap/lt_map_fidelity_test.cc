// Fidelity of the LT-map on the synthetic route with known visibility
// (engine/README.md): recall and precision per viewframe, and the landmark
// distance per level, which must fall from the root to the leaves.

#include <gtest/gtest.h>

#include <vector>

#include "engine/ltmap/lt_map.h"
#include "engine/ltmap/synthetic_route.h"
#include "tests/support/lt_map_builders.h"

namespace ltnav::engine {
namespace {

// The targets at trim 0.
constexpr double kMinMedianRecall = 0.9;
constexpr double kMinMedianPrecision = 0.8;

class LtMapFidelity : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    route_ = new SyntheticRoute(MakeSyntheticRoute({}));
  }
  static void TearDownTestSuite() { delete route_; }
  static SyntheticRoute* route_;
};
SyntheticRoute* LtMapFidelity::route_ = nullptr;

TEST_F(LtMapFidelity, RouteHasFarLandmarksSeenLongAndNearOnesBriefly) {
  // How many viewframes each world landmark is seen at, near vs far.
  std::vector<int> seen(route_->landmarks.size(), 0);
  for (const SyntheticViewframe& v : route_->viewframes) {
    for (int32_t i : v.visible_world) ++seen[i];
  }
  double near_sum = 0, far_sum = 0;
  int near_count = 0, far_count = 0;
  for (std::size_t i = 0; i < seen.size(); ++i) {
    if (seen[i] == 0) continue;
    if (route_->landmarks[i].distance_m < 2.0) {
      near_sum += seen[i];
      ++near_count;
    } else if (route_->landmarks[i].distance_m > 50.0) {
      far_sum += seen[i];
      ++far_count;
    }
  }

  ASSERT_GT(near_count, 100);
  ASSERT_GT(far_count, 100);
  EXPECT_GT(far_sum / far_count, 10.0 * near_sum / near_count);
  EXPECT_GE(route_->viewframes.size(), 50u);
}

TEST_F(LtMapFidelity, InvariantsHoldAfterEveryInsertion) {
  LtMap map = *LtMap::Create({});

  for (const SyntheticViewframe& v : route_->viewframes) {
    ASSERT_TRUE(map.AddViewframe(v.tracked, v.position_in_route));
    test::ExpectValid(map);
    if (HasFatalFailure() || HasNonfatalFailure()) return;
  }
  map.FinishTeach();
  test::ExpectValid(map);
  EXPECT_EQ(map.viewframe_count(), static_cast<int>(route_->viewframes.size()));
}

TEST_F(LtMapFidelity, RecallAndPrecisionMeetTheTargetsAtTrimZero) {
  const LtMap map = *TeachSyntheticRoute(*route_, {});

  const Result<RouteFidelity> f = MeasureFidelity(map, *route_);

  ASSERT_TRUE(f.has_value()) << f.error().message;
  EXPECT_GE(f->recall_median, kMinMedianRecall);
  EXPECT_GE(f->precision_median, kMinMedianPrecision);
}

TEST_F(LtMapFidelity, LandmarkDistanceFallsFromTheRootToTheLeaves) {
  const LtMap map = *TeachSyntheticRoute(*route_, {});

  const RouteFidelity f = *MeasureFidelity(map, *route_);

  // Level 0 is the (empty) root; then the top level holds the far, lasting
  // landmarks, the next one nearer ones, and every deeper level nearer still
  // than the second.
  ASSERT_GE(f.level_landmarks.size(), 4u);
  EXPECT_EQ(f.level_landmarks[0], 0);
  EXPECT_GT(f.level_mean_distance_m[1], 2.0 * f.level_mean_distance_m[2]);
  double deep_sum = 0;
  int64_t deep_count = 0;
  for (std::size_t d = 3; d < f.level_landmarks.size(); ++d) {
    deep_sum +=
        f.level_mean_distance_m[d] * static_cast<double>(f.level_landmarks[d]);
    deep_count += f.level_landmarks[d];
  }
  ASSERT_GT(deep_count, 0);
  EXPECT_LT(deep_sum / static_cast<double>(deep_count),
            f.level_mean_distance_m[2]);
}

TEST_F(LtMapFidelity, CandidateAliveRulesTradePrecisionForCopies) {
  // The measurement behind the default (lt_map.cc, ALIVE RULE): keeping a
  // node alive on few tracked landmarks costs precision, a strict rule costs
  // copies of the landmarks it rehomes.
  LtMap::Options any;
  any.alive_fraction = 0.0;
  LtMap::Options strict;
  strict.alive_fraction = 0.9;

  const LtMap any_map = *TeachSyntheticRoute(*route_, any);
  const LtMap default_map = *TeachSyntheticRoute(*route_, {});
  const LtMap strict_map = *TeachSyntheticRoute(*route_, strict);

  const RouteFidelity f_any = *MeasureFidelity(any_map, *route_);
  const RouteFidelity f_default = *MeasureFidelity(default_map, *route_);
  const RouteFidelity f_strict = *MeasureFidelity(strict_map, *route_);
  EXPECT_LT(f_any.precision_median, kMinMedianPrecision);
  EXPECT_GT(f_default.precision_median, f_any.precision_median);
  EXPECT_GE(f_strict.precision_median, f_default.precision_median);
  EXPECT_LT(any_map.Memory().landmark_count,
            default_map.Memory().landmark_count);
  EXPECT_LT(default_map.Memory().landmark_count,
            strict_map.Memory().landmark_count);
}

TEST_F(LtMapFidelity, RefusesAPrunedMap) {
  LtMap map = *TeachSyntheticRoute(*route_, {});
  ASSERT_TRUE(map.PruneLevels(2));

  EXPECT_EQ(MeasureFidelity(map, *route_).error().code,
            ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace ltnav::engine
