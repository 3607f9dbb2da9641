// The Teacher's online budget by value (TeacherOptions::value_budget_bytes):
// a long teach keeps within it at every viewframe, keeps every viewframe
// and the far landmarks, unlike the whole-level budget.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <vector>

#include "engine/ltmap/lt_map.h"
#include "engine/teach_repeat/teacher.h"
#include "tests/engine/teach_repeat/planar_world.h"

namespace ltnav::engine {
namespace {

using test::PlanarPose2;
using test::PlanarWorld;
using test::PlanarWorldOptions;

constexpr uint64_t kSeed = 11;

// A long corridor with short sight: the map grows along the route. 14 m
// of it (the test teaches it three times; it also runs under the
// sanitizers).
PlanarWorldOptions LongCorridor() {
  PlanarWorldOptions o;
  o.near_count = 730;  // 33 per metre, from x = -4 m
  o.x_max_m = 18.0;
  o.max_range_m = 5.0;
  return o;
}

std::vector<PlanarPose2> Drive() {
  std::vector<PlanarPose2> poses;
  for (double x = 0.0; x <= 14.0 + 1e-9; x += 0.1) {
    poses.push_back({x, 0.0, 0.3 * std::sin(x)});
  }
  return poses;
}

// Teaches the corridor; every viewframe's map must stay within `budget`
// (Memory()) when it is > 0.
LtMap Teach(const TeacherOptions& options, int64_t budget) {
  PlanarWorld world(LongCorridor());
  Result<Teacher> teacher = Teacher::Create(options, kSeed);
  EXPECT_TRUE(teacher.has_value()) << teacher.error().message;
  for (const PlanarPose2& p : Drive()) {
    Result<TeachStep> step = teacher->Observe(world.Observe(p, 0.0));
    EXPECT_TRUE(step.has_value()) << step.error().message;
    if (budget > 0) {
      EXPECT_LE(teacher->map().Memory().total_bytes(), budget);
    }
  }
  Result<LtMap> map = teacher->Finish();
  EXPECT_TRUE(map.has_value()) << map.error().message;
  return std::move(map).value();
}

int64_t LandmarksAtDepth(const LtMap& map, int max_depth) {
  int64_t count = 0;
  for (int n = 0; n < map.node_count(); ++n) {
    if (map.node_depth(n) <= max_depth) {
      count += static_cast<int64_t>(map.node_landmarks(n).size());
    }
  }
  return count;
}

TEST(TeacherValueBudget, KeepsEveryViewframeAndTheFarLevelsWithinTheBudget) {
  const LtMap full = Teach(TeacherOptions{}, 0);
  const int64_t budget = full.Memory().total_bytes() * 6 / 10;

  TeacherOptions by_value;
  by_value.value_budget_bytes = budget;
  const LtMap thinned = Teach(by_value, budget);
  TeacherOptions by_levels;
  by_levels.map.budget_bytes = budget;
  const LtMap cut = Teach(by_levels, budget);

  ASSERT_TRUE(thinned.CheckInvariants());
  EXPECT_LE(thinned.Memory().total_bytes(), budget);
  // Thinning keeps the viewframes (the same teach: the same trigger);
  // whole levels merge them.
  EXPECT_EQ(thinned.viewframe_count(), full.viewframe_count());
  EXPECT_LT(cut.viewframe_count(), full.viewframe_count());
  // The upper levels' far landmarks, which gap filling merges at teach
  // stop, stay while anything else can go.
  const int top = TeacherOptions{}.gap_fill.top_levels;
  EXPECT_EQ(LandmarksAtDepth(thinned, top), LandmarksAtDepth(full, top));
  EXPECT_LT(thinned.Memory().landmark_count, full.Memory().landmark_count);
}

TEST(TeacherValueBudget, RefusesBothBudgetsAndANegativeOne) {
  TeacherOptions both;
  both.value_budget_bytes = 100000;
  both.map.budget_bytes = 100000;
  Status s = both.Validate();
  ASSERT_FALSE(s.has_value());
  EXPECT_EQ(s.error().pointer, "/value_budget_bytes");
  TeacherOptions negative;
  negative.value_budget_bytes = -1;
  EXPECT_FALSE(negative.Validate().has_value());
}

}  // namespace
}  // namespace ltnav::engine
