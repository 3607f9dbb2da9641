// The world's collision geometry: what each generator makes solid, and the
// teach paths of every shipped and test world driven clear of it.

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "drivers/sim/change.h"
#include "drivers/sim/pure_pursuit.h"
#include "drivers/sim/sim_drivers.h"
#include "drivers/sim/simulator.h"
#include "drivers/sim/world.h"
#include "tests/support/source_dir.h"

namespace ltnav::drivers::sim {
namespace {

constexpr double kNoPeople = std::numeric_limits<double>::quiet_NaN();
constexpr double kTall = 10.0;  // a robot taller than everything

World Parse(const std::string& landmarks, const std::string& extra = "") {
  const std::string text =
      R"({"version": 1, "name": "g", "start_pose": {"x_m": 0.5, "y_m": 0.5},
          "landmarks": [)" +
      landmarks + "]" + extra +
      R"(, "teach_paths": [{"name": "p", "waypoints_m": [[0.5, 0.5], [1, 0.5]]}]})";
  engine::Result<World> world = ParseWorld(text);
  EXPECT_TRUE(world.has_value()) << world.error().message;
  return world.value_or(World{});
}

TEST(WorldGeometry, AWallIsASlabBehindItsTexturedFace) {
  // From (0, 0) to (4, 0): the texture faces +y, the wall is y in [-0.1, 0].
  const World w = Parse(
      R"({"type": "wall", "from_m": [0, 0], "to_m": [4, 0], "z_min_m": 1,
          "z_max_m": 2, "density_per_m2": 1})");
  ASSERT_EQ(w.solids.size(), 1u);
  EXPECT_NEAR(Clearance(w, {2.0, 1.0}, kNoPeople, kTall), 1.0, 1e-12);
  EXPECT_NEAR(Clearance(w, {2.0, -0.04}, kNoPeople, kTall), -0.04, 1e-12);
  EXPECT_NEAR(Clearance(w, {2.0, -0.3}, kNoPeople, kTall), 0.2, 1e-12);
  EXPECT_NEAR(Clearance(w, {5.0, 0.0}, kNoPeople, kTall), 1.0, 1e-12);
  // Textured from 1 m up, it still stands on the floor.
  EXPECT_NEAR(Clearance(w, {2.0, 0.5}, kNoPeople, 0.5), 0.5, 1e-12);
}

TEST(WorldGeometry, FurnitureIsSolidWhetherOrNotItOccludesUnlessItHangsAbove) {
  const World w = Parse(
      R"({"type": "cluster", "center_m": [3, 3, 0.4], "half_x_m": 0.5,
          "half_y_m": 0.25, "half_z_m": 0.4, "count": 10},
         {"type": "cluster", "center_m": [8, 3, 1.5], "half_x_m": 0.5,
          "half_y_m": 0.5, "half_z_m": 0.2, "count": 10, "occludes": true})");
  EXPECT_TRUE(w.obstacles.size() == 1u);  // only the second occludes
  ASSERT_EQ(w.solids.size(), 2u);
  EXPECT_NEAR(Clearance(w, {3.0, 2.0}, kNoPeople, 0.7), 0.75, 1e-12);
  EXPECT_LT(Clearance(w, {3.0, 3.0}, kNoPeople, 0.7), 0.0);
  // The box from 1.3 m up: a 0.7 m robot passes beneath, a 2 m one not.
  EXPECT_GT(Clearance(w, {8.0, 3.0}, kNoPeople, 0.7), 4.0);
  EXPECT_LT(Clearance(w, {8.0, 3.0}, kNoPeople, 2.0), 0.0);
}

TEST(WorldGeometry, TreesFacadesAndObstaclesAreSolidPointsAndHorizonNot) {
  const World w = Parse(
      R"({"type": "tree", "position_m": [5, 5], "count": 8,
          "trunk_radius_m": 0.3},
         {"type": "facade", "footprint_m": [[10, 0], [12, 0], [12, 2], [10, 2]],
          "height_m": 5, "density_per_m2": 0.1, "occludes": false},
         {"type": "points", "points": [{"position_m": [0.5, 2, 0.2]}]},
         {"type": "horizon", "count": 5})",
      R"(, "obstacles": [{"footprint_m": [[0, 10], [1, 10], [1, 11]],
                         "height_m": 0.3}])");
  // Trunk: a disc of 0.3 m; the crown from 2.5 m up is out of reach.
  EXPECT_NEAR(Clearance(w, {5.0, 4.0}, kNoPeople, 0.7), 0.7, 1e-12);
  EXPECT_NEAR(Clearance(w, {5.0, 3.2}, kNoPeople, 0.7), 1.5, 1e-12);
  EXPECT_NEAR(Clearance(w, {5.0, 3.2}, kNoPeople, kTall), -0.2, 1e-12);
  EXPECT_NEAR(Clearance(w, {11.0, -1.0}, kNoPeople, 0.7), 1.0, 1e-12);
  EXPECT_LT(Clearance(w, {0.7, 10.1}, kNoPeople, 0.7), 0.0);
  EXPECT_GT(Clearance(w, {0.5, 2.0}, kNoPeople, 0.7), 1.0);
}

