// Teach and repeat end to end in the simulator (issue 6): the scripted
// operator drives the world's teach path once, the Teacher learns it, then a
// fresh robot at the start pose repeats it with the Repeater alone. Ground
// truth (FrameTruth) is read only to score the run: viewframe error and path
// error as in paper §VI-A.

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "drivers/sim/pure_pursuit.h"
#include "drivers/sim/sim_drivers.h"
#include "drivers/sim/simulator.h"
#include "drivers/sim/world.h"
#include "engine/teach_repeat/repeater.h"
#include "engine/teach_repeat/teacher.h"

namespace ltnav {
namespace {

namespace sim = drivers::sim;

constexpr uint64_t kSeed = 1;
constexpr engine::Duration kFrameTimeout = std::chrono::seconds(1);
// Generous bounds: this test proves the loop closes; the experiment measures.
constexpr double kGoalTolM = 0.5;
constexpr double kPathErrorBoundM = 0.3;

std::string WorldsDir() {
  return std::string(LTNAV_SOURCE_DIR) + "/drivers/sim/worlds";
}

// The route frame is the body frame at the first teach frame.
struct RouteFrame {
  drivers::PlanarPose world_from_route;
  Eigen::Vector3d InRoute(const drivers::PlanarPose& p) const {
    const double dx = p.x_m - world_from_route.x_m;
    const double dy = p.y_m - world_from_route.y_m;
    const double c = std::cos(world_from_route.yaw_rad);
    const double s = std::sin(world_from_route.yaw_rad);
    return {c * dx + s * dy, -s * dx + c * dy, 0.0};
  }
};

double DistanceToPolyline(const Eigen::Vector2d& p,
                          const std::vector<Eigen::Vector2d>& line) {
  double best = (p - line.front()).norm();
  for (size_t i = 1; i < line.size(); ++i) {
    const Eigen::Vector2d a = line[i - 1];
    const Eigen::Vector2d ab = line[i] - a;
    const double len2 = ab.squaredNorm();
    const double u =
        len2 > 0.0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    best = std::min(best, (p - (a + u * ab)).norm());
  }
  return best;
}

Eigen::Vector2d Xy(const drivers::PlanarPose& p) { return {p.x_m, p.y_m}; }

sim::World LoadWorld(const std::string& name) {
  return sim::LoadWorldFile(sim::FindWorldFile(name, {WorldsDir()}).value())
      .value();
}

struct Taught {
  engine::LtMap map;
  RouteFrame route;
  std::vector<Eigen::Vector2d> path;  // true positions, world frame
  drivers::PlanarPose end;            // true pose at the last frame
  double duration_s = 0.0;
};

// The scripted operator drives the world's first teach path.
Taught Teach(const sim::World& world, uint64_t seed) {
  const sim::TeachPath* path = world.FindTeachPath("").value();
  sim::Simulator simulator(world, sim::SimulatorOptions{}, seed);
  sim::SimCamera camera(simulator);
  sim::SimBase base(simulator);
  sim::PurePursuitOperator op(*path);
  engine::Teacher teacher =
      engine::Teacher::Create(engine::TeacherOptions{}, seed).value();
  std::vector<Eigen::Vector2d> taught;
  RouteFrame route;
  drivers::PlanarPose last;
  const engine::Duration limit = std::chrono::seconds(300);
  while (!op.done() && simulator.now().time_since_epoch() < limit) {
    engine::Result<engine::Observation> o = camera.Next(kFrameTimeout);
    EXPECT_TRUE(o.has_value()) << o.error().message;
    const sim::FrameTruth& truth = camera.last_truth();
    if (taught.empty()) route.world_from_route = truth.world_from_body;
    taught.push_back(Xy(truth.world_from_body));
    last = truth.world_from_body;
    EXPECT_TRUE(teacher.Observe(*o, route.InRoute(truth.world_from_body)));
    EXPECT_TRUE(base.Send(op.Command(truth.world_from_body)));
  }
  EXPECT_TRUE(op.done());
  engine::Result<engine::LtMap> map = teacher.Finish();
  EXPECT_TRUE(map.has_value()) << map.error().message;
  return {std::move(map).value(), route, taught, last,
          engine::ToSeconds(simulator.now().time_since_epoch())};
}

struct Repeated {
  bool goal_reached = false;
  double goal_error_m = 0.0;
  double viewframe_error_m = 0.0;  // mean over switches (§VI-A)
  double path_error_m = 0.0;       // mean distance to the taught path
  int switches = 0;
  int lost_ticks = 0;  // lost or searching
  bool searched = false;
  bool gave_up = false;
  double duration_s = 0.0;
};

// A fresh robot at `start` repeats `map` with the Repeater alone.
Repeated Repeat(const sim::World& world, const Taught& taught,
                const engine::LtMap& map, engine::RepeatDirection direction,
                const drivers::PlanarPose& start, uint64_t seed) {
  sim::World placed = world;
  placed.world_from_start = start;
  sim::Simulator simulator(placed, sim::SimulatorOptions{}, seed);
  sim::SimCamera camera(simulator);
  sim::SimBase base(simulator);
  engine::RepeaterOptions options;
  options.direction = direction;
  engine::Repeater repeater =
      engine::Repeater::Create(map, options, seed).value();
  Repeated r;
  double path_error_sum_m = 0.0;
  double viewframe_error_sum_m = 0.0;
  int frames = 0;
  const engine::Duration limit = engine::FromSeconds(3.0 * taught.duration_s);
  while (!repeater.finished() &&
         simulator.now().time_since_epoch() < limit) {
    engine::Result<engine::Observation> o = camera.Next(kFrameTimeout);
    EXPECT_TRUE(o.has_value()) << o.error().message;
    if (!o) break;
    const drivers::PlanarPose pose = camera.last_truth().world_from_body;
    path_error_sum_m += DistanceToPolyline(Xy(pose), taught.path);
    ++frames;
    engine::Result<engine::RepeatTelemetry> t = repeater.Step(*o);
    EXPECT_TRUE(t.has_value()) << t.error().message;
    if (!t) break;
    r.lost_ticks += t->mode == engine::RepeatMode::kLost ||
                            t->mode == engine::RepeatMode::kSearching
                        ? 1
                        : 0;
    r.searched = r.searched || t->searching;
    r.gave_up = t->mode == engine::RepeatMode::kGaveUp;
    if (t->switched_from >= 0) {
      const engine::Viewframe& v = map.viewframe(t->switched_from);
      viewframe_error_sum_m +=
          (taught.route.InRoute(pose) - v.position_in_route).norm();
      ++r.switches;
    }
    EXPECT_TRUE(base.Send({t->command.linear_mps, t->command.angular_radps}));
  }
  const int goal = direction == engine::RepeatDirection::kForward
                       ? map.viewframe_count() - 1
                       : 0;
  r.goal_reached = repeater.goal_reached();
  r.goal_error_m = (taught.route.InRoute(simulator.robot().world_from_body()) -
                    map.viewframe(goal).position_in_route)
                       .norm();
  r.path_error_m = frames > 0 ? path_error_sum_m / frames : 0.0;
  r.viewframe_error_m =
      r.switches > 0 ? viewframe_error_sum_m / r.switches : 0.0;
  r.duration_s = engine::ToSeconds(simulator.now().time_since_epoch());
  return r;
}

void Print(const char* what, const engine::LtMap& map, const Repeated& r) {
  std::printf(
      "%s: %d viewframes, %lld landmarks, %lld bytes; repeat %.1f s (%d "
      "lost ticks); goal %s, goal error %.3f m, viewframe error %.3f m (%d "
      "switches), path error %.3f m\n",
      what, map.viewframe_count(),
      static_cast<long long>(map.Memory().landmark_count),
      static_cast<long long>(map.Memory().total_bytes()), r.duration_s,
      r.lost_ticks, r.goal_reached ? "reached" : "NOT reached", r.goal_error_m,
      r.viewframe_error_m, r.switches, r.path_error_m);
}

TEST(TeachRepeatSim, IndoorLabForwardReachesTheGoal) {
  const sim::World world = LoadWorld("indoor-lab");
  const Taught taught = Teach(world, kSeed);

  const Repeated r =
      Repeat(world, taught, taught.map, engine::RepeatDirection::kForward,
             world.world_from_start, kSeed + 1);

  Print("indoor-lab forward", taught.map, r);
  EXPECT_TRUE(r.goal_reached);
  EXPECT_LT(r.goal_error_m, kGoalTolM);
  EXPECT_LT(r.path_error_m, kPathErrorBoundM);
}

TEST(TeachRepeatSim, IndoorLabReverseHomesToTheOrigin) {
  const sim::World world = LoadWorld("indoor-lab");
  const Taught taught = Teach(world, kSeed);

  // From where teaching ended, facing the way it was driven.
  const Repeated r =
      Repeat(world, taught, taught.map, engine::RepeatDirection::kReverse,
             taught.end, kSeed + 1);

  Print("indoor-lab reverse", taught.map, r);
  EXPECT_TRUE(r.goal_reached);
  EXPECT_LT(r.goal_error_m, kGoalTolM);
  EXPECT_LT(r.path_error_m, kPathErrorBoundM);
}

// The paper's Tables I–II over seeds and trim levels (issue 6). An
// experiment, not a CI test: run with --gtest_also_run_disabled_tests;
// LTNAV_SEEDS (default 10) sets the number of seeds.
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
  for (int seed = 1; seed <= seeds; ++seed) {
    const Taught taught = Teach(world, static_cast<uint64_t>(seed));
    const int64_t full = taught.map.Memory().total_bytes();
    for (int trim = 0; trim < kTrims; ++trim) {
      engine::LtMap map = taught.map;
      if (trim >= map.height()) continue;
      ASSERT_TRUE(map.PruneLevels(trim));
      const drivers::PlanarPose start =
          direction == engine::RepeatDirection::kForward
              ? world.world_from_start
              : taught.end;
      const Repeated r =
          Repeat(world, taught, map, direction, start, seed + 100);
      Row& row = rows[trim];
      row.height += map.height();
      row.viewframes += map.viewframe_count();
      row.landmarks += static_cast<int>(map.Memory().landmark_count);
      row.memory_pct += 100.0 * map.Memory().total_bytes() / full;
      row.vf_err += r.viewframe_error_m;
      row.path_err += r.path_error_m;
      row.reached += r.goal_reached && r.goal_error_m < kGoalTolM ? 1 : 0;
      row.searched += r.searched ? 1 : 0;
      row.gave_up += r.gave_up ? 1 : 0;
      ++row.runs;
    }
  }
  std::printf("%s %s, %d seeds (means over seeds)\n", world_name,
              direction == engine::RepeatDirection::kForward ? "forward"
                                                             : "reverse",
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
