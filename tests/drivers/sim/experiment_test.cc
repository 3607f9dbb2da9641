#include "drivers/sim/experiment.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <memory>
#include <set>
#include <vector>

#include "drivers/sim/sim_drivers.h"
#include "tests/drivers/sim/test_world.h"

namespace ltnav::drivers::sim {
namespace {

constexpr uint64_t kTeachSeed = 3;
constexpr uint64_t kRepeatSeed = 4;
// Generous: these tests prove the loop closes; `ltnav experiment` measures.
constexpr double kGoalTolM = 0.5;
constexpr double kPathErrorBoundM = 0.3;
constexpr double kViewframeErrorBoundM = 0.5;
constexpr double kPoseTolM = 1e-9;

// Starts exactly at the taught pose (the default draws an offset).
ExperimentOptions ExactStart() {
  ExperimentOptions o;
  o.start_offset_m = 0.0;
  o.start_yaw_rad = 0.0;
  return o;
}

// One teach of the small test world, shared by the tests (teaching is the
// slow part).
class ExperimentTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    world_ = new World(TestWorld());
    engine::Result<TeachRun> run = Teach(*world_, kTeachSeed, {});
    ASSERT_TRUE(run.has_value()) << run.error().message;
    taught_ = new TeachRun(std::move(run).value());
  }
  static void TearDownTestSuite() {
    delete taught_;
    delete world_;
  }

  static World* world_;
  static TeachRun* taught_;
};

World* ExperimentTest::world_ = nullptr;
TeachRun* ExperimentTest::taught_ = nullptr;

TEST_F(ExperimentTest, TeachLearnsACompleteMapAlongTheTaughtPath) {
  const TeachRun& t = *taught_;

  EXPECT_TRUE(t.map.complete());
  EXPECT_GE(t.map.viewframe_count(), 3);
  EXPECT_EQ(t.frames, static_cast<int>(t.taught_path_in_world.size()));
  EXPECT_NEAR(t.taught_path_in_world.front().x(), world_->world_from_start.x_m,
              kPoseTolM);
  // The operator finished the path: the end is near its last waypoint.
  const Eigen::Vector2d goal = world_->teach_paths[0].waypoints_m.back();
  EXPECT_LT((t.taught_path_in_world.back() - goal).norm(), 0.15);
  EXPECT_GT(t.sim_time_s, 5.0);
}

TEST_F(ExperimentTest, RouteFrameRoundTripsWorldPoints) {
  const Eigen::Vector2d p(2.5, -1.25);

  const Eigen::Vector2d back =
      taught_->route.WorldFromRoute(taught_->route.RouteFromWorld(p));

  EXPECT_NEAR((back - p).norm(), 0.0, kPoseTolM);
  EXPECT_NEAR(
      taught_->route.RouteFromWorld(taught_->taught_path_in_world[0]).norm(),
      0.0, kPoseTolM);
}

TEST_F(ExperimentTest, TeacherStoresTheWheelOdometryAndScoringTheTruth) {
  const TeachRun& t = *taught_;
  const std::vector<Eigen::Vector2d> truth = TrueViewframesInWorld(t.map, t);
  ASSERT_EQ(static_cast<int>(truth.size()), t.map.viewframe_count());
  int taught_viewframes = 0;
  for (int k = 0; k < t.map.viewframe_count(); ++k)
    taught_viewframes += t.map.viewframe(k).merged_count;
  EXPECT_EQ(static_cast<int>(t.viewframes_in_world.size()), taught_viewframes);

  // The map's positions are the wheels' since the first frame: they start
  // where the truth does and part from it by the odometry's error only.
  EXPECT_NEAR((t.route.WorldFromRoute(t.map.viewframe(0).position_in_route) -
               truth.front())
                  .norm(),
              0.0, 0.05);
  double largest_m = 0.0;
  for (int k = 0; k < t.map.viewframe_count(); ++k) {
    largest_m =
        std::max(largest_m,
                 (t.route.WorldFromRoute(t.map.viewframe(k).position_in_route) -
                  truth[k])
                     .norm());
  }
  EXPECT_GT(largest_m, 1e-4) << "the map holds the truth, not the odometry";
  EXPECT_LT(largest_m, 0.1 * t.path_length_m);
  // The goal viewframe was taught where the teach ended.
  EXPECT_NEAR((truth.back() - t.taught_path_in_world.back()).norm(), 0.0, 0.3);

  // A cut map's viewframes (merged) are the centroids of the taught ones.
  engine::Result<engine::LtMap> cut =
      CutMap(t, MapCut{2, std::nullopt, PruneMethod::kLevels}, {});
  ASSERT_TRUE(cut.has_value()) << cut.error().message;
  EXPECT_EQ(static_cast<int>(TrueViewframesInWorld(*cut, t).size()),
            cut->viewframe_count());
}

