#include "drivers/sim/simulator.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <vector>

#include "drivers/sim/pure_pursuit.h"
#include "drivers/sim/sim_drivers.h"
#include "tests/drivers/sim/test_world.h"

namespace ltnav::drivers::sim {
namespace {

using std::chrono::milliseconds;

constexpr engine::Duration kFrameTimeout = std::chrono::seconds(1);
constexpr double kGoalTolM = 0.1;
constexpr double kCrossTrackTolM = 0.15;
const double kCompassTolRad =
    engine::DegToRad(2.0 * 4.0);  // 4 sigma of bias + noise

struct Recorded {
  std::vector<engine::Observation> observations;
  std::vector<FrameTruth> truths;
};

double DistanceToPolyline(const std::vector<Eigen::Vector2d>& line,
                          const PlanarPose& pose) {
  const Eigen::Vector2d p(pose.x_m, pose.y_m);
  double best = INFINITY;
  for (size_t i = 0; i + 1 < line.size(); ++i) {
    const Eigen::Vector2d ab = line[i + 1] - line[i];
    const double f =
        std::clamp((p - line[i]).dot(ab) / ab.squaredNorm(), 0.0, 1.0);
    best = std::min(best, (line[i] + f * ab - p).norm());
  }
  return best;
}

// Drives the test world's path with the scripted operator for `frames`.
Recorded Drive(const World& world, uint64_t seed, int frames) {
  Simulator sim(world, SimulatorOptions{}, seed);
  SimCamera camera(sim);
  SimBase base(sim);
  PurePursuitOperator op(*world.FindTeachPath("").value());
  Recorded run;
  for (int i = 0; i < frames; ++i) {
    run.observations.push_back(camera.Next(kFrameTimeout).value());
    run.truths.push_back(camera.last_truth());
    EXPECT_TRUE(
        base.Send(op.Command(camera.last_truth().world_from_body)).has_value());
  }
  return run;
}

TEST(SimulatorOptions, ValidateNamesTheCompassFigureAndTheNestedCameraField) {
  SimulatorOptions compass;
  compass.compass.noise_stddev_rad = -3e-7;
  SimulatorOptions camera;
  camera.camera.height_m = std::numeric_limits<double>::infinity();

  const engine::Status c = compass.Validate();
  const engine::Status h = camera.Validate();

  ASSERT_FALSE(c.has_value());
  EXPECT_EQ(c.error().message,
            "compass.noise_stddev_rad must be >= 0, got -3e-07");
  EXPECT_EQ(c.error().pointer, "/compass/noise_stddev_rad");
  ASSERT_FALSE(h.has_value());
  EXPECT_EQ(h.error().message, "height_m must be finite, got inf");
  EXPECT_EQ(h.error().pointer, "/camera/height_m");
}

TEST(Simulator, SameSeedGivesTheSameRunBitForBit) {
  const World world = TestWorld();

  const Recorded a = Drive(world, /*seed=*/5, /*frames=*/25);
  const Recorded b = Drive(world, /*seed=*/5, /*frames=*/25);
  const Recorded c = Drive(world, /*seed=*/6, /*frames=*/25);

  for (size_t f = 0; f < a.observations.size(); ++f) {
    ASSERT_EQ(a.observations[f].landmarks.size(),
              b.observations[f].landmarks.size());
    for (size_t i = 0; i < a.observations[f].landmarks.size(); ++i) {
      EXPECT_EQ(a.observations[f].landmarks[i].bearing_in_body,
                b.observations[f].landmarks[i].bearing_in_body);
      EXPECT_EQ(a.observations[f].landmarks[i].descriptor,
                b.observations[f].landmarks[i].descriptor);
    }
    EXPECT_EQ(a.truths[f].world_from_body.x_m, b.truths[f].world_from_body.x_m);
    EXPECT_EQ(a.truths[f].world_from_body.yaw_rad,
              b.truths[f].world_from_body.yaw_rad);
  }
  EXPECT_NE(a.observations.back().landmarks.size(), 0u);
  EXPECT_NE(a.truths.back().world_from_body.x_m,
            c.truths.back().world_from_body.x_m);
}

TEST(SimCamera, FramesComeAtFiveHertzOfSimulatedTime) {
  const World world = TestWorld();
  Simulator sim(world, SimulatorOptions{}, /*seed=*/1);
  SimCamera camera(sim);

  std::vector<engine::Timestamp> stamps;
  for (int i = 0; i < 4; ++i)
    stamps.push_back(camera.Next(kFrameTimeout).value().stamp);

  for (int i = 0; i < 4; ++i) {
    EXPECT_EQ(stamps[static_cast<size_t>(i)].time_since_epoch(),
              milliseconds(200 * i));
  }
  EXPECT_EQ(camera.rate_hz(), 5.0);
}

TEST(SimCamera, ShortTimeoutAdvancesTimeAndReportsDeadlineExceeded) {
  const World world = TestWorld();
  Simulator sim(world, SimulatorOptions{}, /*seed=*/1);
  SimCamera camera(sim);
  ASSERT_TRUE(camera.Next(kFrameTimeout).has_value());  // frame at 0 s

  const engine::Result<engine::Observation> early =
      camera.Next(milliseconds(50));
  const engine::Result<engine::Observation> next = camera.Next(kFrameTimeout);

  ASSERT_FALSE(early.has_value());
  EXPECT_EQ(early.error().code, engine::ErrorCode::kDeadlineExceeded);
  ASSERT_TRUE(next.has_value());
  EXPECT_EQ(next->stamp.time_since_epoch(), milliseconds(200));
}

TEST(AwaitFrame, AFrameWithinTheTimeoutIsDueAndTimeStandsStill) {
  const World world = TestWorld();
  Simulator sim(world, SimulatorOptions{}, /*seed=*/1);
  ASSERT_TRUE(SimCamera(sim).Next(kFrameTimeout).has_value());  // 0 s

  EXPECT_TRUE(AwaitFrame(sim, nullptr, milliseconds(200)).has_value());
  EXPECT_EQ(sim.now().time_since_epoch(), milliseconds(0));
}

TEST(AwaitFrame, NoFrameWithinTheTimeoutAdvancesByItAndPacesToIt) {
  ManualClock wall;
  std::vector<engine::Duration> sleeps;
  Pacer pacer(wall, /*real_time_factor=*/1.0, [&](engine::Duration d) {
    sleeps.push_back(d);
    wall.Advance(d);
  });
  const World world = TestWorld();
  Simulator sim(world, SimulatorOptions{}, /*seed=*/1);
  ASSERT_TRUE(SimCamera(sim, &pacer).Next(kFrameTimeout).has_value());

  const engine::Status first = AwaitFrame(sim, &pacer, milliseconds(50));
  const engine::Status second = AwaitFrame(sim, &pacer, milliseconds(50));

  ASSERT_FALSE(first.has_value());
  EXPECT_EQ(first.error().code, engine::ErrorCode::kDeadlineExceeded);
  ASSERT_FALSE(second.has_value());
  EXPECT_EQ(sim.now().time_since_epoch(), milliseconds(100));
  EXPECT_EQ(sim.next_frame_time().time_since_epoch(), milliseconds(200));
  EXPECT_EQ(sleeps, (std::vector<engine::Duration>{milliseconds(50),
                                                   milliseconds(50)}));
}

TEST(Pacer, HoldsSimulatedTimeToTheWallClockTimesTheFactor) {
  ManualClock wall;
  std::vector<engine::Duration> sleeps;
  Pacer pacer(wall, /*real_time_factor=*/2.0, [&](engine::Duration d) {
    sleeps.push_back(d);
    wall.Advance(d);
  });
  const World world = TestWorld();
  Simulator sim(world, SimulatorOptions{}, /*seed=*/1);
  SimCamera camera(sim, &pacer);

  for (int i = 0; i < 3; ++i)
    ASSERT_TRUE(camera.Next(kFrameTimeout).has_value());
  wall.Advance(milliseconds(300));  // the loop was slow: no sleep owed
  ASSERT_TRUE(camera.Next(kFrameTimeout).has_value());

  ASSERT_EQ(sleeps.size(), 2u);             // the first frame only anchors
  EXPECT_EQ(sleeps[0], milliseconds(100));  // 200 ms simulated at 2x
  EXPECT_EQ(sleeps[1], milliseconds(100));
}

TEST(SimBase, StopsTheRobotWhenTheLoopStopsCommanding) {
  const World world = TestWorld();
  Simulator sim(world, SimulatorOptions{}, /*seed=*/1);
  SimCamera camera(sim);
  SimBase base(sim);

  ASSERT_TRUE(base.Send({0.3, 0.0}).has_value());
  for (int i = 0; i < 2; ++i)
    ASSERT_TRUE(camera.Next(kFrameTimeout).has_value());  // 0.2 s
  const double moving_mps = sim.robot().linear_mps();
  for (int i = 0; i < 10; ++i)
    ASSERT_TRUE(camera.Next(kFrameTimeout).has_value());  // 2.2 s

  EXPECT_GT(moving_mps, 0.0);
  EXPECT_DOUBLE_EQ(sim.robot().linear_mps(), 0.0);
  EXPECT_DOUBLE_EQ(base.ReadOdometry().value().linear_mps, 0.0);
}

TEST(SimBase, RejectsNonFiniteCommandsAndCommandsDuringEmergencyStop) {
  const World world = TestWorld();
  Simulator sim(world, SimulatorOptions{}, /*seed=*/1);
  SimBase base(sim);

  const engine::Status nan = base.Send({NAN, 0.0});
  base.EmergencyStop();
  const engine::Status stopped = base.Send({0.2, 0.0});
  base.ReleaseEmergencyStop();
  const engine::Status released = base.Send({0.2, 0.0});

  ASSERT_FALSE(nan.has_value());
  EXPECT_EQ(nan.error().pointer, "/linear_mps");
  ASSERT_FALSE(stopped.has_value());
  EXPECT_EQ(stopped.error().code, engine::ErrorCode::kFailedPrecondition);
  EXPECT_TRUE(released.has_value());
}

TEST(SimCompass, ReadsTheTrueYawWithinItsErrorsOrIsUnavailable) {
  const World world = TestWorld();
  SimulatorOptions o;
  Simulator without(world, o, /*seed=*/1);
  o.compass.enabled = true;
  Simulator with(world, o, /*seed=*/1);
  SimBase base(with);
  SimCompass off(without);
  SimCompass on(with);
  for (int i = 0; i < 10; ++i) {  // turn left for 2 s: yaw about +80°
    ASSERT_TRUE(base.Send({0.0, 1.0}).has_value());
    with.AdvanceTo(with.now() + milliseconds(200));
  }

  const engine::Result<CompassReading> none = off.Read();
  const engine::Result<CompassReading> reading = on.Read();

  ASSERT_FALSE(none.has_value());
  EXPECT_EQ(none.error().code, engine::ErrorCode::kUnavailable);
  ASSERT_TRUE(reading.has_value());
  const double true_yaw_rad = with.robot().world_from_body().yaw_rad;
  EXPECT_GT(true_yaw_rad, engine::DegToRad(60.0));
  EXPECT_LT(std::abs(engine::AngleDiff(reading->yaw_rad, true_yaw_rad)),
            kCompassTolRad);
  EXPECT_EQ(reading->stamp, with.now());
}

TEST(PurePursuitOperator, DrivesTheTeachPathToItsEndStayingOnIt) {
  const World world = TestWorld();
  const TeachPath& path = *world.FindTeachPath("ell").value();
  SimulatorOptions o;
  o.camera.rate_hz = 10.0;  // the operator acts on each frame
  Simulator sim(world, o, /*seed=*/3);
  PurePursuitOperator op(path);

  double worst_cross_track_m = 0.0;
  int frames = 0;
  for (; frames < 600 && !op.done(); ++frames) {
    sim.AdvanceTo(sim.now() + milliseconds(100));
    const PlanarPose& pose = sim.robot().world_from_body();
    worst_cross_track_m = std::max(worst_cross_track_m,
                                   DistanceToPolyline(path.waypoints_m, pose));
    ASSERT_TRUE(SimBase(sim).Send(op.Command(pose)).has_value());
  }

  const PlanarPose& end = sim.robot().world_from_body();
  EXPECT_TRUE(op.done());
  EXPECT_LT(std::hypot(end.x_m - 4.5, end.y_m - 3.0), kGoalTolM + 0.05);
  EXPECT_LT(worst_cross_track_m, kCrossTrackTolM);
  EXPECT_NEAR(op.progress_m(), op.length_m(), kGoalTolM);
}

}  // namespace
}  // namespace ltnav::drivers::sim
