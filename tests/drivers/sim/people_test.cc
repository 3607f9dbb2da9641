// People who give way to the robot (drivers/sim/people.h) and the scripted
// teach operator's recovery from a block (drivers/sim/pure_pursuit.h), in
// the simulator's physics without the navigation engine.

#include "drivers/sim/people.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <numbers>
#include <string>

#include "drivers/sim/pure_pursuit.h"
#include "drivers/sim/simulator.h"
#include "drivers/sim/world.h"

namespace ltnav::drivers::sim {
namespace {

using std::chrono::milliseconds;

// A corridor along +x from 0 to 8 m, `width` wide (walls face inwards), one
// teach path along its middle from x = 1 to `goal_x`, and `people`.
World Corridor(double width, double goal_x, const std::string& people) {
  const std::string w = std::to_string(width);
  const std::string mid = std::to_string(width / 2.0);
  const std::string text =
      R"({
    "version": 1, "name": "corridor", "seed": 1,
    "start_pose": {"x_m": 1, "y_m": )" +
      mid +
      R"(, "yaw_deg": 0},
    "landmarks": [
      {"type": "wall", "from_m": [0, 0], "to_m": [8, 0], "z_max_m": 2, "density_per_m2": 1},
      {"type": "wall", "from_m": [8, 0], "to_m": [8, )" +
      w + R"(], "z_max_m": 2, "density_per_m2": 1},
      {"type": "wall", "from_m": [8, )" +
      w + R"(], "to_m": [0, )" + w +
      R"(], "z_max_m": 2, "density_per_m2": 1},
      {"type": "wall", "from_m": [0, )" +
      w + R"(], "to_m": [0, 0], "z_max_m": 2, "density_per_m2": 1}
    ],
    "moving_objects": [)" +
      people +
      R"(],
    "teach_paths": [{"name": "p", "waypoints_m": [[1, )" +
      mid + "], [" + std::to_string(goal_x) + ", " + mid +
      R"(]]}]
  })";
  return ParseWorld(text).value();
}

double GapToRobot(const Simulator& sim, const Eigen::Vector2d& person) {
  const PlanarPose& body = sim.robot().world_from_body();
  return (person - Eigen::Vector2d(body.x_m, body.y_m)).norm() -
         sim.world().moving_objects[0].radius_m - sim.options().robot.radius_m;
}

// A person walking down a 2 m corridor meets the robot driving up it: the
// person stops, steps aside, lets it pass and goes back onto its path; the
// two never touch. Walking its timetable instead, the person walks into the
// robot.
TEST(People, APersonMeetingTheRobotInACorridorGivesWay) {
  const World world = Corridor(
      2.0, 7.0,
      R"({"path_m": [[7.5, 1], [0.5, 1]], "speed_mps": 0.9, "loop": false})");
  for (const bool give_way : {true, false}) {
    SCOPED_TRACE(give_way ? "giving way" : "timetable");
    SimulatorOptions options;
    options.people.give_way = give_way;
    Simulator sim(world, options, /*seed=*/3);
    double min_gap = 1e9;
    double max_aside = 0.0;
    bool gave_way = false;
    bool passed = false;
    double back_on_path = 1e9;  // off its path once past and 2 m away
    while (sim.now() < engine::Timestamp(std::chrono::seconds(20))) {
      if (sim.robot().world_from_body().x_m < 6.0)
        sim.robot().Command({0.3, 0.0}, sim.now());
      sim.AdvanceTo(sim.now() + milliseconds(10));
      const Eigen::Vector2d p = sim.people().positions()[0];
      min_gap = std::min(min_gap, GapToRobot(sim, p));
      max_aside = std::max(max_aside, std::abs(p.y() - 1.0));
      gave_way = gave_way || sim.people().giving_way(0);
      passed = passed || p.x() < sim.robot().world_from_body().x_m;
      if (passed && GapToRobot(sim, p) > 2.0)
        back_on_path = std::min(back_on_path, std::abs(p.y() - 1.0));
    }
    if (give_way) {
      EXPECT_TRUE(gave_way);
      EXPECT_EQ(sim.robot().contacts(), 0u);
      EXPECT_GE(min_gap, 0.0);
      EXPECT_TRUE(passed);
      // Aside far enough to pass (the two discs and the lane's margin),
      // within the corridor, then back on its path.
      EXPECT_GT(max_aside, 0.5);
      EXPECT_LE(max_aside, 1.0 - 0.25 + 1e-9);
      EXPECT_LT(back_on_path, 0.01);
      EXPECT_GT(sim.robot().world_from_body().x_m, 5.9);
    } else {
      EXPECT_FALSE(gave_way);
      EXPECT_GE(sim.robot().contacts(), 1u);
      EXPECT_LT(min_gap, -0.01);  // pressed into the robot
      EXPECT_EQ(max_aside, 0.0);
    }
  }
}

// A person walking down the corridor ahead of the robot, the way it drives,
// does not see the robot behind and walks on at its own pace: it neither
// stops nor steps aside, and draws away (0.9 against 0.3 m/s).
TEST(People, APersonWalkingAheadTheSameWayWalksOn) {
  const World world = Corridor(
      2.0, 7.0,
      R"({"path_m": [[1.8, 1], [7.8, 1]], "speed_mps": 0.9, "loop": false})");
  Simulator sim(world, SimulatorOptions{}, /*seed=*/3);
  bool gave_way = false;
  double max_aside = 0.0;
  while (sim.now() < engine::Timestamp(std::chrono::seconds(5))) {
    sim.robot().Command({0.3, 0.0}, sim.now());
    sim.AdvanceTo(sim.now() + milliseconds(10));
    const Eigen::Vector2d p = sim.people().positions()[0];
    gave_way = gave_way || sim.people().giving_way(0);
    max_aside = std::max(max_aside, std::abs(p.y() - 1.0));
  }
  EXPECT_FALSE(gave_way);
  EXPECT_EQ(max_aside, 0.0);
  EXPECT_EQ(sim.robot().contacts(), 0u);
  EXPECT_GT(sim.people().positions()[0].x() - sim.robot().world_from_body().x_m,
            2.5);
}

// In a passage too narrow to pass, a person stops short of the robot,
// holds the passage and, after patience_s, steps back along its path; it
// never touches the robot nor passes through it.
TEST(People, APersonInANarrowPassageHoldsItWithoutTouchingTheRobot) {
  const World world =
      Corridor(1.0, 7.0,
               R"({"path_m": [[7.5, 0.5], [0.5, 0.5]], "speed_mps": 0.9,
          "loop": false})");
  Simulator sim(world, SimulatorOptions{}, /*seed=*/4);
  sim.robot().Command({0.0, 0.0}, sim.now());  // stands at x = 1
  sim.AdvanceTo(sim.now() + std::chrono::seconds(4));
  double min_gap = 1e9;
  double stopped_x = 1e9;  // nearest it came
  double back_x = -1e9;    // furthest back once it had come that near
  bool turned_back = false;
  for (int step = 0; step < 2000; ++step) {  // 20 s
    sim.AdvanceTo(sim.now() + milliseconds(10));
    const Eigen::Vector2d p = sim.people().positions()[0];
    min_gap = std::min(min_gap, GapToRobot(sim, p));
    if (p.x() < stopped_x) {
      stopped_x = p.x();
      back_x = p.x();
    }
    back_x = std::max(back_x, p.x());
    turned_back = turned_back || back_x > stopped_x + 1e-3;
  }
  EXPECT_EQ(sim.robot().contacts(), 0u);
  EXPECT_GE(min_gap, 0.0);
  // Never past the robot: it stopped about clearance_m short (1 m between
  // the discs) and stepped back.
  EXPECT_GT(stopped_x, 1.0 + 0.5 + 0.9);
  EXPECT_TRUE(turned_back);
}

// A room 12 m × 3 m whose middle (x 3..8) is a 1 m passage (y 1..2),
// `people` walking in it.
World RoomWithAPassage(const std::string& people) {
  const std::string text =
      R"({
    "version": 1, "name": "passage", "seed": 1,
    "start_pose": {"x_m": 3.6, "y_m": 1.5, "yaw_deg": 0},
    "landmarks": [
      {"type": "wall", "from_m": [0, 0], "to_m": [12, 0], "z_max_m": 2, "density_per_m2": 1},
      {"type": "wall", "from_m": [12, 0], "to_m": [12, 3], "z_max_m": 2, "density_per_m2": 1},
      {"type": "wall", "from_m": [12, 3], "to_m": [0, 3], "z_max_m": 2, "density_per_m2": 1},
      {"type": "wall", "from_m": [0, 3], "to_m": [0, 0], "z_max_m": 2, "density_per_m2": 1}
    ],
    "obstacles": [
      {"footprint_m": [[3, 0], [8, 0], [8, 1], [3, 1]], "height_m": 2},
      {"footprint_m": [[3, 2], [8, 2], [8, 3], [3, 3]], "height_m": 2}
    ],
    "moving_objects": [)" +
      people +
      R"(],
    "teach_paths": [{"name": "p", "waypoints_m": [[3.6, 1.5], [10.5, 1.5]]}]
  })";
  return ParseWorld(text).value();
}

// A person coming down a 1 m passage meets the robot standing in it and
// cannot pass: it holds its ground for patience_s, then backs out of the
// passage, steps aside where the room opens, and waits there; the robot,
// which waited, drives through and past it without touching it, and the
// person walks on through the passage behind it.
TEST(People, APersonWhoCannotPassBacksOutOfThePassageAndLetsTheRobotThrough) {
  const World world = RoomWithAPassage(
      R"({"path_m": [[11.5, 1.5], [0.5, 1.5]], "speed_mps": 0.9, "loop": false})");
  SimulatorOptions options;
  Simulator sim(world, options, /*seed=*/6);
  double stopped_x = 1e9;     // where it held its ground (nearest the robot)
  double backed_out_x = 0.0;  // furthest back after that
  double max_aside = 0.0;     // off its path while the robot came through
  bool passed = false;        // the robot went past it
  double walked_on_x = 1e9;   // where it got to once the robot was past
  while (sim.now() < engine::Timestamp(std::chrono::seconds(60))) {
    const double t_s = engine::ToSeconds(sim.now().time_since_epoch());
    const PlanarPose& body = sim.robot().world_from_body();
    // The robot waits 16 s in the passage, then drives out of it.
    const bool drive = t_s >= 16.0 && body.x_m < 10.5;
    sim.robot().Command({drive ? 0.3 : 0.0, 0.0}, sim.now());
    sim.AdvanceTo(sim.now() + milliseconds(10));
    const Eigen::Vector2d p = sim.people().positions()[0];
    if (t_s < 16.0) stopped_x = std::min(stopped_x, p.x());
    if (t_s >= 10.0 && !passed) backed_out_x = std::max(backed_out_x, p.x());
    if (!passed) max_aside = std::max(max_aside, std::abs(p.y() - 1.5));
    passed = passed || p.x() < sim.robot().world_from_body().x_m;
    if (passed) walked_on_x = std::min(walked_on_x, p.x());
  }
  EXPECT_EQ(sim.robot().contacts(), 0u);
  EXPECT_GT(stopped_x, 3.6 + 0.5 + 0.9);  // about a metre short of the robot
  EXPECT_GT(backed_out_x, 8.0 + 0.25);    // out of the passage
  EXPECT_GT(max_aside, 0.65);             // out of the robot's lane
  EXPECT_TRUE(passed);
  EXPECT_GT(sim.robot().world_from_body().x_m, 10.4);
  EXPECT_LT(walked_on_x, 3.0);  // through the passage behind the robot
}

// A person at the end of its path (it turns back west there) finds the
// robot standing in its way at 45° to it, the person itself in the robot's
// lane: it steps out of the robot's lane, across the robot's heading. (Across
// its own way, away from the robot, as far as max_side_step_m, it would stay
// in the robot's lane, and the two would hold each other up for good.)
TEST(People, APersonAtItsPathsEndStepsOutOfTheRobotsLane) {
  const World world = ParseWorld(R"({
    "version": 1, "name": "room", "seed": 1,
    "start_pose": {"x_m": 1, "y_m": 1, "yaw_deg": 45},
    "landmarks": [
      {"type": "wall", "from_m": [0, 0], "to_m": [10, 0], "z_max_m": 2, "density_per_m2": 1},
      {"type": "wall", "from_m": [10, 0], "to_m": [10, 10], "z_max_m": 2, "density_per_m2": 1},
      {"type": "wall", "from_m": [10, 10], "to_m": [0, 10], "z_max_m": 2, "density_per_m2": 1},
      {"type": "wall", "from_m": [0, 10], "to_m": [0, 0], "z_max_m": 2, "density_per_m2": 1}
    ],
    "moving_objects": [
      {"path_m": [[1, 4.6], [5, 4.6]], "speed_mps": 1.0, "loop": false}
    ],
    "teach_paths": [{"name": "p", "waypoints_m": [[1, 1], [8, 8]]}]
  })")
                          .value();
  const double radius_m = world.moving_objects[0].radius_m;
  const double robot_radius_m = 0.25;
  const PlanarPose robot{4.3, 4.3, std::numbers::pi / 4.0};
  // The distance of a point from the robot's line (y = x).
  const auto off_line = [](const Eigen::Vector2d& p) {
    return std::abs(p.y() - p.x()) / std::sqrt(2.0);
  };
  const PeopleOptions options;
  People people(world, options, /*t_s=*/4.0);  // at its path's end
  ASSERT_LT(off_line(people.positions()[0]),
            radius_m + robot_radius_m + options.lane_margin_m);
  double min_gap = 1e9;
  for (int step = 1; step <= 400; ++step) {
    people.Step(0.05, 4.0 + 0.05 * step, robot, robot_radius_m);
    min_gap = std::min(
        min_gap,
        (people.positions()[0] - Eigen::Vector2d(robot.x_m, robot.y_m)).norm() -
            radius_m - robot_radius_m);
  }
  EXPECT_GT(off_line(people.positions()[0]),
            radius_m + robot_radius_m + options.lane_margin_m);
  EXPECT_GE(min_gap, 0.0);
}

// The operator drives a narrow passage into a person coming the other way:
// blocked, it backs off, waits, drives on and finishes its path.
TEST(PurePursuitOperator, BlockedByAPersonBacksOffAndFinishes) {
  const World world =
      Corridor(1.0, 6.0,
               R"({"path_m": [[7.5, 0.5], [2.5, 0.5]], "speed_mps": 0.9,
          "loop": false})");
  Simulator sim(world, SimulatorOptions{}, /*seed=*/5);
  PurePursuitOperator op(*world.FindTeachPath("").value());
  double max_x_before_recovery = 0.0;
  double min_x_backing_off = 1e9;
  while (!op.done() && sim.now() < engine::Timestamp(std::chrono::minutes(2))) {
    const PlanarPose pose = sim.robot().world_from_body();
    if (op.recoveries() == 0) max_x_before_recovery = pose.x_m;
    if (op.mode() == OperatorMode::kBackingOff)
      min_x_backing_off = std::min(min_x_backing_off, pose.x_m);
    sim.robot().Command(
        op.Command(pose, sim.now(), sim.robot().stalled_since().has_value()),
        sim.now());
    sim.AdvanceTo(sim.now() + milliseconds(200));
  }
  EXPECT_TRUE(op.done());
  EXPECT_GE(op.recoveries(), 1);
  // It backed off about back_off_m from where the block stopped it.
  EXPECT_LT(min_x_backing_off, max_x_before_recovery - 0.2);
  EXPECT_NEAR(sim.robot().world_from_body().x_m, 6.0, 0.15);
}

}  // namespace
}  // namespace ltnav::drivers::sim
