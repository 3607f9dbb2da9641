#include "drivers/sim/robot.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>

namespace ltnav::drivers::sim {
namespace {

using std::chrono::milliseconds;

constexpr double kArcTolM = 1e-9;
constexpr double kYawTolRad = 1e-9;
constexpr engine::Duration kStep = milliseconds(10);
// Re-sent well inside the 0.5 s timeout, as a teleop client does.
constexpr int kStepsPerCommand = 10;

// No noise and (practically) instant acceleration: the closed forms apply.
RobotOptions IdealOptions() {
  RobotOptions o;
  o.slip_stddev = 0.0;
  o.encoder_scale_stddev = 0.0;
  o.encoder_noise_stddev = 0.0;
  o.linear_accel_mps2 = o.linear_decel_mps2 = 1e9;
  o.angular_accel_radps2 = o.angular_decel_radps2 = 1e9;
  return o;
}

// Drives `command` for `steps` steps, re-sending it; returns the end time.
engine::Timestamp Drive(DiffDriveRobot& robot, const VelocityCommand& command,
                        int steps, engine::Timestamp t = engine::Timestamp{}) {
  for (int i = 0; i < steps; ++i) {
    if (i % kStepsPerCommand == 0) robot.Command(command, t);
    t += kStep;
    robot.Step(kStep, t);
  }
  return t;
}

TEST(DiffDriveRobot, ConstantCommandFollowsTheClosedFormCircle) {
  DiffDriveRobot robot(IdealOptions(), PlanarPose{}, /*seed=*/1);
  const double v = 0.5;
  const double w = 0.4;  // radius 1.25 m
  const double t_s = 3.0;

  Drive(robot, {v, w}, /*steps=*/300);

  const double r = v / w;
  EXPECT_NEAR(robot.world_from_body().x_m, r * std::sin(w * t_s), kArcTolM);
  EXPECT_NEAR(robot.world_from_body().y_m, r * (1.0 - std::cos(w * t_s)),
              kArcTolM);
  EXPECT_NEAR(robot.world_from_body().yaw_rad, w * t_s, kYawTolRad);
}

TEST(DiffDriveRobot, ArcFromARotatedStartIsTheRotatedArc) {
  const PlanarPose start{2.0, -1.0, engine::kPi / 2};
  DiffDriveRobot robot(IdealOptions(), start, /*seed=*/1);
  const double v = 0.3;
  const double w = -0.6;  // clockwise, radius 0.5 m

  Drive(robot, {v, w}, /*steps=*/200);

  // In the start frame: x = r sin(wt), y = r (1 - cos(wt)); rotated by +90°.
  const double r = v / w;
  const double fx = r * std::sin(w * 2.0);
  const double fy = r * (1.0 - std::cos(w * 2.0));
  EXPECT_NEAR(robot.world_from_body().x_m, 2.0 - fy, kArcTolM);
  EXPECT_NEAR(robot.world_from_body().y_m, -1.0 + fx, kArcTolM);
  EXPECT_NEAR(robot.world_from_body().yaw_rad,
              engine::WrapToPi(engine::kPi / 2 + w * 2.0), kYawTolRad);
}

TEST(DiffDriveRobot, StraightRunFollowsTheTrapezoidOfItsAccelerationLimit) {
  RobotOptions o = IdealOptions();
  o.linear_accel_mps2 = 0.3;
  DiffDriveRobot robot(o, PlanarPose{}, /*seed=*/1);

  Drive(robot, {0.6, 0.0}, /*steps=*/500);

  // 2 s ramp covers 0.6 m, then 3 s at 0.6 m/s.
  EXPECT_NEAR(robot.world_from_body().x_m, 0.6 + 0.6 * 3.0, kArcTolM);
  EXPECT_NEAR(robot.linear_mps(), 0.6, kArcTolM);
}

TEST(DiffDriveRobot, CommandsAreClampedToPioneerLimits) {
  DiffDriveRobot robot(IdealOptions(), PlanarPose{}, /*seed=*/1);

  Drive(robot, {2.0, -5.0}, /*steps=*/1);

  EXPECT_DOUBLE_EQ(robot.linear_mps(), 0.75);
  EXPECT_DOUBLE_EQ(robot.angular_radps(), -engine::DegToRad(100.0));
}

TEST(DiffDriveRobot, KeepsTheCommandForHalfASecondThenStops) {
  DiffDriveRobot robot(IdealOptions(), PlanarPose{}, /*seed=*/1);
  robot.Command({0.4, 0.0}, engine::Timestamp{});
  engine::Timestamp t{};

  for (int i = 0; i < 50; ++i) robot.Step(kStep, t += kStep);  // to 0.50 s
  const double moving_mps = robot.linear_mps();
  const double x_at_timeout = robot.world_from_body().x_m;
  for (int i = 0; i < 100; ++i) robot.Step(kStep, t += kStep);  // to 1.50 s

  EXPECT_DOUBLE_EQ(moving_mps, 0.4);
  EXPECT_NEAR(x_at_timeout, 0.4 * 0.5, kArcTolM);
  EXPECT_DOUBLE_EQ(robot.linear_mps(), 0.0);
  EXPECT_NEAR(robot.world_from_body().x_m, x_at_timeout, kArcTolM);
}

TEST(DiffDriveRobot, TimeoutBrakesWithTheDecelerationLimit) {
  DiffDriveRobot robot(RobotOptions{}, PlanarPose{}, /*seed=*/1);
  const engine::Timestamp t =
      Drive(robot, {0.3, 0.0}, /*steps=*/200);  // at speed
  robot.Command({0.3, 0.0}, t);

  engine::Timestamp now = t;
  for (int i = 0; i < 50; ++i)
    robot.Step(kStep, now += kStep);  // the last 0.5 s
  const double before_timeout = robot.linear_mps();
  for (int i = 0; i < 50; ++i)
    robot.Step(kStep, now += kStep);  // 0.5 s of braking
  const double braking = robot.linear_mps();
  for (int i = 0; i < 60; ++i) robot.Step(kStep, now += kStep);

  EXPECT_DOUBLE_EQ(before_timeout, 0.3);
  EXPECT_NEAR(braking, 0.3 - 0.3 * 0.5, kArcTolM);  // 0.3 m/s^2 for 0.5 s
  EXPECT_DOUBLE_EQ(robot.linear_mps(), 0.0);
}

TEST(DiffDriveRobot, EmergencyStopHaltsAtOnceAndIgnoresCommandsUntilReleased) {
  DiffDriveRobot robot(RobotOptions{}, PlanarPose{}, /*seed=*/1);
  engine::Timestamp t = Drive(robot, {0.5, 0.0}, /*steps=*/300);

  robot.SetEmergencyStop(true);
  t = Drive(robot, {0.5, 0.0}, /*steps=*/1, t);
  const double stopped_mps = robot.linear_mps();
  const double x = robot.world_from_body().x_m;
  t = Drive(robot, {0.5, 0.0}, /*steps=*/100, t);
  robot.SetEmergencyStop(false);
  Drive(robot, {0.5, 0.0}, /*steps=*/10, t);

  EXPECT_DOUBLE_EQ(stopped_mps, 0.0);
  EXPECT_GT(x, 0.0);
  EXPECT_GT(robot.world_from_body().x_m, x);
  EXPECT_GT(robot.linear_mps(), 0.0);
}

TEST(DiffDriveRobot, OdometryEqualsTruthWithoutSlipOrEncoderErrors) {
  RobotOptions o = RobotOptions{};
  o.slip_stddev = o.encoder_scale_stddev = o.encoder_noise_stddev = 0.0;
  DiffDriveRobot robot(o, PlanarPose{}, /*seed=*/1);

  Drive(robot, {0.5, 0.3}, /*steps=*/1000);

  EXPECT_NEAR(robot.odom_from_body().x_m, robot.world_from_body().x_m,
              kArcTolM);
  EXPECT_NEAR(robot.odom_from_body().y_m, robot.world_from_body().y_m,
              kArcTolM);
  EXPECT_NEAR(robot.odom_from_body().yaw_rad, robot.world_from_body().yaw_rad,
              kYawTolRad);
}

TEST(DiffDriveRobot, SlipMakesOdometryDriftByAFewPercentOfTheDistance) {
  DiffDriveRobot robot(RobotOptions{}, PlanarPose{}, /*seed=*/7);

  Drive(robot, {0.5, 0.0}, /*steps=*/2000);  // about 10 m

  const double dx = robot.odom_from_body().x_m - robot.world_from_body().x_m;
  const double dy = robot.odom_from_body().y_m - robot.world_from_body().y_m;
  const double drift_m = std::hypot(dx, dy);
  EXPECT_GT(drift_m, 1e-3);
  EXPECT_LT(drift_m, 0.05 * robot.world_from_body().x_m);
}

TEST(DiffDriveRobotDeathTest, NonFiniteCommandIsABug) {
  DiffDriveRobot robot(RobotOptions{}, PlanarPose{}, /*seed=*/1);

  EXPECT_DEATH(robot.Command({NAN, 0.0}, engine::Timestamp{}),
               "velocity command");
}

TEST(RobotOptions, ValidateNamesTheField) {
  RobotOptions o;
  o.linear_decel_mps2 = -1.0;

  const engine::Status s = o.Validate("/robot");

  ASSERT_FALSE(s.has_value());
  EXPECT_EQ(s.error().pointer, "/robot/linear_decel_mps2");
  EXPECT_EQ(s.error().message, "linear_decel_mps2 must be > 0, got -1");
}

}  // namespace
}  // namespace ltnav::drivers::sim
