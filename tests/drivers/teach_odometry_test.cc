#include "drivers/teach_odometry.h"

#include <gtest/gtest.h>

#include <chrono>
#include <limits>
#include <optional>

namespace ltnav::drivers {
namespace {

Odometry At(double x_m, double y_m, double yaw_rad) {
  Odometry o;
  o.odom_from_body = {x_m, y_m, yaw_rad};
  o.linear_mps = 0.3;
  return o;
}

TEST(ToTeachOdometry, CarriesThePoseOfTheReading) {
  const std::optional<engine::TeachOdometry> t =
      ToTeachOdometry(At(1.5, -2.0, 0.25));

  ASSERT_TRUE(t.has_value());
  EXPECT_EQ(t->x_m, 1.5);
  EXPECT_EQ(t->y_m, -2.0);
  EXPECT_EQ(t->yaw_rad, 0.25);
}

TEST(ToTeachOdometry, DropsANonFiniteReading) {
  constexpr double kNan = std::numeric_limits<double>::quiet_NaN();
  constexpr double kInf = std::numeric_limits<double>::infinity();

  EXPECT_FALSE(ToTeachOdometry(At(kNan, 0.0, 0.0)).has_value());
  EXPECT_FALSE(ToTeachOdometry(At(0.0, kInf, 0.0)).has_value());
  EXPECT_FALSE(ToTeachOdometry(At(0.0, 0.0, -kInf)).has_value());
}

TEST(ToTeachOdometry, NothingForNoReading) {
  EXPECT_FALSE(ToTeachOdometry(std::optional<Odometry>()).has_value());
  EXPECT_FALSE(
      ToTeachOdometry(engine::Result<Odometry>(engine::Unavailable("no SIP")))
          .has_value());
  EXPECT_TRUE(
      ToTeachOdometry(engine::Result<Odometry>(At(0.0, 0.0, 0.0))).has_value());
  EXPECT_TRUE(
      ToTeachOdometry(std::optional<Odometry>(At(1.0, 2.0, 3.0))).has_value());
}

TEST(StalledSince, NothingWhileTheWheelsTurnFreelyOrWithoutAReading) {
  const engine::Timestamp frame = engine::Timestamp{} + std::chrono::seconds(9);

  EXPECT_FALSE(StalledSince(At(0.0, 0.0, 0.0), frame).has_value());
  EXPECT_FALSE(StalledSince(std::optional<Odometry>(), frame).has_value());
  EXPECT_FALSE(
      StalledSince(engine::Result<Odometry>(engine::Unavailable("no SIP")),
                   frame)
          .has_value());
}

TEST(StalledSince, LastsAsLongBeforeTheFrameAsBeforeTheReading) {
  using std::chrono::milliseconds;
  // The base's clock runs 100 s ahead of the camera's: what counts is how
  // long the stall had lasted when the base reported it.
  Odometry o = At(0.0, 0.0, 0.0);
  o.stamp = engine::Timestamp{} + milliseconds(101500);
  o.stalled_since = engine::Timestamp{} + milliseconds(100700);
  const engine::Timestamp frame = engine::Timestamp{} + milliseconds(1600);

  EXPECT_EQ(StalledSince(o, frame), frame - milliseconds(800));
  EXPECT_EQ(StalledSince(std::optional<Odometry>(o), frame),
            frame - milliseconds(800));
  // A stall stamped after its own reading has just begun.
  o.stalled_since = o.stamp + milliseconds(5);
  EXPECT_EQ(StalledSince(o, frame), frame);
}

}  // namespace
}  // namespace ltnav::drivers
