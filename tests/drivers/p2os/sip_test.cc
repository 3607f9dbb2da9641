#include "drivers/p2os/sip.h"

#include <gtest/gtest.h>

#include "engine/common/angles.h"
#include "tests/drivers/p2os/sip_builder.h"

namespace ltnav::drivers::p2os {
namespace {

using test::SipFields;
using test::SipPayload;

constexpr double kTol = 1e-9;

TEST(P2osSip, ParsesTheStandardFields) {
  SipFields f;
  f.moving = true;
  f.x = 1200;
  f.y = 300;
  f.th = 1024;  // a quarter turn at 4096 units per turn
  f.left_vel = -150;
  f.right_vel = 250;
  f.battery_decivolts = 127;
  f.right_stall = true;
  f.sonar_count = 8;

  const auto sip = ParseStandardSip(SipPayload(f), RobotParams{});

  ASSERT_TRUE(sip.has_value());
  EXPECT_TRUE(sip->moving);
  EXPECT_EQ(sip->x_raw, 1200);
  EXPECT_EQ(sip->y_raw, 300);
  EXPECT_NEAR(sip->yaw_rad, 1024 * 0.001534, kTol);
  EXPECT_NEAR(sip->left_wheel_mps, -0.150, kTol);
  EXPECT_NEAR(sip->right_wheel_mps, 0.250, kTol);
  EXPECT_NEAR(sip->battery_v, 12.7, kTol);
  EXPECT_FALSE(sip->left_stall);
  EXPECT_TRUE(sip->right_stall);
  EXPECT_TRUE(sip->motors_enabled);
}

TEST(P2osSip, RefusesAPacketShorterThanItsSonarCount) {
  SipFields f;
  f.sonar_count = 8;
  const Bytes whole = SipPayload(f);
  ASSERT_GT(whole.size(), 4u);
  const Bytes p(whole.begin(), whole.end() - 4);  // four bytes short

  EXPECT_FALSE(ParseStandardSip(p, RobotParams{}).has_value());
}

TEST(P2osSip, RefusesOtherPacketTypes) {
  Bytes p = SipPayload(SipFields{});
  p[0] = 0x90;  // encoder packet

  EXPECT_FALSE(ParseStandardSip(p, RobotParams{}).has_value());
}

TEST(P2osOdometry, UnwrapsThe15BitPositionCounter) {
  RobotParams params;
  OdometryTracker odometry;
  SipFields f;
  f.x = 32700;
  odometry.Update(*ParseStandardSip(SipPayload(f), params), params);

  f.x = 100;  // 32700 -> 32767 -> 0 -> 100: +168 mm
  const auto& pose =
      odometry.Update(*ParseStandardSip(SipPayload(f), params), params);

  EXPECT_NEAR(pose.x_m, 0.168, kTol);
  EXPECT_NEAR(pose.y_m, 0.0, kTol);
}

TEST(P2osOdometry, ExpressesMotionInTheFrameOfTheFirstPacket) {
  RobotParams params;
  OdometryTracker odometry;
  SipFields f;
  f.th = 1024;  // robot starts facing its own +y
  odometry.Update(*ParseStandardSip(SipPayload(f), params), params);

  f.y = 500;  // it drives 0.5 m along its own +y: straight ahead for us
  const auto& pose =
      odometry.Update(*ParseStandardSip(SipPayload(f), params), params);

  EXPECT_NEAR(pose.x_m, 0.5, 1e-3);
  EXPECT_NEAR(pose.y_m, 0.0, 1e-3);
  EXPECT_NEAR(pose.yaw_rad, 0.0, kTol);
}

}  // namespace
}  // namespace ltnav::drivers::p2os
