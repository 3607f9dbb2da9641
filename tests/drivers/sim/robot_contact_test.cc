// The simulated base at the world's geometry: it stops where its disc
// touches, stays there while pushed, drives away freely, never crosses a
// wall whatever the step, and its odometry counts only what the wheels
// turned.

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <optional>
#include <vector>

#include "drivers/sim/polygon.h"
#include "drivers/sim/robot.h"
#include "drivers/sim/sim_drivers.h"
#include "drivers/sim/simulator.h"
#include "drivers/sim/world.h"

namespace ltnav::drivers::sim {
namespace {

using std::chrono::milliseconds;

constexpr engine::Duration kStep = milliseconds(10);
constexpr double kWallX = 2.0;  // the wall's face, x = 2, facing -x
constexpr double kTolM = 1e-9;

// A wall 0.1 m thick at x in [2, 2.1] (long enough that no test drives
// round its ends), the rest open floor.
const std::vector<Eigen::Vector2d>& Slab() {
  static const std::vector<Eigen::Vector2d> slab = {
      {kWallX, -1e4}, {kWallX + 0.1, -1e4}, {kWallX + 0.1, 1e4}, {kWallX, 1e4}};
  return slab;
}
double WallClearance(const Eigen::Vector2d& p) {
  return SignedDistance(Slab(), p);
}

RobotOptions Noiseless() {
  RobotOptions o;
  o.slip_stddev = 0.0;
  o.encoder_scale_stddev = 0.0;
  o.encoder_noise_stddev = 0.0;
  return o;
}

// Drives `command` for `steps` steps of `dt`, re-sending it every step,
// with the wall; calls `each` after every step.
template <typename Each>
engine::Timestamp Drive(DiffDriveRobot& robot, const VelocityCommand& command,
                        int steps, engine::Timestamp t, Each&& each,
                        engine::Duration dt = kStep) {
  for (int i = 0; i < steps; ++i) {
    robot.Command(command, t);
    t += dt;
    robot.Step(dt, t, WallClearance);
    each();
  }
  return t;
}
engine::Timestamp Drive(DiffDriveRobot& robot, const VelocityCommand& command,
                        int steps, engine::Timestamp t = {}) {
  return Drive(robot, command, steps, t, [] {});
}

TEST(RobotContact, DrivenStraightAtAWallStopsAtItsRadiusAndStaysThere) {
  DiffDriveRobot robot(RobotOptions{}, {0.0, 0.0, 0.0}, /*seed=*/1);
  const double stop_x = kWallX - robot.options().radius_m;
  double furthest = -1e9;
  // 20 s at 0.5 m/s would be 10 m: far through the wall without contact.
  const engine::Timestamp t = Drive(robot, {0.5, 0.0}, 2000, {}, [&] {
    furthest = std::max(furthest, robot.world_from_body().x_m);
  });

  EXPECT_LE(furthest, stop_x + kTolM);
  EXPECT_NEAR(robot.world_from_body().x_m, stop_x, 1e-5);
  // Pushed on for seconds, it stays: a stall, not a slow creep.
  const double at_contact = robot.world_from_body().x_m;
  Drive(robot, {0.5, 0.0}, 300, t);
  EXPECT_NEAR(robot.world_from_body().x_m, at_contact, kTolM);
  EXPECT_LE(robot.world_from_body().x_m, stop_x + kTolM);
  EXPECT_EQ(robot.linear_mps(), 0.0);  // the motors stalled
  EXPECT_TRUE(robot.stalled_since().has_value());
  EXPECT_EQ(robot.contacts(), 1u);
}

TEST(RobotContact, DrivesAwayFromTheWallAndTheStallClears) {
  DiffDriveRobot robot(RobotOptions{}, {0.0, 0.0, 0.0}, /*seed=*/2);
  engine::Timestamp t = Drive(robot, {0.5, 0.0}, 1500);
  ASSERT_TRUE(robot.stalled_since().has_value());
  const double at_contact = robot.world_from_body().x_m;

  t = Drive(robot, {-0.3, 0.0}, 300, t);  // 3 s backwards

  EXPECT_LT(robot.world_from_body().x_m, at_contact - 0.5);
  EXPECT_FALSE(robot.stalled_since().has_value());
  // Turning in place at the wall is free too (a disc's outline does not
  // move), and no stall: nothing pushes.
  t = Drive(robot, {0.5, 0.0}, 1500, t);
  ASSERT_TRUE(robot.stalled_since().has_value());
  const double yaw = robot.world_from_body().yaw_rad;
  Drive(robot, {0.0, 0.5}, 100, t);
  EXPECT_GT(std::abs(engine::WrapToPi(robot.world_from_body().yaw_rad - yaw)),
            0.3);
  EXPECT_FALSE(robot.stalled_since().has_value());
  EXPECT_EQ(robot.contacts(), 2u);
}

TEST(RobotContact, AnArcIntoTheWallStopsTooAndNeverSlidesThrough) {
  DiffDriveRobot robot(RobotOptions{}, {0.0, 0.0, engine::DegToRad(30.0)},
                       /*seed=*/3);
  const double stop_x = kWallX - robot.options().radius_m;
  double furthest = -1e9;
  // A slow left turn that meets the wall at a glancing angle.
  Drive(robot, {0.5, -0.05}, 3000, {},
        [&] { furthest = std::max(furthest, robot.world_from_body().x_m); });
  EXPECT_LE(furthest, stop_x + kTolM);
  EXPECT_GE(robot.contacts(), 1u);
}

// The pose never crosses the geometry, even at steps far longer than the
// wall is thick: 1 s and 5 s at full speed, straight and on arcs, from
// near and far.
TEST(RobotContact, LargeStepsNeverTunnelThroughAThinWall) {
  for (const double dt_s : {0.1, 1.0, 5.0}) {
    for (const double w : {0.0, 0.3, -0.6, 1.5}) {
      for (const double x0 : {1.0, 1.7, -3.0}) {
        DiffDriveRobot robot(RobotOptions{}, {x0, 0.0, 0.0}, /*seed=*/4);
        const double stop_x = kWallX - robot.options().radius_m;
        double furthest = -1e9;
        Drive(
            robot, {0.75, w}, 20, {},
            [&] { furthest = std::max(furthest, robot.world_from_body().x_m); },
            engine::FromSeconds(dt_s));
        EXPECT_LE(furthest, stop_x + kTolM)
            << "dt " << dt_s << " s, w " << w << ", from x " << x0;
      }
    }
  }
}

TEST(RobotContact,
     OdometryStandsStillWhileStalledAndMatchesWhatTheWheelsTurned) {
  DiffDriveRobot robot(Noiseless(), {0.0, 0.0, 0.0}, /*seed=*/5);
  engine::Timestamp t = Drive(robot, {0.5, 0.0}, 1500);
  ASSERT_TRUE(robot.stalled_since().has_value());
  // Without slip or encoder error the wheels turned exactly what the body
  // moved, up to the contact and not one step more.
  EXPECT_NEAR(robot.odom_from_body().x_m, robot.world_from_body().x_m, 1e-12);
  const PlanarPose odom = robot.odom_from_body();

  t = Drive(robot, {0.5, 0.0}, 500, t);  // 5 s of pushing

  EXPECT_NEAR(robot.odom_from_body().x_m, odom.x_m, kTolM);
  EXPECT_NEAR(robot.odom_from_body().y_m, odom.y_m, kTolM);
  EXPECT_NEAR(robot.odom_linear_mps(), 0.0, 1e-6);

  // With slip and encoder errors: while stalled, odometry moves no more
  // than the wheels' fraction of a step before each re-contact.
  DiffDriveRobot noisy(RobotOptions{}, {0.0, 0.0, 0.0}, /*seed=*/6);
  t = Drive(noisy, {0.5, 0.0}, 1500);
  ASSERT_TRUE(noisy.stalled_since().has_value());
  const PlanarPose stalled_odom = noisy.odom_from_body();
  Drive(noisy, {0.5, 0.0}, 500, t);
  EXPECT_LT(std::hypot(noisy.odom_from_body().x_m - stalled_odom.x_m,
                       noisy.odom_from_body().y_m - stalled_odom.y_m),
            1e-4);
}

constexpr const char* kCorridorWorld = R"({
  "version": 1, "name": "corridor", "seed": 1,
  "start_pose": {"x_m": 1, "y_m": 1, "yaw_deg": 0},
  "landmarks": [
    {"type": "wall", "from_m": [0, 0], "to_m": [8, 0], "z_max_m": 2, "density_per_m2": 2},
    {"type": "wall", "from_m": [8, 0], "to_m": [8, 2], "z_max_m": 2, "density_per_m2": 2},
    {"type": "wall", "from_m": [8, 2], "to_m": [0, 2], "z_max_m": 2, "density_per_m2": 2},
    {"type": "wall", "from_m": [0, 2], "to_m": [0, 0], "z_max_m": 2, "density_per_m2": 2}
  ],
  "moving_objects": [%PEOPLE%],
  "teach_paths": [{"name": "p", "waypoints_m": [[1, 1], [7, 1]]}]
})";