TEST_F(ExperimentTest, ForwardRepeatOfTheFullMapReachesTheGoal) {
  engine::Result<RepeatRun> r =
      Repeat(*world_, *taught_, /*trim_levels=*/0,
             engine::RepeatDirection::kForward, kRepeatSeed, ExactStart());

  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_TRUE(r->goal_reached);
  EXPECT_TRUE(r->goal_announced);
  EXPECT_EQ(r->final_mode, engine::RepeatMode::kGoalReached);
  EXPECT_LT(r->goal_error_m, kGoalTolM);
  EXPECT_LT(r->path_error_m, kPathErrorBoundM);
  EXPECT_LT(r->viewframe_error_m, kViewframeErrorBoundM);
  EXPECT_GE(r->viewframes_reached, 1);
  EXPECT_DOUBLE_EQ(r->progress, 1.0);
  EXPECT_EQ(r->height, taught_->map.height());
  EXPECT_EQ(r->viewframes, taught_->map.viewframe_count());
  EXPECT_DOUBLE_EQ(r->memory_pct, 100.0);
  EXPECT_EQ(r->memory_bytes, taught_->map.Memory().total_bytes());
  EXPECT_EQ(r->frames, static_cast<int>(r->repeat_path_in_world.size()));
  EXPECT_EQ(static_cast<int>(r->viewframes_in_world.size()), r->viewframes);
  // Started where teaching started.
  EXPECT_NEAR(
      (r->repeat_path_in_world.front() - taught_->taught_path_in_world.front())
          .norm(),
      0.0, 0.05);
}

TEST_F(ExperimentTest, PrunedMapIsSmallerAndStillReachesTheGoal) {
  ASSERT_GE(taught_->map.height(), 3) << "too shallow a tree to prune";

  engine::Result<RepeatRun> r =
      Repeat(*world_, *taught_, /*trim_levels=*/2,
             engine::RepeatDirection::kForward, kRepeatSeed, {});

  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_EQ(r->trim, 2);
  EXPECT_EQ(r->height, taught_->map.height() - 2);
  EXPECT_LT(r->memory_pct, 100.0);
  EXPECT_LT(r->viewframes, taught_->map.viewframe_count());
  EXPECT_LT(r->landmarks, taught_->map.Memory().landmark_count);
  EXPECT_TRUE(r->goal_reached);
  EXPECT_LT(r->goal_error_m, kGoalTolM);
}

TEST_F(ExperimentTest, ReversePrunedMapStillHomesToTheOrigin) {
  ASSERT_GE(taught_->map.height(), 3) << "too shallow a tree to prune";

  engine::Result<RepeatRun> r =
      Repeat(*world_, *taught_, /*trim_levels=*/2,
             engine::RepeatDirection::kReverse, kRepeatSeed, {});

  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_LT(r->memory_pct, 100.0);
  EXPECT_TRUE(r->goal_reached);
  EXPECT_LT(r->goal_error_m, kGoalTolM);
}

TEST_F(ExperimentTest, ReverseRepeatHomesFromTheEndToTheOrigin) {
  engine::Result<RepeatRun> r =
      Repeat(*world_, *taught_, /*trim_levels=*/0,
             engine::RepeatDirection::kReverse, kRepeatSeed, ExactStart());

  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_NEAR(
      (r->repeat_path_in_world.front() - taught_->taught_path_in_world.back())
          .norm(),
      0.0, 0.05);
  EXPECT_TRUE(r->goal_reached);
  EXPECT_LT(r->goal_error_m, kGoalTolM);
  EXPECT_LT(r->path_error_m, kPathErrorBoundM);
  EXPECT_LT(
      (r->repeat_path_in_world.back() - taught_->taught_path_in_world.front())
          .norm(),
      kGoalTolM);
}

TEST_F(ExperimentTest, TrimOutsideTheMapHeightIsInvalid) {
  engine::Result<RepeatRun> r =
      Repeat(*world_, *taught_, taught_->map.height(),
             engine::RepeatDirection::kForward, kRepeatSeed, {});

  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, engine::ErrorCode::kInvalidArgument);
  EXPECT_EQ(r.error().pointer, "/trim");
}

