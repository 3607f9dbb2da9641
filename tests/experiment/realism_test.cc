// The simulator's realism on routes (drivers/sim/change.h,
// drivers/sim/descriptor_model.h): the descriptor model's match distances
// against the ones measured on real BRISK (`ltnav bench descriptors` on
// the shared ring images: drivers/sim/README.md), determinism per seed at
// --change mild, the command latency on when asked and off when not, and
// the speed of a run on indoor-lab with the bearing camera.

#include <gtest/gtest.h>

#include <cstdio>
#include <ctime>
#include <string>
#include <utility>

#include "drivers/sim/change.h"
#include "drivers/sim/descriptor_model.h"
#include "drivers/sim/experiment.h"
#include "drivers/sim/world.h"
#include "tests/support/source_dir.h"

namespace ltnav {
namespace {

namespace sim = drivers::sim;

sim::World LoadWorld(const std::string& name) {
  const std::string dir = ltnav::test::SourceDir() + "/drivers/sim/worlds";
  return sim::LoadWorldFile(sim::FindWorldFile(name, {dir}).value()).value();
}

// Measured with `ltnav bench descriptors --input
// ../shared/data/ocamcalib-catadioptric-samples` (17 images in 3 sets):
// true matches (copies) and false ones (other sets), 10/50/90 %, bits.
constexpr int kRealTrue[3] = {9, 30, 59};
constexpr int kRealFalse[3] = {69, 101, 121};
constexpr int kToleranceBits = 8;
constexpr double kQuantiles[3] = {0.1, 0.5, 0.9};

engine::MatchOptions RatioOnly() {
  engine::MatchOptions m;
  m.max_distance_bits = 512;
  return m;
}

TEST(DescriptorModel, PercentilesWithinEightBitsOfRealBrisk) {
  const sim::World world = LoadWorld("indoor-lab");
  const sim::DescriptorModel model = sim::CalibratedDescriptorModel();
  sim::SimulatorOptions options;
  options.camera = sim::WithDescriptorModel(options.camera, model);

  engine::Result<sim::MatchDistances> d =
      sim::MeasureSimMatches(sim::WithDescriptorFamilies(world, model.families),
                             options, 1, 5, RatioOnly());

  ASSERT_TRUE(d.has_value()) << d.error().message;
  for (int i = 0; i < 3; ++i) {
    const int t = sim::Percentile(d->true_bits, kQuantiles[i]);
    const int f = sim::Percentile(d->false_distinct_bits, kQuantiles[i]);
    std::printf("%.0f %%: true %d (real %d), false %d (real %d)\n",
                100 * kQuantiles[i], t, kRealTrue[i], f, kRealFalse[i]);
    EXPECT_NEAR(t, kRealTrue[i], kToleranceBits) << kQuantiles[i];
    EXPECT_NEAR(f, kRealFalse[i], kToleranceBits) << kQuantiles[i];
  }
}

TEST(DescriptorModel, UniformDescriptorsAreFarFromRealBrisk) {
  const sim::World world = LoadWorld("indoor-lab");
  engine::Result<sim::MatchDistances> d =
      sim::MeasureSimMatches(world, {}, 1, 5, RatioOnly());

  ASSERT_TRUE(d.has_value()) << d.error().message;
  // Independent uniform descriptors: hardly a false match of two distinct
  // looks survives the ratio test (the best wrong one is ~225 bits away,
  // no nearer than the second best), and those that do are far.
  const int median = sim::Percentile(d->false_distinct_bits, 0.5);
  std::printf("uniform: %zu false matches of distinct looks, median %d\n",
              d->false_distinct_bits.size(), median);
  EXPECT_LT(d->false_distinct_bits.size(), 50u);
  EXPECT_TRUE(median < 0 || median > kRealFalse[1] + 50) << median;
}

sim::RepeatRun RepeatOnce(const sim::World& world, const sim::TeachRun& taught,
                          const sim::ExperimentOptions& options) {
  engine::Result<sim::RepeatRun> r =
      sim::Repeat(world, taught, 0, engine::RepeatDirection::kForward,
                  sim::RepeatSeed(taught.seed), options);
  EXPECT_TRUE(r.has_value()) << r.error().message;
  return std::move(r).value();
}

class MildLab : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    world_ = new sim::World(LoadWorld("indoor-lab"));
    options_ = new sim::ExperimentOptions;
    options_->change = sim::ChangeFor(sim::ChangeLevel::kMild);
    engine::Result<sim::TeachRun> t = sim::Teach(*world_, 5001, *options_);
    ASSERT_TRUE(t.has_value()) << t.error().message;
    taught_ = new sim::TeachRun(std::move(t).value());
  }
  static void TearDownTestSuite() {
    delete taught_;
    delete options_;
    delete world_;
  }
  static sim::World* world_;
  static sim::ExperimentOptions* options_;
  static sim::TeachRun* taught_;
};
sim::World* MildLab::world_ = nullptr;
sim::ExperimentOptions* MildLab::options_ = nullptr;
sim::TeachRun* MildLab::taught_ = nullptr;