World CorridorWorld(const std::string& people) {
  std::string text = kCorridorWorld;
  text.replace(text.find("%PEOPLE%"), 8, people);
  return ParseWorld(text).value();
}

// Drives the simulator's base forward at `speed` for `seconds`, renewing the
// command each frame period; returns the largest x.
double DriveSim(Simulator& sim, SimBase& base, double speed, double seconds,
                bool* stalled_seen = nullptr) {
  double furthest = -1e9;
  const engine::Timestamp end = sim.now() + engine::FromSeconds(seconds);
  while (sim.now() < end) {
    EXPECT_TRUE(base.Send({speed, 0.0}).has_value());
    sim.AdvanceTo(sim.now() + milliseconds(100));
    furthest = std::max(furthest, sim.robot().world_from_body().x_m);
    const engine::Result<Odometry> odometry = base.ReadOdometry();
    EXPECT_TRUE(odometry.has_value());
    if (stalled_seen != nullptr && odometry->stalled_since) {
      *stalled_seen = true;
      EXPECT_LE(*odometry->stalled_since, odometry->stamp);
    }
  }
  return furthest;
}

TEST(SimBaseContact, ReportsTheStallAtTheWallInItsOdometry) {
  const World world = CorridorWorld("");
  Simulator sim(world, SimulatorOptions{}, /*seed=*/7);
  SimBase base(sim);
  ASSERT_FALSE(base.ReadOdometry()->stalled_since.has_value());

  bool stalled = false;
  const double furthest = DriveSim(sim, base, 0.5, 30.0, &stalled);

  // The end wall's face is x = 8: the disc stops with its edge there.
  EXPECT_LE(furthest, 8.0 - sim.options().robot.radius_m + kTolM);
  EXPECT_NEAR(furthest, 8.0 - sim.options().robot.radius_m, 1e-4);
  EXPECT_TRUE(stalled);
  const engine::Result<Odometry> odometry = base.ReadOdometry();
  ASSERT_TRUE(odometry->stalled_since.has_value());
  EXPECT_LT(*odometry->stalled_since, odometry->stamp);  // since, not now
  // Backing off frees the wheels.
  DriveSim(sim, base, -0.3, 2.0);
  EXPECT_FALSE(base.ReadOdometry()->stalled_since.has_value());
}

