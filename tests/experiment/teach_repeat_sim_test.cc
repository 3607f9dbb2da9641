// Teach and repeat end to end in the simulator: the scripted
// operator drives the world's teach path once, the Teacher learns it, then a
// fresh robot at the start pose repeats it with the Repeater alone. Ground
// truth (FrameTruth) is read only to score the run: viewframe error and path
// error as in paper §VI-A.

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>

#include "drivers/sim/experiment.h"
#include "drivers/sim/world.h"
#include "engine/common/angles.h"
#include "engine/teach_repeat/repeater.h"
#include "tests/support/source_dir.h"

namespace ltnav {
namespace {

namespace sim = drivers::sim;

constexpr uint64_t kSeed = 1;
// Generous bounds: this test proves the loop closes; the experiment measures.
constexpr double kGoalTolM = 0.5;
constexpr double kPathErrorBoundM = 0.3;

std::string WorldsDir() {
  return ltnav::test::SourceDir() + "/drivers/sim/worlds";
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
  std::printf("  %d collisions (teach %d)", r.collisions, r.teach_collisions);
  for (const Eigen::Vector2d& c : r.collisions_in_world)
    std::printf(" at (%.2f, %.2f)", c.x(), c.y());
  const Eigen::Vector2d end = r.repeat_path_in_world.empty()
                                  ? Eigen::Vector2d::Zero()
                                  : r.repeat_path_in_world.back();
  std::printf("; ended at (%.2f, %.2f)\n", end.x(), end.y());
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

// Put down 0.5 m and up to 30° off the taught start (the largest offset
// the Repeater is meant to hook on from): the route is found again and
// followed to the goal. Two repeat seeds, each its own offset.
TEST(TeachRepeatSim, IndoorLabReacquiresFromAnOffsetStart) {
  const sim::World world = LoadWorld("indoor-lab");
  const sim::TeachRun taught = Teach(world, kSeed);
  sim::ExperimentOptions options;
  options.start_offset_m = 0.5;
  options.start_yaw_rad = engine::DegToRad(30.0);
  double farthest_m = 0.0;
  for (const uint64_t seed : {kSeed + 1, kSeed + 2}) {
    engine::Result<sim::RepeatRun> run = sim::Repeat(
        world, taught, 0, engine::RepeatDirection::kForward, seed, options);
    ASSERT_TRUE(run.has_value()) << run.error().message;
    const double off_m =
        std::hypot(run->world_from_start.x_m - taught.world_from_start.x_m,
                   run->world_from_start.y_m - taught.world_from_start.y_m);
    farthest_m = std::max(farthest_m, off_m);
    std::printf(
        "start %.2f m off, yaw %+.1f deg: ", off_m,
        engine::RadToDeg(engine::WrapToPi(run->world_from_start.yaw_rad -
                                          taught.world_from_start.yaw_rad)));
    Print("indoor-lab forward from an offset start", taught.map, *run);
    EXPECT_TRUE(run->goal_reached) << "repeat seed " << seed;
    EXPECT_GT(run->progress, 0.95) << "repeat seed " << seed;
  }
  EXPECT_GT(farthest_m, 0.3);  // the draws did put it well off
}

// A third of the furniture moved 0.5–0.8 m and a tenth taken away between
// teach and repeat: δ_t at the goal never gets down to the absolute goal
// threshold, yet the goal is announced at its minimum, where it is.
TEST(TeachRepeatSim, IndoorLabArrivesDespiteMovedFurniture) {
  const sim::World world = LoadWorld("indoor-lab");
  sim::ExperimentOptions options;
  options.start_offset_m = 0.0;
  options.start_yaw_rad = 0.0;
  options.change.cluster_moved_share = 0.3;
  options.change.cluster_removed_share = 0.1;
  options.change.moved_min_m = 0.5;
  options.change.moved_max_m = 0.8;
  engine::Result<sim::TeachRun> taught = sim::Teach(world, kSeed, options);
  ASSERT_TRUE(taught.has_value()) << taught.error().message;
  for (const uint64_t seed : {kSeed + 1, kSeed + 2}) {
    engine::Result<sim::RepeatRun> run = sim::Repeat(
        world, *taught, 0, engine::RepeatDirection::kForward, seed, options);
    ASSERT_TRUE(run.has_value()) << run.error().message;
    Print("indoor-lab forward, furniture moved", taught->map, *run);
    EXPECT_TRUE(run->goal_reached) << "repeat seed " << seed;
    EXPECT_LT(run->goal_error_m, 0.25) << "repeat seed " << seed;
  }
}

// Homing in the open (outdoor-campus, reverse): the goal viewframe's
// landmarks are mostly far, δ_t changes little over the last metre, and
// the goal must still be announced where it is, not short of it. Announced
// at the first "no translation" (as before the minimum rule) it stopped
// 0.27–0.29 m short of it; now 0.08–0.20 m.
TEST(TeachRepeatSim, OutdoorCampusHomesPreciselyToTheOrigin) {
  const sim::World world = LoadWorld("outdoor-campus");
  sim::ExperimentOptions options;
  options.start_offset_m = 0.0;
  options.start_yaw_rad = 0.0;
  engine::Result<sim::TeachRun> taught = sim::Teach(world, kSeed, options);
  ASSERT_TRUE(taught.has_value()) << taught.error().message;
  engine::Result<sim::RepeatRun> run = sim::Repeat(
      world, *taught, 0, engine::RepeatDirection::kReverse, kSeed + 1, options);
  ASSERT_TRUE(run.has_value()) << run.error().message;
  Print("outdoor-campus reverse", taught->map, *run);
  EXPECT_TRUE(run->goal_reached);
  EXPECT_LT(run->goal_error_m, 0.22);
  EXPECT_LE(run->repeat_time_ratio, 1.5);
}

sim::World LoadTuningWorld(const std::string& name) {
  return sim::LoadWorldFile(ltnav::test::SourceDir() +
                            "/tests/data/worlds/tuning/" + name + ".json")
      .value();
}

// Homing in an open park (tune-park, reverse, as `ltnav experiment` runs
// seeds 2 and 3, offset starts): the origin's landmarks are trees 5–20 m
// away, so δ_t is near the level of bearing noise metres from every
// viewframe. An absolute δ_t switched 0.5–3.5 m early and skipped
// viewframes in cascades, and the goal was announced 3.4 and 1.9 m short
// of it; the leg-relative rule and two frames of "no translation" take
// each viewframe where it is.
TEST(TeachRepeatSim, OpenParkHomesToTheOriginNotShortOfIt) {
  const sim::World world = LoadTuningWorld("tune-park");
  for (const uint64_t seed : {2u, 3u}) {
    engine::Result<sim::TeachRun> taught = sim::Teach(world, seed, {});
    ASSERT_TRUE(taught.has_value()) << taught.error().message;
    engine::Result<sim::RepeatRun> run =
        sim::Repeat(world, *taught, 0, engine::RepeatDirection::kReverse,
                    sim::RepeatSeed(seed), {});
    ASSERT_TRUE(run.has_value()) << run.error().message;
    Print("tune-park reverse", taught->map, *run);
    EXPECT_TRUE(run->goal_reached) << "seed " << seed;
    EXPECT_LT(run->goal_error_m, 0.3) << "seed " << seed;
    EXPECT_LT(run->viewframe_error_m, 0.8) << "seed " << seed;
    EXPECT_LT(run->path_error_m, 0.06) << "seed " << seed;
  }
}

// A sparse warehouse (tune-warehouse, forward, seed 1): in the aisles Z∞
// often finds no far set among 25–40 matches. Without a rotation there
// was no direction and the robot crept, searched and was stopped at 3×
// the teach time half-way (progress 0.54); the wheels' yaw standing in
// for the far set keeps it on the route to the goal.
TEST(TeachRepeatSim, SparseWarehouseKeepsTheRouteToTheGoal) {
  const sim::World world = LoadTuningWorld("tune-warehouse");
  engine::Result<sim::TeachRun> taught = sim::Teach(world, kSeed, {});
  ASSERT_TRUE(taught.has_value()) << taught.error().message;
  engine::Result<sim::RepeatRun> run =
      sim::Repeat(world, *taught, 0, engine::RepeatDirection::kForward,
                  sim::RepeatSeed(kSeed), {});
  ASSERT_TRUE(run.has_value()) << run.error().message;
  Print("tune-warehouse forward", taught->map, *run);
  EXPECT_TRUE(run->goal_reached);
  EXPECT_GT(run->progress, 0.95);
  EXPECT_EQ(run->lost_frames, 0);
}

// Narrow passages (tune-doorways, forward, seed 1): in the 1.0 m passages
// the walls are 0.5 m away, their look changes every few centimetres, the
// viewframes come every few centimetres and Z∞ mostly sees no translation
// against the target (10–20 matches). Without a direction there the robot
// crawled, searched and was stopped at 3× the teach time short of the goal;
// the direction to the viewframes ahead keeps it on the route.
TEST(TeachRepeatSim, NarrowPassagesKeepTheRouteToTheGoal) {
  const sim::World world = LoadTuningWorld("tune-doorways");
  engine::Result<sim::TeachRun> taught = sim::Teach(world, kSeed, {});
  ASSERT_TRUE(taught.has_value()) << taught.error().message;
  engine::Result<sim::RepeatRun> run =
      sim::Repeat(world, *taught, 0, engine::RepeatDirection::kForward,
                  sim::RepeatSeed(kSeed), {});
  ASSERT_TRUE(run.has_value()) << run.error().message;
  Print("tune-doorways forward", taught->map, *run);
  EXPECT_TRUE(run->goal_reached);
  EXPECT_GT(run->progress, 0.95);
  EXPECT_LT(run->path_error_m, 0.05);
}

// The Teacher's route frame over a whole teach with the defaults (each link
// refined as ground motion, see teacher.h), yaw against the simulator's
// truth at every viewframe, seed 1. Chaining Z∞'s 3-D rotation from
// viewframe to viewframe (ground_motion false, as maps were taught before)
// drifts 26° on indoor-lab and fails this; ground motion gives 4.7° there
// and 2.0° on outdoor-campus: the bounds are what it reaches now.
TEST(TeachRepeatSim, RouteFrameDriftStaysBounded) {
  const struct {
    const char* world;
    double bound_deg;
  } cases[] = {{"indoor-lab", 5.0}, {"outdoor-campus", 2.5}};
  for (const auto& c : cases) {
    const sim::World world = LoadWorld(c.world);
    engine::Result<sim::TeachRun> run = sim::Teach(world, kSeed, {});
    ASSERT_TRUE(run.has_value()) << run.error().message;
    const sim::TeachRun& taught = *run;
    std::printf("%s: teach yaw drift %.2f deg over %d viewframes, %.1f m\n",
                c.world, taught.drift_deg, taught.map.viewframe_count(),
                taught.path_length_m);
    EXPECT_LE(taught.drift_deg, c.bound_deg) << c.world;
  }
}

// Within 2° at every viewframe of a whole teach on both shipped worlds,
// with the route frame's yaw averaged over the links to the last four
// viewframes (TeacherOptions::route_link_viewframes 4, not yet the
// default: teacher.h says why). Chaining from the last viewframe (the
// default, route_link_viewframes 1) drifts 2.2° on indoor-lab seed 2 and
// 2.1° on outdoor-campus seed 2 and fails this; the averaged links give
// 1.7° and 1.2° there. Not every seed is within 2° yet: indoor-lab seeds 3
// and 4 reach 3.5° and 2.5° (teacher.h).
TEST(TeachRepeatSim, RouteFrameHoldsWithinTwoDegrees) {
  const struct {
    const char* world;
    uint64_t seed;
  } cases[] = {{"indoor-lab", 1},     {"indoor-lab", 2},
               {"outdoor-campus", 1}, {"outdoor-campus", 2},
               {"outdoor-campus", 3}, {"outdoor-campus", 4}};
  sim::ExperimentOptions options;
  options.teacher.route_link_viewframes = 4;
  for (const auto& c : cases) {
    engine::Result<sim::TeachRun> run =
        sim::Teach(LoadWorld(c.world), c.seed, options);
    ASSERT_TRUE(run.has_value()) << run.error().message;
    const sim::TeachRun& taught = *run;
    std::printf("%s seed %llu: teach yaw drift %.2f deg over %d viewframes\n",
                c.world, static_cast<unsigned long long>(c.seed),
                taught.drift_deg, taught.map.viewframe_count());
    EXPECT_LE(taught.drift_deg, 2.0) << c.world << " seed " << c.seed;
  }
}

// Within 2° at every viewframe of a whole teach on both shipped worlds,
// seeds 1..3, with the sliding-window bundle adjustment of the route frame
// (TeacherOptions::route_window_refinement, route_window.h). Chaining from
// the last viewframe alone (the option off) is taught too and printed, not
// checked: it drifts past 2° on both worlds (4.7° and 2.9° at most over
// these seeds) and fails this.
TEST(TeachRepeatSim, RouteWindowHoldsWithinTwoDegrees) {
  for (const char* name : {"indoor-lab", "outdoor-campus"}) {
    const sim::World world = LoadWorld(name);
    double chained_worst = 0.0;
    for (uint64_t seed = 1; seed <= 3; ++seed) {
      double drift[2] = {0.0, 0.0};
      for (int on = 0; on < 2; ++on) {
        sim::ExperimentOptions options;
        options.teacher.route_window_refinement = on == 1;
        engine::Result<sim::TeachRun> run = sim::Teach(world, seed, options);
        ASSERT_TRUE(run.has_value()) << run.error().message;
        drift[on] = run->drift_deg;
      }
      std::printf(
          "%s seed %llu: teach yaw drift chained %.2f, window %.2f deg\n", name,
          static_cast<unsigned long long>(seed), drift[0], drift[1]);
      chained_worst = std::max(chained_worst, drift[0]);
      EXPECT_LE(drift[1], 2.0) << name << " seed " << seed;
    }
    std::printf("%s: chained at most %.2f deg\n", name, chained_worst);
  }
}

// Where a person walks close past the camera and the descriptors match as
// loosely as real BRISK does (`--change mild`), Z∞ against the viewframe
// fails for a few frames and the frame-to-frame fallback can take a wrong
// rotation that no later viewframe undoes: indoor-lab seeds 3 and 4 turn
// the route frame 9° and 12° at the corner that way. The base's wheels
// (TeacherOptions::use_odometry_yaw) refuse such a rotation and stand in
// for it, so the route frame holds within 2°. The teach without the wheels'
// gate is taught too and printed, not checked.
TEST(TeachRepeatSim, WheelsHoldTheRouteFrameWhenPeopleHideTheScene) {
  const sim::World world = LoadWorld("indoor-lab");
  for (uint64_t seed = 3; seed <= 4; ++seed) {
    double drift[2] = {0.0, 0.0};
    for (int on = 0; on < 2; ++on) {
      sim::ExperimentOptions options;
      options.change = sim::ChangeFor(sim::ChangeLevel::kMild);
      options.teacher.use_odometry_yaw = on == 1;
      engine::Result<sim::TeachRun> run = sim::Teach(world, seed, options);
      ASSERT_TRUE(run.has_value()) << run.error().message;
      drift[on] = run->drift_deg;
    }
    std::printf(
        "indoor-lab mild seed %llu: teach yaw drift vision alone "
        "%.2f, with the wheels' gate %.2f deg\n",
        static_cast<unsigned long long>(seed), drift[0], drift[1]);
    EXPECT_LE(drift[1], 2.0) << "seed " << seed;
  }
}

// Within 2° at every viewframe where tracks rarely outlive two viewframes:
// tune-doorways (a tuning world: offices through 1 m doorways, 5.7
// viewframes per metre), seeds 1 and 2. The route window re-identifies
// by descriptor the landmarks whose tracks broke between its viewframes
// (RouteWindowOptions::reidentify) over 12 viewframes; the window as it
// was before (8 viewframes, shared track ids only, corrections over 3°
// refused) drifted 3.5° and 3.9° here.
TEST(TeachRepeatSim, RouteWindowHoldsWhereTracksAreShort) {
  const sim::World world = LoadTuningWorld("tune-doorways");
  for (uint64_t seed = 1; seed <= 2; ++seed) {
    engine::Result<sim::TeachRun> run = sim::Teach(world, seed, {});
    ASSERT_TRUE(run.has_value()) << run.error().message;
    std::printf(
        "tune-doorways seed %llu: teach yaw drift %.2f deg over %d "
        "viewframes\n",
        static_cast<unsigned long long>(seed), run->drift_deg,
        run->map.viewframe_count());
    EXPECT_LE(run->drift_deg, 2.0) << "seed " << seed;
  }
}

}  // namespace
}  // namespace ltnav
