// Teach and repeat end to end in the simulator (issue 6): the scripted
// operator drives the world's teach path once, the Teacher learns it, then a
// fresh robot at the start pose repeats it with the Repeater alone. Ground
// truth (FrameTruth) is read only to score the run: viewframe error and path
// error as in paper §VI-A.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <utility>

#include "drivers/sim/experiment.h"
#include "drivers/sim/world.h"
#include "engine/teach_repeat/repeater.h"

namespace ltnav {
namespace {

namespace sim = drivers::sim;

constexpr uint64_t kSeed = 1;
// Generous bounds: this test proves the loop closes; the experiment measures.
constexpr double kGoalTolM = 0.5;
constexpr double kPathErrorBoundM = 0.3;

std::string WorldsDir() {
  return std::string(LTNAV_SOURCE_DIR) + "/drivers/sim/worlds";
}

sim::World LoadWorld(const std::string& name) {
  return sim::LoadWorldFile(sim::FindWorldFile(name, {WorldsDir()}).value())
      .value();
}

// The scripted operator drives the world's first teach path
// (drivers/sim/experiment.h).
sim::TeachRun Teach(const sim::World& world, uint64_t seed) {
  engine::Result<sim::TeachRun> run = sim::Teach(world, seed, {});
  EXPECT_TRUE(run.has_value()) << run.error().message;
  return std::move(run).value();
}

// A fresh robot repeats the full map with the Repeater alone: forward from
// the start pose, reverse from where teaching ended, facing the way it was
// driven.
sim::RepeatRun Repeat(const sim::World& world, const sim::TeachRun& taught,
                      engine::RepeatDirection direction, uint64_t seed) {
  engine::Result<sim::RepeatRun> run =
      sim::Repeat(world, taught, /*trim_levels=*/0, direction, seed, {});
  EXPECT_TRUE(run.has_value()) << run.error().message;
  return std::move(run).value();
}

void Print(const char* what, const engine::LtMap& map,
           const sim::RepeatRun& r) {
  std::printf(
      "%s: %d viewframes, %lld landmarks, %lld bytes; repeat %.1f s (%d "
      "lost ticks); goal %s, goal error %.3f m, viewframe error %.3f m (%d "
      "viewframes reached), path error %.3f m\n",
      what, map.viewframe_count(),
      static_cast<long long>(map.Memory().landmark_count),
      static_cast<long long>(map.Memory().total_bytes()), r.sim_time_s,
      r.lost_frames, r.goal_reached ? "reached" : "NOT reached", r.goal_error_m,
      r.viewframe_error_m, r.viewframes_reached, r.path_error_m);
}

TEST(TeachRepeatSim, IndoorLabForwardReachesTheGoal) {
  const sim::World world = LoadWorld("indoor-lab");
  const sim::TeachRun taught = Teach(world, kSeed);

  const sim::RepeatRun r =
      Repeat(world, taught, engine::RepeatDirection::kForward, kSeed + 1);

  Print("indoor-lab forward", taught.map, r);
  EXPECT_TRUE(r.goal_reached);
  EXPECT_LT(r.goal_error_m, kGoalTolM);
  EXPECT_LT(r.path_error_m, kPathErrorBoundM);
}

TEST(TeachRepeatSim, IndoorLabReverseHomesToTheOrigin) {
  const sim::World world = LoadWorld("indoor-lab");
  const sim::TeachRun taught = Teach(world, kSeed);

  // From where teaching ended, facing the way it was driven.
  const sim::RepeatRun r =
      Repeat(world, taught, engine::RepeatDirection::kReverse, kSeed + 1);

  Print("indoor-lab reverse", taught.map, r);
  EXPECT_TRUE(r.goal_reached);
  EXPECT_LT(r.goal_error_m, kGoalTolM);
  EXPECT_LT(r.path_error_m, kPathErrorBoundM);
}

// The paper's Tables I–II over seeds and trim levels (issue 6). An
// experiment, not a CI test: run with --gtest_also_run_disabled_tests;
// LTNAV_SEEDS (default 10) sets the number of seeds. `ltnav experiment`
// prints the same table.
void Table(const char* world_name, engine::RepeatDirection direction) {
  const sim::World world = LoadWorld(world_name);
  const char* seeds_env = std::getenv("LTNAV_SEEDS");
  const int seeds = seeds_env ? std::atoi(seeds_env) : 10;
  constexpr int kTrims = 5;
  struct Row {
    int height = 0, viewframes = 0, landmarks = 0, runs = 0, reached = 0,
        searched = 0, gave_up = 0;
    double memory_pct = 0, vf_err = 0, path_err = 0;
  } rows[kTrims];
  // Overrides for tuning runs.
  sim::ExperimentOptions options;
  engine::TeacherOptions& teach_options = options.teacher;
  engine::RepeaterOptions& repeat_options = options.repeater;
  const auto env = [](const char* name) -> const char* {
    return std::getenv(name);
  };
  if (env("LTNAV_ALIVE")) {
    teach_options.map.alive_fraction = std::atof(env("LTNAV_ALIVE"));
  }
  if (env("LTNAV_MISSED")) {
    teach_options.max_missed_frames = std::atoi(env("LTNAV_MISSED"));
  }
  if (env("LTNAV_PARALLAX_DEG")) {
    teach_options.max_stored_parallax_rad =
        engine::DegToRad(std::atof(env("LTNAV_PARALLAX_DEG")));
  }
  if (env("LTNAV_DELTA_T")) {
    teach_options.delta_t_threshold = std::atof(env("LTNAV_DELTA_T"));
  }
  if (env("LTNAV_TLEVELS")) {
    repeat_options.translation_levels = std::atoi(env("LTNAV_TLEVELS"));
  }
  if (env("LTNAV_SWITCH_DT")) {
    repeat_options.switch_delta_t = std::atof(env("LTNAV_SWITCH_DT"));
    repeat_options.goal_delta_t = 0.1 * repeat_options.switch_delta_t;
  }
  const int trims = env("LTNAV_TRIMS") ? std::atoi(env("LTNAV_TRIMS")) : kTrims;
  if (env("LTNAV_TMIN")) {
    repeat_options.min_translation_landmarks = std::atoi(env("LTNAV_TMIN"));
  }
  for (int seed = 1; seed <= seeds; ++seed) {
    engine::Result<sim::TeachRun> taught_or =
        sim::Teach(world, static_cast<uint64_t>(seed), options);
    ASSERT_TRUE(taught_or.has_value()) << taught_or.error().message;
    const sim::TeachRun& taught = *taught_or;
    for (int trim = 0;
         trim < std::min(trims, kTrims) && trim < taught.map.height(); ++trim) {
      engine::Result<sim::RepeatRun> r =
          sim::Repeat(world, taught, trim, direction,
                      static_cast<uint64_t>(seed) + 100, options);
      ASSERT_TRUE(r.has_value()) << r.error().message;
      Row& row = rows[trim];
      row.height += r->height;
      row.viewframes += r->viewframes;
      row.landmarks += static_cast<int>(r->landmarks);
      row.memory_pct += r->memory_pct;
      row.vf_err += r->viewframe_error_m;
      row.path_err += r->path_error_m;
      row.reached += r->goal_reached ? 1 : 0;
      if (!r->goal_reached) {
        std::printf(
            "  seed %d trim -%d: goal %s, goal error %.3f m%s%s\n", seed, trim,
            r->goal_announced ? "announced" : "not reached", r->goal_error_m,
            r->searched ? ", searched" : "",
            r->final_mode == engine::RepeatMode::kGaveUp ? ", gave up" : "");
      }
      row.searched += r->searched ? 1 : 0;
      row.gave_up += r->final_mode == engine::RepeatMode::kGaveUp ? 1 : 0;
      ++row.runs;
    }
  }
  std::printf(
      "%s %s, %d seeds (means over seeds)\n", world_name,
      direction == engine::RepeatDirection::kForward ? "forward" : "reverse",
      seeds);
  std::printf(
      "trim height viewframes landmarks memory%% vf_err_m path_err_m "
      "success searched gave_up\n");
  for (int trim = 0; trim < kTrims; ++trim) {
    const Row& r = rows[trim];
    if (r.runs == 0) continue;
    const double n = r.runs;
    std::printf("%4d %6.1f %10.1f %9.0f %7.1f %8.3f %10.3f %3d/%-3d %8d %7d\n",
                -trim, r.height / n, r.viewframes / n, r.landmarks / n,
                r.memory_pct / n, r.vf_err / n, r.path_err / n, r.reached,
                r.runs, r.searched, r.gave_up);
  }
}

TEST(TeachRepeatSim, DISABLED_IndoorLabForwardTable) {
  Table("indoor-lab", engine::RepeatDirection::kForward);
}

TEST(TeachRepeatSim, DISABLED_OutdoorCampusReverseTable) {
  Table("outdoor-campus", engine::RepeatDirection::kReverse);
}

}  // namespace
}  // namespace ltnav