// What a repeat loop hands the Repeater: one stall, its start unchanged
// frame after frame while the wheels are commanded into the wall, so that
// it can be held for a timeout; none once they are no longer commanded.
TEST(SimBaseContact, OneStallLastsWhileCommandedIntoTheWallAndEndsAtRest) {
  const World world = CorridorWorld("");
  Simulator sim(world, SimulatorOptions{}, /*seed=*/7);
  SimBase base(sim);
  DriveSim(sim, base, 0.5, 20.0);  // at the end wall, pushing
  const std::optional<engine::Timestamp> since =
      base.ReadOdometry()->stalled_since;
  ASSERT_TRUE(since.has_value());
  const uint64_t contacts = sim.robot().contacts();

  for (int frame = 0; frame < 25; ++frame) {  // 5 s of frames at 5 Hz
    ASSERT_TRUE(base.Send({0.5, 0.0}).has_value());
    sim.AdvanceTo(sim.now() + milliseconds(200));
    const engine::Result<Odometry> odometry = base.ReadOdometry();
    ASSERT_TRUE(odometry->stalled_since.has_value()) << "frame " << frame;
    EXPECT_EQ(*odometry->stalled_since, *since) << "frame " << frame;
  }
  EXPECT_EQ(sim.robot().contacts(), contacts);

  // Commanded nothing, touching the wall: the wheels are not held.
  DriveSim(sim, base, 0.0, 2.0);
  EXPECT_FALSE(base.ReadOdometry()->stalled_since.has_value());
  EXPECT_EQ(sim.robot().contacts(), contacts);
}