TEST_F(ExperimentTest, RunsMuchFasterThanRealTime) {
  const std::clock_t cpu_start = std::clock();
  engine::Result<RepeatRun> r =
      Repeat(*world_, *taught_, /*trim_levels=*/0,
             engine::RepeatDirection::kForward, kRepeatSeed, {});
  const double cpu_s =
      static_cast<double>(std::clock() - cpu_start) / CLOCKS_PER_SEC;

  ASSERT_TRUE(r.has_value()) << r.error().message;
  // Judged on the CPU time the run used, not on its wall time: on a shared
  // machine the wall clock also counts the other processes' turns (a 2-core
  // box running other builds saw 18 s simulated take 18 s by the wall and
  // about 2 s of CPU, under ASan). Release makes some 20x; 5x still holds
  // with the sanitizers' slowdown.
  EXPECT_GT(r->sim_time_s, 5.0 * cpu_s)
      << r->sim_time_s << " s simulated in " << cpu_s << " s CPU ("
      << r->wall_time_s << " s wall)";
}

// Wraps SimCamera, counting the cameras made: stands in for a rendered one.
class CountingCamera final : public CameraSource {
 public:
  CountingCamera(Simulator& simulator, int& frames, const Clock& clock)
      : camera_(simulator), frames_(frames), clock_(clock) {}
  engine::Result<engine::Observation> Next(engine::Duration timeout) override {
    ++frames_;
    engine::Result<engine::Observation> o = camera_.Next(timeout);
    // The clock given to the factory is the simulated time of the frame.
    if (o) {
      EXPECT_EQ(clock_.Now(), o->stamp);
    }
    return o;
  }
  double rate_hz() const override { return camera_.rate_hz(); }

 private:
  SimCamera camera_;
  int& frames_;
  const Clock& clock_;
};

TEST_F(ExperimentTest, CameraFactoryReplacesTheDefaultCamera) {
  int cameras = 0;
  int frames = 0;
  ExperimentOptions options;
  engine::Timestamp first_stamp{};
  options.camera = [&](Simulator& simulator,
                       const Clock& clock) -> std::unique_ptr<CameraSource> {
    ++cameras;
    first_stamp = clock.Now();
    return std::make_unique<CountingCamera>(simulator, frames, clock);
  };

  engine::Result<RepeatRun> r =
      Repeat(*world_, *taught_, 0, engine::RepeatDirection::kForward,
             kRepeatSeed, options);
  engine::Result<RepeatRun> reference = Repeat(
      *world_, *taught_, 0, engine::RepeatDirection::kForward, kRepeatSeed, {});

  ASSERT_TRUE(r.has_value()) << r.error().message;
  ASSERT_TRUE(reference.has_value()) << reference.error().message;
  EXPECT_EQ(cameras, 1);
  EXPECT_EQ(first_stamp, engine::Timestamp{});
  EXPECT_EQ(frames, r->frames);
  // The same camera underneath: the same run, bit for bit.
  EXPECT_EQ(r->frames, reference->frames);
  EXPECT_EQ(r->path_error_m, reference->path_error_m);
}

TEST(ExperimentOptions, ValidateNamesTheField) {
  ExperimentOptions options;
  options.repeat_time_factor = 0.0;

  const engine::Status s = options.Validate();

  ASSERT_FALSE(s.has_value());
  EXPECT_EQ(s.error().pointer, "/repeat_time_factor");
  EXPECT_NE(s.error().message.find("repeat_time_factor must be > 0"),
            std::string::npos);
}

