// The worlds shipped in drivers/sim/worlds: they load, and the first
// seconds of their teach paths show landmark counts in the paper's range
// (§VI: about 400-500 detected, 200-300 matched frame to frame).

#include <gtest/gtest.h>

#include <algorithm>
#include <iterator>
#include <string>
#include <vector>

#include "drivers/sim/pure_pursuit.h"
#include "drivers/sim/sim_drivers.h"
#include "drivers/sim/world.h"
#include "tests/support/source_dir.h"

namespace ltnav::drivers::sim {
namespace {

constexpr int kFrames = 15;  // 3 s of driving
constexpr size_t kMinVisible = 200;
constexpr size_t kMaxVisible = 500;
constexpr size_t kMinTracked = 150;

std::string WorldsDir() {
  return ltnav::test::SourceDir() + "/drivers/sim/worlds";
}

std::vector<int32_t> SortedIds(const FrameTruth& truth) {
  std::vector<int32_t> ids;
  for (const LandmarkTruth& t : truth.landmarks) {
    if (t.landmark_id >= 0) ids.push_back(t.landmark_id);
  }
  std::sort(ids.begin(), ids.end());
  return ids;
}

class ShippedWorld : public testing::TestWithParam<const char*> {};

TEST_P(ShippedWorld, LoadsByNameWithATeachPath) {
  const engine::Result<std::string> file =
      FindWorldFile(GetParam(), {WorldsDir()});
  ASSERT_TRUE(file.has_value()) << file.error().message;

  const engine::Result<World> world = LoadWorldFile(*file);

  ASSERT_TRUE(world.has_value())
      << world.error().message << " at " << world.error().pointer;
  EXPECT_EQ(world->name, GetParam());
  EXPECT_TRUE(world->FindTeachPath("").has_value());
  EXPECT_FALSE(world->moving_objects.empty());
}

TEST_P(ShippedWorld, TeachPathStartShowsThePapersLandmarkCounts) {
  const World world =
      LoadWorldFile(FindWorldFile(GetParam(), {WorldsDir()}).value()).value();
  Simulator sim(world, SimulatorOptions{}, /*seed=*/1);
  SimCamera camera(sim);
  SimBase base(sim);
  PurePursuitOperator op(*world.FindTeachPath("").value());

  std::vector<int32_t> previous;
  for (int i = 0; i < kFrames; ++i) {
    ASSERT_TRUE(camera.Next(std::chrono::seconds(1)).has_value());
    const std::vector<int32_t> ids = SortedIds(camera.last_truth());
    std::vector<int32_t> both;
    std::set_intersection(ids.begin(), ids.end(), previous.begin(),
                          previous.end(), std::back_inserter(both));

    EXPECT_GE(ids.size(), kMinVisible) << "frame " << i;
    EXPECT_LE(ids.size(), kMaxVisible) << "frame " << i;
    if (i > 0) {
      EXPECT_GE(both.size(), kMinTracked) << "frame " << i;
    }
    ASSERT_TRUE(
        base.Send(op.Command(camera.last_truth().world_from_body)).has_value());
    previous = ids;
  }
}

INSTANTIATE_TEST_SUITE_P(Worlds, ShippedWorld,
                         testing::Values("indoor-lab", "outdoor-campus"),
                         [](const testing::TestParamInfo<const char*>& param) {
                           std::string name = param.param;
                           std::replace(name.begin(), name.end(), '-', '_');
                           return name;
                         });

}  // namespace
}  // namespace ltnav::drivers::sim