TEST(SimBaseContact, APersonWalkingIntoTheRobotStopsIt) {
  // A person walks down the corridor towards the robot at 0.9 m/s while it
  // drives up it at 0.3 m/s; walking its timetable (people who do not give
  // way, PeopleOptions::give_way false) it walks on through.
  const World world = CorridorWorld(
      R"({"path_m": [[7.5, 1], [0.5, 1]], "speed_mps": 0.9, "loop": false,
          "count": 5})");
  SimulatorOptions options;
  options.people.give_way = false;
  Simulator sim(world, options, /*seed=*/8);
  SimBase base(sim);
  const MovingObject& person = world.moving_objects[0];
  const double touch = sim.options().robot.radius_m + person.radius_m;
  double closest_before_contact = 1e9;
  bool contact = false;
  double x_at_contact = 0.0;
  double x_max_in_contact = -1e9;
  const engine::Timestamp end = sim.now() + engine::FromSeconds(9.0);
  while (sim.now() < end) {
    ASSERT_TRUE(base.Send({0.3, 0.0}).has_value());
    sim.AdvanceTo(sim.now() + milliseconds(10));
    const Eigen::Vector2d robot(sim.robot().world_from_body().x_m,
                                sim.robot().world_from_body().y_m);
    const Eigen::Vector2d p = MovingObjectPosition(
        person, engine::ToSeconds(sim.now().time_since_epoch()));
    const bool stalled = base.ReadOdometry()->stalled_since.has_value();
    if (!contact && stalled) {
      contact = true;
      x_at_contact = robot.x();
    }
    if (!contact) {
      closest_before_contact =
          std::min(closest_before_contact, (robot - p).norm());
    }
    // While the person is in front and pressing, the robot does not drive
    // into them.
    if (contact && (robot - p).norm() < touch && p.x() > robot.x() + 0.05)
      x_max_in_contact = std::max(x_max_in_contact, robot.x());
  }
  ASSERT_TRUE(contact) << "the person never touched the robot";
  // Until the contact the two never overlapped.
  EXPECT_GE(closest_before_contact, touch - 1e-5);
  EXPECT_LE(x_max_in_contact, x_at_contact + kTolM);
  EXPECT_GE(sim.robot().contacts(), 1u);
  // Once the person has passed, the robot drives on.
  EXPECT_GT(sim.robot().world_from_body().x_m, x_at_contact + 0.3);
}

}  // namespace
}  // namespace ltnav::drivers::sim