TEST_F(ExperimentTest, OffsetStartIsDrawnInTheDiscAndYawBandPerSeed) {
  ExperimentOptions options;  // defaults: 0.3 m, ±15°
  const PlanarPose& taught = taught_->world_from_start;
  double max_offset_m = 0.0;
  double max_yaw_rad = 0.0;
  std::vector<double> offsets;
  for (uint64_t seed = 1; seed <= 6; ++seed) {
    options.repeat_time_factor = 0.05;  // the start is what is tested
    engine::Result<RepeatRun> r =
        Repeat(*world_, *taught_, 0, engine::RepeatDirection::kForward,
               RepeatSeed(seed), options);
    ASSERT_TRUE(r.has_value()) << r.error().message;
    const double offset = std::hypot(r->world_from_start.x_m - taught.x_m,
                                     r->world_from_start.y_m - taught.y_m);
    const double yaw = std::abs(
        engine::WrapToPi(r->world_from_start.yaw_rad - taught.yaw_rad));
    EXPECT_LE(offset, options.start_offset_m + 1e-12);
    EXPECT_LE(yaw, options.start_yaw_rad + 1e-12);
    max_offset_m = std::max(max_offset_m, offset);
    max_yaw_rad = std::max(max_yaw_rad, yaw);
    offsets.push_back(offset);
    // The robot started there.
    EXPECT_NEAR(
        (r->repeat_path_in_world.front() -
         Eigen::Vector2d(r->world_from_start.x_m, r->world_from_start.y_m))
            .norm(),
        0.0, 0.05);
  }
  // Six draws: on when asked (not all tiny), and different per seed.
  EXPECT_GT(max_offset_m, 0.1);
  EXPECT_GT(max_yaw_rad, engine::DegToRad(5.0));
  EXPECT_NE(offsets[0], offsets[1]);
}

TEST_F(ExperimentTest, ZeroOffsetStartsExactlyAtTheTaughtPose) {
  ExperimentOptions options = ExactStart();
  options.repeat_time_factor = 0.05;

  engine::Result<RepeatRun> r = Repeat(
      *world_, *taught_, 0, engine::RepeatDirection::kReverse, 9, options);

  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_EQ(r->world_from_start.x_m, taught_->world_from_end.x_m);
  EXPECT_EQ(r->world_from_start.y_m, taught_->world_from_end.y_m);
  EXPECT_EQ(r->world_from_start.yaw_rad, taught_->world_from_end.yaw_rad);
}

TEST_F(ExperimentTest, ARunThatReachesNoViewframeHasNoViewframeError) {
  // Put down 2–3 m off the start, stopped after its first frame: no
  // viewframe can be reached.
  ExperimentOptions options = ExactStart();
  options.start_offset_m = 3.0;
  options.repeat_time_factor = 0.01;

  engine::Result<RepeatRun> r = Repeat(
      *world_, *taught_, 0, engine::RepeatDirection::kForward, 9, options);

  ASSERT_TRUE(r.has_value()) << r.error().message;
  ASSERT_GT(std::hypot(r->world_from_start.x_m - taught_->world_from_start.x_m,
                       r->world_from_start.y_m - taught_->world_from_start.y_m),
            1.5)
      << "the draw of this seed put the robot near the start";
  EXPECT_EQ(r->viewframes_reached, 0);
  EXPECT_TRUE(std::isnan(r->viewframe_error_m));
  EXPECT_LT(r->progress, 0.3);
  EXPECT_FALSE(r->goal_reached);
}

// The test room as the repeat finds it: a low crate (below the camera's
// view of the walls) across the first leg of the route, wall to table, too
// narrow a gap on either side for the robot's disc.
World BlockedTestWorld() {
  std::string text = TestWorldJson();
  text.replace(text.find("\"moving_objects\""), 0,
               R"("obstacles": [{"footprint_m": [[2.6, 0], [2.9, 0],
                   [2.9, 2.15], [2.6, 2.15]], "height_m": 0.3}],
               )");
  return ParseWorld(text).value();
}

TEST_F(ExperimentTest, ARepeatAgainstAnObstacleEndsBlockedNotAtTheTimeLimit) {
  const World blocked = BlockedTestWorld();

  engine::Result<RepeatRun> r =
      Repeat(blocked, *taught_, 0, engine::RepeatDirection::kForward,
             kRepeatSeed, ExactStart());

  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_EQ(r->final_mode, engine::RepeatMode::kBlocked);
  EXPECT_EQ(r->end, RepeatEnd::kFinished);
  EXPECT_FALSE(r->goal_reached);
  EXPECT_GE(r->collisions, 1);
  // Stopped at the crate: never past it, and well before the time limit.
  for (const Eigen::Vector2d& p : r->repeat_path_in_world)
    EXPECT_LT(p.x(), 2.6);
  EXPECT_LT(r->sim_time_s,
            ExperimentOptions{}.repeat_time_factor * taught_->sim_time_s);
}

TEST_F(ExperimentTest, ARepeatThatNeverHearsOfTheStallPushesOnToTheTimeLimit) {
  const World blocked = BlockedTestWorld();
  ExperimentOptions options = ExactStart();
  options.report_stalls = false;

  engine::Result<RepeatRun> r =
      Repeat(blocked, *taught_, 0, engine::RepeatDirection::kForward,
             kRepeatSeed, options);

  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_EQ(r->end, RepeatEnd::kTimeLimit);
  EXPECT_NE(r->final_mode, engine::RepeatMode::kBlocked);
  EXPECT_FALSE(r->goal_reached);
}