TEST(WorldGeometry, PeopleAreDiscsWhereTheyAreAtTheTime) {
  const World w = Parse(
      R"({"type": "horizon", "count": 5})",
      R"(, "moving_objects": [{"path_m": [[0, 5], [10, 5]], "speed_mps": 1,
                              "loop": false, "radius_m": 0.3}])");
  EXPECT_NEAR(Clearance(w, {2.0, 6.0}, 2.0, 0.7), 0.7, 1e-12);
  EXPECT_NEAR(Clearance(w, {2.0, 6.0}, 6.0, 0.7), std::hypot(4.0, 1.0) - 0.3,
              1e-12);
  EXPECT_TRUE(std::isinf(Clearance(w, {2.0, 6.0}, kNoPeople, 0.7)));
}

TEST(WorldGeometry, AStartInsideAWallIsAnError) {
  const engine::Result<World> w = ParseWorld(
      R"({"version": 1, "name": "g", "start_pose": {"x_m": 2, "y_m": -0.05},
          "landmarks": [{"type": "wall", "from_m": [0, 0], "to_m": [4, 0],
                         "z_max_m": 2, "density_per_m2": 1}],
          "teach_paths": [{"name": "p", "waypoints_m": [[1, 1], [2, 1]]}]})");
  ASSERT_FALSE(w.has_value());
  EXPECT_EQ(w.error().pointer, "/start_pose");
  EXPECT_NE(w.error().message.find("/landmarks/0"), std::string::npos)
      << w.error().message;
}

TEST(WorldGeometry, MovedFurnitureTakesItsSolidAlongAndRemovedFurnitureNone) {
  const World w = Parse(
      R"({"type": "cluster", "center_m": [3, 3, 0.4], "half_x_m": 0.5,
          "half_y_m": 0.25, "half_z_m": 0.4, "count": 10, "occludes": true},
         {"type": "wall", "from_m": [0, 0], "to_m": [4, 0], "z_max_m": 2,
          "density_per_m2": 1})");
  ChangeOptions moved;
  moved.cluster_moved_share = 1.0;
  const World m = ChangedWorld(w, moved, /*seed=*/3);
  ASSERT_EQ(m.solids.size(), 2u);
  ASSERT_EQ(m.obstacles.size(), 1u);
  const Eigen::Vector2d by = m.obstacles[0].min_m - w.obstacles[0].min_m;
  EXPECT_GT(by.norm(), 0.1);
  EXPECT_NEAR((m.solids[0].min_m - w.solids[0].min_m - by).norm(), 0.0, 1e-12);
  EXPECT_NEAR((m.solids[1].min_m - w.solids[1].min_m).norm(), 0.0, 1e-12);

  ChangeOptions removed;
  removed.cluster_removed_share = 1.0;
  const World r = ChangedWorld(w, removed, /*seed=*/3);
  ASSERT_EQ(r.solids.size(), 1u);  // the wall's
  EXPECT_GT(Clearance(r, {3.0, 3.0}, kNoPeople, 0.7), 2.0);
}

// Every world a teach is driven in: the shipped ones and the test sets.
std::vector<std::string> AllWorldFiles() {
  std::vector<std::string> files;
  for (const char* dir : {"/drivers/sim/worlds", "/tests/data/worlds"}) {
    for (const auto& entry : std::filesystem::recursive_directory_iterator(
             ltnav::test::SourceDir() + dir)) {
      if (entry.path().extension() == ".json")
        files.push_back(entry.path().string());
    }
  }
  std::sort(files.begin(), files.end());
  return files;
}

// Every teach path, driven by the scripted operator as the experiment
// drives it (pure pursuit cuts corners), keeps the robot's disc clear of
// the static geometry: a teach that bumps a wall would teach a route no
// real robot can drive. People are left out: when they meet the robot
// depends on the run's timetable (the experiment counts those contacts).
TEST(WorldGeometry, EveryTeachPathIsDrivenClearOfTheGeometry) {
  const std::vector<std::string> files = AllWorldFiles();
  ASSERT_GE(files.size(), 3u);
  for (const std::string& file : files) {
    engine::Result<World> loaded = LoadWorldFile(file);
    ASSERT_TRUE(loaded.has_value()) << loaded.error().message;
    World world = std::move(loaded).value();
    world.moving_objects.clear();
    for (const TeachPath& path : world.teach_paths) {
      World at_start = world;
      at_start.world_from_start = {path.waypoints_m[0].x(),
                                   path.waypoints_m[0].y(),
                                   world.world_from_start.yaw_rad};
      const SimulatorOptions options;
      Simulator sim(at_start, options, /*seed=*/1);
      SimBase base(sim);
      PurePursuitOperator op(path);
      double least_gap = 1e9;
      Eigen::Vector2d where = Eigen::Vector2d::Zero();
      while (!op.done() &&
             sim.now().time_since_epoch() < std::chrono::seconds(900)) {
        const PlanarPose pose = sim.robot().world_from_body();
        ASSERT_TRUE(base.Send(op.Command(pose)).has_value());
        sim.AdvanceTo(sim.now() + std::chrono::milliseconds(200));
        const Eigen::Vector2d p(sim.robot().world_from_body().x_m,
                                sim.robot().world_from_body().y_m);
        const double gap =
            Clearance(world, p, kNoPeople, options.robot.height_m) -
            options.robot.radius_m;
        if (gap < least_gap) {
          least_gap = gap;
          where = p;
        }
      }
      EXPECT_TRUE(op.done()) << file << " " << path.name;
      EXPECT_EQ(sim.robot().contacts(), 0u)
          << file << " " << path.name << ": closest " << least_gap << " m at ("
          << where.x() << ", " << where.y() << ")";
      EXPECT_GT(least_gap, 0.0) << file << " " << path.name;
    }
  }
}

}  // namespace
}  // namespace ltnav::drivers::sim
