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

TEST(TeachRepeatSim, IndoorLabForwardReachesTheGoal) {
  const sim::World world =
      sim::LoadWorldFile(
          sim::FindWorldFile("indoor-lab", {WorldsDir()}).value())
          .value();
  const sim::TeachPath* path = world.FindTeachPath("").value();

  // Teach.
  sim::Simulator teach_sim(world, sim::SimulatorOptions{}, kSeed);
  sim::SimCamera teach_camera(teach_sim);
  sim::SimBase teach_base(teach_sim);
  sim::PurePursuitOperator op(*path);
  engine::Result<engine::Teacher> teacher =
      engine::Teacher::Create(engine::TeacherOptions{}, kSeed);
  ASSERT_TRUE(teacher.has_value()) << teacher.error().message;
  std::vector<Eigen::Vector2d> taught;
  RouteFrame route;
  const engine::Duration teach_limit = std::chrono::seconds(300);
  while (!op.done() && teach_sim.now().time_since_epoch() < teach_limit) {
    engine::Result<engine::Observation> o = teach_camera.Next(kFrameTimeout);
    ASSERT_TRUE(o.has_value()) << o.error().message;
    const sim::FrameTruth& truth = teach_camera.last_truth();
    if (taught.empty()) route.world_from_route = truth.world_from_body;
    taught.push_back(Xy(truth.world_from_body));
    ASSERT_TRUE(teacher->Observe(*o, route.InRoute(truth.world_from_body)));
    ASSERT_TRUE(teach_base.Send(op.Command(truth.world_from_body)));
  }
  ASSERT_TRUE(op.done());
  engine::Result<engine::LtMap> map = teacher->Finish();
  ASSERT_TRUE(map.has_value()) << map.error().message;
  const double teach_s = engine::ToSeconds(teach_sim.now().time_since_epoch());

  // Repeat from the start pose with a fresh robot.
  sim::Simulator repeat_sim(world, sim::SimulatorOptions{}, kSeed + 1);
  sim::SimCamera camera(repeat_sim);
  sim::SimBase base(repeat_sim);
  engine::Result<engine::Repeater> repeater =
      engine::Repeater::Create(*map, engine::RepeaterOptions{}, kSeed);
  ASSERT_TRUE(repeater.has_value()) << repeater.error().message;
  double path_error_sum_m = 0.0;
  int frames = 0;
  std::vector<double> viewframe_errors_m;
  int lost_ticks = 0;
  const engine::Duration repeat_limit = engine::FromSeconds(3.0 * teach_s);
  while (!repeater->goal_reached() &&
         repeat_sim.now().time_since_epoch() < repeat_limit) {
    engine::Result<engine::Observation> o = camera.Next(kFrameTimeout);
    ASSERT_TRUE(o.has_value()) << o.error().message;
    const drivers::PlanarPose pose = camera.last_truth().world_from_body;
    path_error_sum_m += DistanceToPolyline(Xy(pose), taught);
    ++frames;
    engine::Result<engine::RepeatTelemetry> t = repeater->Step(*o);
    ASSERT_TRUE(t.has_value()) << t.error().message;
    lost_ticks += t->mode == engine::RepeatMode::kLost ? 1 : 0;
    if (t->switched_from >= 0) {
      const engine::Viewframe& v = map->viewframe(t->switched_from);
      viewframe_errors_m.push_back(
          (route.InRoute(pose) - v.position_in_route).norm());
    }
    ASSERT_TRUE(base.Send({t->command.linear_mps, t->command.angular_radps}));
  }
  const drivers::PlanarPose end = repeat_sim.robot().world_from_body();
  const double goal_error_m =
      (route.InRoute(end) -
       map->viewframe(map->viewframe_count() - 1).position_in_route)
          .norm();
  const double path_error_m = frames > 0 ? path_error_sum_m / frames : 0.0;
  double viewframe_error_m = 0.0;
  for (double e : viewframe_errors_m) viewframe_error_m += e;
  if (!viewframe_errors_m.empty())
    viewframe_error_m /= viewframe_errors_m.size();
  std::printf(
      "indoor-lab forward: %d viewframes, %lld landmarks, %lld bytes; "
      "teach %.1f s, repeat %.1f s (%d frames, %d lost); goal %s, "
      "goal error %.3f m, viewframe error %.3f m (%zu switches), "
      "path error %.3f m\n",
      map->viewframe_count(),
      static_cast<long long>(map->Memory().landmark_count),
      static_cast<long long>(map->Memory().total_bytes()), teach_s,
      engine::ToSeconds(repeat_sim.now().time_since_epoch()), frames,
      lost_ticks, repeater->goal_reached() ? "reached" : "NOT reached",
      goal_error_m, viewframe_error_m, viewframe_errors_m.size(), path_error_m);

  EXPECT_TRUE(repeater->goal_reached());
  EXPECT_LT(goal_error_m, kGoalTolM);
  EXPECT_LT(path_error_m, kPathErrorBoundM);
}

}  // namespace
}  // namespace ltnav