TEST(RepeatSeed, NoTwoTeachSeedsShareARepeatStream) {
  std::set<uint64_t> teach;
  std::set<uint64_t> repeat;
  for (uint64_t seed = 0; seed < 20000; ++seed) {
    teach.insert(seed);
    repeat.insert(RepeatSeed(seed));
  }
  EXPECT_EQ(repeat.size(), 20000u);
  // Not a small seed either: seed + 1000 would make the repeat of seed 1
  // the teach of seed 1001.
  for (uint64_t r : repeat) EXPECT_EQ(teach.count(r), 0u);
}

TEST(PathProgress, FurthestPointPassedWithinTheRadiusInOrder) {
  // A 10 m straight path.
  const std::vector<Eigen::Vector2d> taught = {{0, 0}, {5, 0}, {10, 0}};

  // Drove to x = 6 within 0.2 m: passed up to 6 + sqrt(0.5² - 0.2²).
  const std::vector<Eigen::Vector2d> half = {
      {0, 0.2}, {2, 0.2}, {4, 0.2}, {6, 0.2}};
  EXPECT_NEAR(PathProgress(taught, half, engine::RepeatDirection::kForward),
              (6.0 + std::sqrt(0.25 - 0.04)) / 10.0, 1e-12);
  // Reverse: measured from the end; a run that stays near the start (its
  // goal) without driving there has passed nothing.
  const std::vector<Eigen::Vector2d> at_start = {{0, 0.2}, {0.3, 0.2}};
  EXPECT_NEAR(PathProgress(taught, at_start, engine::RepeatDirection::kReverse),
              0.0, 1e-12);
  // Too far off the path: nothing passed.
  const std::vector<Eigen::Vector2d> off = {{0, 0.8}, {10, 0.8}};
  EXPECT_EQ(PathProgress(taught, off, engine::RepeatDirection::kForward), 0.0);
  // The whole way.
  const std::vector<Eigen::Vector2d> all = {
      {0, 0}, {3, 0}, {6, 0}, {9, 0}, {10, 0}};
  EXPECT_DOUBLE_EQ(PathProgress(taught, all, engine::RepeatDirection::kForward),
                   1.0);
}

TEST(PathProgress, ARouteThatComesBackDoesNotCountItsEndAtTheStart) {
  // Out 4 m and back beside it: the end is 0.3 m from the start.
  const std::vector<Eigen::Vector2d> taught = {
      {0, 0}, {4, 0}, {4, 0.3}, {0, 0.3}};
  const std::vector<Eigen::Vector2d> stayed = {{0, 0.1}, {0.2, 0.1}};

  EXPECT_LT(PathProgress(taught, stayed, engine::RepeatDirection::kForward),
            0.1);
}

TEST(PathProgress, ARunThatCutsACornerStillPassesTheRest) {
  // Two 8 m legs at a right angle; the run drives the diagonal from 4 m
  // before the corner to 4 m after it (5.7 m across, 8 m of path skipped).
  const std::vector<Eigen::Vector2d> taught = {{0, 0}, {8, 0}, {8, 8}};
  std::vector<Eigen::Vector2d> driven;
  for (double x = 0.0; x <= 4.0; x += 0.1) driven.push_back({x, 0.0});
  for (double u = 0.0; u <= 1.0; u += 0.02)
    driven.push_back({4.0 + 4.0 * u, 4.0 * u});
  for (double y = 4.0; y <= 8.0; y += 0.1) driven.push_back({8.0, y});

  EXPECT_NEAR(PathProgress(taught, driven, engine::RepeatDirection::kForward),
              1.0, 0.01);
}

TEST(DistanceToPolyline, MeasuresToTheNearestSegment) {
  const std::vector<Eigen::Vector2d> line = {{0, 0}, {2, 0}, {2, 2}};

  EXPECT_DOUBLE_EQ(DistanceToPolyline({1, 0.5}, line), 0.5);
  EXPECT_DOUBLE_EQ(DistanceToPolyline({3, 1}, line), 1.0);
  EXPECT_DOUBLE_EQ(DistanceToPolyline({-1, 0}, line), 1.0);
}

}  // namespace
}  // namespace ltnav::drivers::sim