TEST_F(MildLab, RunsAreDeterministicPerSeed) {
  sim::ExperimentOptions short_run = *options_;
  short_run.repeat_time_factor = 0.5;

  const sim::RepeatRun a = RepeatOnce(*world_, *taught_, short_run);
  const sim::RepeatRun b = RepeatOnce(*world_, *taught_, short_run);

  EXPECT_EQ(a.frames, b.frames);
  EXPECT_EQ(a.repeat_path_in_world, b.repeat_path_in_world);
  EXPECT_EQ(a.goal_error_m, b.goal_error_m);
}

TEST_F(MildLab, CommandLatencyIsOnAtMildAndOffWhenAskedOff) {
  sim::ExperimentOptions with = *options_;
  with.repeat_time_factor = 0.3;
  sim::ExperimentOptions without = with;
  without.change.command_latency_frames = 0;
  ASSERT_EQ(with.change.command_latency_frames, 1);

  const sim::RepeatRun late = RepeatOnce(*world_, *taught_, with);
  const sim::RepeatRun prompt = RepeatOnce(*world_, *taught_, without);

  // The same start and frames, but the robot answers a frame later: after
  // the first frame it has not moved yet.
  ASSERT_GE(late.repeat_path_in_world.size(), 3u);
  ASSERT_GE(prompt.repeat_path_in_world.size(), 3u);
  EXPECT_EQ(late.repeat_path_in_world[0], prompt.repeat_path_in_world[0]);
  EXPECT_EQ(late.repeat_path_in_world[1], late.repeat_path_in_world[0]);
  EXPECT_NE(late.repeat_path_in_world, prompt.repeat_path_in_world);
}

TEST(Speed, IndoorLabBearingCameraRunsTwentyTimesFasterThanRealTime) {
  const sim::World world = LoadWorld("indoor-lab");
  sim::ExperimentOptions options;
  options.change = sim::ChangeFor(sim::ChangeLevel::kMild);
  // CPU time, not wall time: the machine may be shared.
  const std::clock_t start = std::clock();
  engine::Result<sim::TeachRun> t = sim::Teach(world, 5002, options);
  ASSERT_TRUE(t.has_value()) << t.error().message;
  const sim::RepeatRun r = RepeatOnce(world, *t, options);
  const double cpu_s =
      static_cast<double>(std::clock() - start) / CLOCKS_PER_SEC;
  const double sim_s = t->sim_time_s + r.sim_time_s;
  std::printf("indoor-lab, mild: %.1f s simulated in %.2f s CPU: %.0fx\n",
              sim_s, cpu_s, sim_s / cpu_s);
  EXPECT_GT(sim_s / cpu_s, 20.0);
}

}  // namespace
}  // namespace ltnav
