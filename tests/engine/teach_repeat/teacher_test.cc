#include "engine/teach_repeat/teacher.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>
#include <vector>

#include "engine/common/angles.h"
#include "engine/geometry/rotation.h"
#include "tests/engine/teach_repeat/planar_world.h"

namespace ltnav::engine {
namespace {

using test::PlanarPose2;
using test::PlanarWorld;
using test::PlanarWorldOptions;

constexpr double kRotationTolRad = DegToRad(0.5);
constexpr double kStoredBearingTolRad = DegToRad(1.0);
constexpr uint64_t kSeed = 11;

Teacher NewTeacher(const TeacherOptions& options = {}) {
  Result<Teacher> teacher = Teacher::Create(options, kSeed);
  EXPECT_TRUE(teacher.has_value()) << teacher.error().message;
  return std::move(teacher).value();
}

// Drives +x from 0 to length_m, 0.1 m per frame, while the heading swings
// ±amplitude_rad (the camera does not care where the robot faces).
std::vector<PlanarPose2> WigglingDrive(double length_m, double amplitude_rad) {
  std::vector<PlanarPose2> poses;
  for (double x = 0.0; x <= length_m + 1e-9; x += 0.1) {
    poses.push_back({x, 0.0, amplitude_rad * std::sin(x)});
  }
  return poses;
}

TEST(Teacher, IntegratesRotationIntoTheRouteFrame) {
  PlanarWorld world(PlanarWorldOptions{});
  Teacher teacher = NewTeacher();
  double worst_rad = 0.0;

  for (const PlanarPose2& p : WigglingDrive(8.0, /*amplitude_rad=*/0.8)) {
    Result<TeachStep> step = teacher.Observe(world.Observe(p, 0.0));
    ASSERT_TRUE(step.has_value()) << step.error().message;
    const Eigen::Matrix3d truth = RotationFromRollPitchYaw(0.0, 0.0, p.yaw_rad);
    worst_rad =
        std::max(worst_rad, RotationDistance(step->route_from_body, truth));
  }

  EXPECT_LT(worst_rad, kRotationTolRad);
}

// Only near landmarks (an enclosed place, nothing far): their parallax
// between viewframes is what Z∞'s rotation alone partly takes for a
// rotation. Refined as ground motion, the route frame holds.
TEST(Teacher, GroundMotionHoldsTheRouteFrameWithoutFarLandmarks) {
  PlanarWorldOptions world_options;
  world_options.far_count = 0;
  world_options.near_min_m = 0.8;
  world_options.near_max_m = 3.0;
  double worst_rad[2] = {0.0, 0.0};
  for (int ground = 0; ground < 2; ++ground) {
    PlanarWorld world(world_options);
    TeacherOptions options;
    options.ground_motion = ground == 1;
    Teacher teacher = NewTeacher(options);
    for (const PlanarPose2& p : WigglingDrive(8.0, /*amplitude_rad=*/0.8)) {
      Result<TeachStep> step = teacher.Observe(world.Observe(p, 0.0));
      ASSERT_TRUE(step.has_value()) << step.error().message;
      const Eigen::Matrix3d truth =
          RotationFromRollPitchYaw(0.0, 0.0, p.yaw_rad);
      worst_rad[ground] = std::max(
          worst_rad[ground], RotationDistance(step->route_from_body, truth));
    }
  }
  std::printf(
      "worst route-frame error: Z-inf rotation %.3f deg, ground "
      "motion %.3f deg\n",
      RadToDeg(worst_rad[0]), RadToDeg(worst_rad[1]));
  EXPECT_LT(worst_rad[1], DegToRad(1.0));
}

TEST(Teacher, StoresBearingsRotationCompensatedAtTheViewframe) {
  PlanarWorld world(PlanarWorldOptions{});
  Teacher teacher = NewTeacher();
  for (const PlanarPose2& p : WigglingDrive(8.0, /*amplitude_rad=*/0.8)) {
    ASSERT_TRUE(teacher.Observe(world.Observe(p, 0.0), test::Position(p)));
  }

  Result<LtMap> map = teacher.Finish();

  ASSERT_TRUE(map.has_value()) << map.error().message;
  ASSERT_GE(map->viewframe_count(), 3);
  // Landmarks of each end node were measured at that viewframe; identify
  // each by its nearest true descriptor.
  std::vector<double> errors;
  for (int k = 0; k < map->viewframe_count(); ++k) {
    const Viewframe& v = map->viewframe(k);
    ASSERT_TRUE(v.has_position);
    for (const Landmark& l : map->node_landmarks(v.end_node)) {
      int best = -1;
      int best_bits = 513;
      for (size_t i = 0; i < world.landmarks().size(); ++i) {
        const int d =
            HammingDistance(l.descriptor, world.landmarks()[i].descriptor);
        if (d < best_bits) best_bits = d, best = static_cast<int>(i);
      }
      const Eigen::Vector3d truth =
          world.landmarks()[best].position_m - v.position_in_route;
      errors.push_back(AngleBetween(l.bearing_in_route(), truth));
    }
  }
  ASSERT_FALSE(errors.empty());
  std::nth_element(errors.begin(), errors.begin() + errors.size() / 2,
                   errors.end());
  EXPECT_LT(errors[errors.size() / 2], kStoredBearingTolRad);
}

// The camera view while teaching (Fig. 5): the landmarks Z∞ used against
// the last viewframe, far ones where the viewframe saw them once derotated,
// near ones displaced away from the direction back to the viewframe.
TEST(Teacher, ReportsTheLandmarksZinfUsedAgainstTheLastViewframe) {
  PlanarWorld world(PlanarWorldOptions{});
  Teacher teacher = NewTeacher();
  std::optional<PlanarPose2> at_viewframe;
  int checked = 0;
  for (const PlanarPose2& p : WigglingDrive(4.0, /*amplitude_rad=*/0.5)) {
    Result<TeachStep> step = teacher.Observe(world.Observe(p, 0.0));
    ASSERT_TRUE(step.has_value());
    if (step->viewframe_added) {
      at_viewframe = p;
      continue;
    }
    if (!at_viewframe || std::hypot(p.x_m - at_viewframe->x_m,
                                    p.y_m - at_viewframe->y_m) < 0.15) {
      continue;
    }
    const Eigen::Vector3d back_in_world(at_viewframe->x_m - p.x_m,
                                        at_viewframe->y_m - p.y_m, 0.0);
    const Eigen::Vector3d back =
        (RotationFromRollPitchYaw(0.0, 0.0, p.yaw_rad).transpose() *
         back_in_world)
            .normalized();
    int far = 0, near = 0, near_away = 0;
    for (const UsedLandmark& u : step->used) {
      if (u.far) {
        ++far;
        EXPECT_LT(AngleBetween(u.bearing_in_body, u.taught_in_body),
                  DegToRad(2.0));
      } else {
        ++near;
        near_away += back.dot(u.taught_in_body) < back.dot(u.bearing_in_body);
      }
    }
    EXPECT_GE(far, 20);
    if (near >= 10) {
      EXPECT_GE(near_away, near * 9 / 10) << near_away << " of " << near;
      ++checked;
    }
  }
  EXPECT_GE(checked, 5);
}

TEST(Teacher, TurningOnTheSpotAddsNoViewframe) {
  PlanarWorldOptions steady;
  steady.dropout = 0.0;  // no track ends: only δ_t could trigger
  PlanarWorld world(steady);
  Teacher teacher = NewTeacher();
  int added = 0;

  for (int i = 0; i < 60; ++i) {
    const PlanarPose2 p{0.0, 0.0, WrapToPi(2.0 * kPi * i / 60.0)};
    Result<TeachStep> step = teacher.Observe(world.Observe(p, 0.0));
    ASSERT_TRUE(step.has_value());
    added += step->viewframe_added ? 1 : 0;
  }

  EXPECT_EQ(added, 1);  // the first, at the second frame
}

TEST(Teacher, SmallerThresholdTriggersMoreViewframes) {
  int counts[2] = {0, 0};
  const double thresholds[2] = {2e-5, 2e-6};

  for (int t = 0; t < 2; ++t) {
    PlanarWorld world(PlanarWorldOptions{});
    TeacherOptions options;
    options.delta_t_threshold = thresholds[t];
    Teacher teacher = NewTeacher(options);
    for (const PlanarPose2& p : WigglingDrive(8.0, 0.3)) {
      ASSERT_TRUE(teacher.Observe(world.Observe(p, 0.0)));
    }
    counts[t] = teacher.map().viewframe_count();
  }

  EXPECT_GE(counts[0], 3);
  EXPECT_GT(counts[1], counts[0]);
}

// The same straight 6 m drive, framed two ways: evenly (0.1 m per frame)
// and as a teleop teach on a loaded machine frames it (the robot stands
// for 40 frames at the start, every 1.5 m and at the end, and creeps at
// 1 cm per frame over one metre). Spacing must follow the scene, not how
// many frames were taken: with a detector that misses a landmark in 30 %
// of the frames, tracks end (three misses in a row) while the robot
// stands, and counting only the viewframe's landmarks whose track still
// runs added a viewframe every ~10 frames there.
std::vector<PlanarPose2> StopAndGoDrive(double length_m) {
  std::vector<PlanarPose2> poses;
  const auto stand = [&poses](double x) {
    for (int i = 0; i < 40; ++i) poses.push_back({x, 0.0, 0.0});
  };
  stand(0.0);
  double x = 0.0;
  double next_stop = 1.5;
  while (x < length_m - 1e-9) {
    x = std::min(length_m, x + (x >= 2.0 && x < 3.0 ? 0.01 : 0.1));
    poses.push_back({x, 0.0, 0.0});
    if (x >= next_stop) {
      stand(x);
      next_stop += 1.5;
    }
  }
  stand(x);
  return poses;
}

TEST(Teacher, SpacingDoesNotDependOnHowTheDriveIsFramed) {
  PlanarWorldOptions flaky;
  flaky.dropout = 0.3;
  int counts[2] = {0, 0};
  const std::vector<PlanarPose2> drives[2] = {WigglingDrive(6.0, 0.0),
                                              StopAndGoDrive(6.0)};
  for (int d = 0; d < 2; ++d) {
    PlanarWorld world(flaky);
    Teacher teacher = NewTeacher();
    for (const PlanarPose2& p : drives[d]) {
      Result<TeachStep> step = teacher.Observe(world.Observe(p, 0.0));
      ASSERT_TRUE(step.has_value()) << step.error().message;
    }
    Result<LtMap> map = teacher.Finish();
    ASSERT_TRUE(map.has_value()) << map.error().message;
    counts[d] = map->viewframe_count();
  }
  std::printf("viewframes: even %d, stop and go (%zu frames) %d\n", counts[0],
              drives[1].size(), counts[1]);
  EXPECT_GE(counts[0], 3);
  EXPECT_LE(counts[1], counts[0] + counts[0] / 4 + 1);
}

// A robot that stands while its tracks end and start again (a detector
// that misses a landmark in 30 % of the frames): each landmark of the first
// viewframe that is re-identified by descriptor is the landmark stored
// there, so the goal viewframe stores it under the same id (it stays in
// its node) instead of as a second copy. Without keeping the id, a
// re-identified track entered the map again as a new landmark.
TEST(Teacher, ReidentifiedLandmarkKeepsItsMapId) {
  PlanarWorldOptions flaky;
  flaky.dropout = 0.3;
  const auto copies = [&flaky](bool keep_id) {
    PlanarWorld world(flaky);
    TeacherOptions options;
    options.reidentified_keep_id = keep_id;
    Teacher teacher = NewTeacher(options);
    for (int i = 0; i < 60; ++i) {
      EXPECT_TRUE(teacher.Observe(world.Observe({0.0, 0.0, 0.0}, 0.0)));
    }
    Result<LtMap> map = teacher.Finish();
    EXPECT_TRUE(map.has_value()) << map.error().message;
    EXPECT_GE(map->viewframe_count(), 2);
    // Each stored landmark is the world's landmark of the nearest
    // descriptor (2 % bit noise: ~10 bits off, unrelated ones ~256).
    std::vector<int> stored(world.landmarks().size(), 0);
    for (int n = 0; n < map->node_count(); ++n) {
      for (const Landmark& l : map->node_landmarks(n)) {
        for (size_t w = 0; w < world.landmarks().size(); ++w) {
          if (HammingDistance(l.descriptor, world.landmarks()[w].descriptor) <
              100) {
            ++stored[w];
          }
        }
      }
    }
    int twice = 0;
    for (int c : stored) twice += c > 1 ? 1 : 0;
    return twice;
  };
  const int kept = copies(true);
  const int not_kept = copies(false);
  std::printf("landmarks stored twice: keeping the id %d, not %d\n", kept,
              not_kept);
  EXPECT_EQ(kept, 0);
  EXPECT_GT(not_kept, 10);
}

TEST(Teacher, RejectsLandmarksNotSeenInThePreviousImage) {
  PlanarWorld world(PlanarWorldOptions{});
  Teacher teacher = NewTeacher();
  std::vector<Descriptor> volatile_descriptors;
  std::uniform_real_distribution<double> u(-1.0, 1.0);

  for (const PlanarPose2& p : WigglingDrive(6.0, 0.3)) {
    Observation o = world.Observe(p, 0.0);
    for (int i = 0; i < 40; ++i) {  // seen once, never again
      LandmarkObservation l;
      l.bearing_in_body =
          Eigen::Vector3d(u(world.random()), u(world.random()), 0.3)
              .normalized();
      l.descriptor = world.RandomDescriptor();
      volatile_descriptors.push_back(l.descriptor);
      o.landmarks.push_back(l);
    }
    ASSERT_TRUE(teacher.Observe(o));
  }
  Result<LtMap> map = teacher.Finish();

  ASSERT_TRUE(map.has_value());
  int stored_volatile = 0;
  for (int n = 0; n < map->node_count(); ++n) {
    for (const Landmark& l : map->node_landmarks(n)) {
      for (const Descriptor& d : volatile_descriptors) {
        stored_volatile += l.descriptor == d ? 1 : 0;
      }
    }
  }
  EXPECT_EQ(stored_volatile, 0);
  EXPECT_GT(map->Memory().landmark_count, 0);
}

TEST(Teacher, OnlineBudgetKeepsTheMapWithinIt) {
  // A long corridor with short sight: the map grows along the route.
  PlanarWorldOptions long_corridor;
  long_corridor.near_count = 1200;
  long_corridor.x_max_m = 32.0;
  long_corridor.max_range_m = 5.0;
  int64_t full_bytes = 0;
  int64_t first_bytes = 0;
  {
    PlanarWorld world(long_corridor);
    Teacher teacher = NewTeacher();
    for (const PlanarPose2& p : WigglingDrive(28.0, 0.3)) {
      ASSERT_TRUE(teacher.Observe(world.Observe(p, 0.0)));
      if (first_bytes == 0) first_bytes = teacher.map().Memory().total_bytes();
    }
    Result<LtMap> map = teacher.Finish();
    ASSERT_TRUE(map.has_value());
    full_bytes = map->Memory().total_bytes();
  }
  ASSERT_GT(full_bytes * 6 / 10, 2 * first_bytes);  // room to prune into
  PlanarWorld world(long_corridor);
  TeacherOptions options;
  options.map.budget_bytes = full_bytes * 6 / 10;
  Teacher teacher = NewTeacher(options);

  for (const PlanarPose2& p : WigglingDrive(28.0, 0.3)) {
    Result<TeachStep> step = teacher.Observe(world.Observe(p, 0.0));
    ASSERT_TRUE(step.has_value()) << step.error().message;
    EXPECT_LE(teacher.map().Memory().total_bytes(), options.map.budget_bytes);
  }
  Result<LtMap> map = teacher.Finish();

  ASSERT_TRUE(map.has_value()) << map.error().message;
  EXPECT_LE(map->Memory().total_bytes(), options.map.budget_bytes);
  EXPECT_GE(map->viewframe_count(), 2);
}

TEST(Teacher, FinishNeedsTwoFrames) {
  PlanarWorld world(PlanarWorldOptions{});
  Teacher teacher = NewTeacher();
  ASSERT_TRUE(teacher.Observe(world.Observe({}, 0.0)));

  Result<LtMap> map = teacher.Finish();

  ASSERT_FALSE(map.has_value());
  EXPECT_EQ(map.error().code, ErrorCode::kFailedPrecondition);
}

TEST(Teacher, HoldingMissedTracksGrowsADeeperTree) {
  PlanarWorldOptions flickering;
  flickering.dropout = 0.15;  // a landmark is missed every few frames
  int heights[2] = {0, 0};
  const int held[2] = {0, 3};

  for (int h = 0; h < 2; ++h) {
    PlanarWorld world(flickering);
    TeacherOptions options;
    options.max_missed_frames = held[h];
    Teacher teacher = NewTeacher(options);
    for (const PlanarPose2& p : WigglingDrive(10.0, 0.3)) {
      ASSERT_TRUE(teacher.Observe(world.Observe(p, 0.0)));
    }
    Result<LtMap> map = teacher.Finish();
    ASSERT_TRUE(map.has_value()) << map.error().message;
    heights[h] = map->height();
  }

  EXPECT_GE(heights[1], heights[0] + 2);
}

// Teaches +x from 0 to 5 m with a wiggling heading, as interrupted.
LtMap InterruptedTeach(PlanarWorld& world) {
  Teacher teacher = NewTeacher();
  for (const PlanarPose2& p : WigglingDrive(5.0, /*amplitude_rad=*/0.3)) {
    EXPECT_TRUE(teacher.Observe(world.Observe(p, 0.0), test::Position(p)));
  }
  // What the database holds: a snapshot, restored.
  Result<LtMap> restored = LtMap::FromSnapshot(teacher.map().Snapshot());
  EXPECT_TRUE(restored.has_value()) << restored.error().message;
  return std::move(restored).value();
}

TEST(Teacher, ResumeKeepsViewframesAndReestablishesTheRotation) {
  PlanarWorld world(PlanarWorldOptions{});
  LtMap partial = InterruptedTeach(world);
  const int before = partial.viewframe_count();
  ASSERT_GE(before, 2);
  Result<Teacher> resumed =
      Teacher::Resume(TeacherOptions{}, std::move(partial), kSeed);
  ASSERT_TRUE(resumed.has_value()) << resumed.error().message;
  double worst_rad = 0.0;

  // Restarted near the last viewframe, turned by 1 rad: the route frame
  // must be found again from the map alone.
  for (double x = 5.0; x <= 10.0 + 1e-9; x += 0.1) {
    const PlanarPose2 p{x, 0.0, 1.0 + 0.3 * std::sin(x)};
    Result<TeachStep> step =
        resumed->Observe(world.Observe(p, 0.0), test::Position(p));
    ASSERT_TRUE(step.has_value()) << step.error().message;
    const Eigen::Matrix3d truth = RotationFromRollPitchYaw(0.0, 0.0, p.yaw_rad);
    worst_rad =
        std::max(worst_rad, RotationDistance(step->route_from_body, truth));
  }
  Result<LtMap> map = resumed->Finish();

  ASSERT_TRUE(map.has_value()) << map.error().message;
  EXPECT_LT(worst_rad, kRotationTolRad);
  EXPECT_GT(map->viewframe_count(), before + 2);
  ASSERT_TRUE(map->CheckInvariants()) << map->CheckInvariants().error().message;
  // Viewframes in travel order, the resumed ones after the kept ones.
  for (int k = 1; k < map->viewframe_count(); ++k) {
    EXPECT_GT(map->viewframe(k).position_in_route.x(),
              map->viewframe(k - 1).position_in_route.x() - 0.05);
  }
}

TEST(Teacher, ResumeRejectsACompleteMap) {
  PlanarWorld world(PlanarWorldOptions{});
  Teacher teacher = NewTeacher();
  for (const PlanarPose2& p : WigglingDrive(3.0, 0.3)) {
    ASSERT_TRUE(teacher.Observe(world.Observe(p, 0.0)));
  }
  Result<LtMap> map = teacher.Finish();
  ASSERT_TRUE(map.has_value());

  Result<Teacher> resumed =
      Teacher::Resume(TeacherOptions{}, std::move(map).value(), kSeed);

  ASSERT_FALSE(resumed.has_value());
  EXPECT_EQ(resumed.error().code, ErrorCode::kFailedPrecondition);
}

// Odometry as the base reports it: the true pose plus a yaw that drifts.
TeachOdometry WheelsAt(const PlanarPose2& p, double yaw_drift_rad) {
  return TeachOdometry{p.x_m, p.y_m, p.yaw_rad + yaw_drift_rad};
}

TEST(Teacher, OdometrySpacesViewframesByDistanceDriven) {
  int counts[2] = {0, 0};
  for (int with_odometry = 0; with_odometry < 2; ++with_odometry) {
    PlanarWorld world(PlanarWorldOptions{});
    TeacherOptions options;
    options.delta_t_threshold = 2e-6;  // a viewframe every frame or two
    options.min_viewframe_spacing_m = 0.5;
    options.max_viewframe_spacing_m = 2.0;
    Teacher teacher = NewTeacher(options);
    std::optional<Eigen::Vector3d> last;
    double closest_m = 1e9;
    for (const PlanarPose2& p : WigglingDrive(8.0, 0.3)) {
      const std::optional<TeachOdometry> odometry =
          with_odometry ? std::optional(WheelsAt(p, 0.0)) : std::nullopt;
      Result<TeachStep> step = teacher.Observe(
          world.Observe(p, 0.0), Eigen::Vector3d(p.x_m, p.y_m, 0.0), odometry);
      ASSERT_TRUE(step.has_value()) << step.error().message;
      if (step->viewframe_added) {
        if (last) {
          closest_m = std::min(
              closest_m, (*last - Eigen::Vector3d(p.x_m, p.y_m, 0.0)).norm());
        }
        last = Eigen::Vector3d(p.x_m, p.y_m, 0.0);
      }
    }
    counts[with_odometry] = teacher.map().viewframe_count();
    if (with_odometry) {
      EXPECT_GE(closest_m, 0.5 - 1e-9);
    }
  }
  EXPECT_GT(counts[0], 20);  // δ_t alone
  EXPECT_LE(counts[1], 8.0 / 0.5 + 1);
  EXPECT_GE(counts[1], 8.0 / 2.0);
}

// The route frame follows the landmarks, not the wheels: odometry whose
// yaw drifts slowly (within the gate per frame) leaves it untouched.
TEST(Teacher, RouteFrameIgnoresSlowOdometryDrift) {
  PlanarWorld world(PlanarWorldOptions{});
  TeacherOptions options;
  options.use_odometry_yaw = true;
  Teacher teacher = NewTeacher(options);
  double worst_rad = 0.0;
  double drift = 0.0;
  for (const PlanarPose2& p : WigglingDrive(8.0, 0.8)) {
    drift += DegToRad(0.5);  // 40° by the end
    Result<TeachStep> step = teacher.Observe(world.Observe(p, 0.0),
                                             std::nullopt, WheelsAt(p, drift));
    ASSERT_TRUE(step.has_value()) << step.error().message;
    const Eigen::Matrix3d truth = RotationFromRollPitchYaw(0.0, 0.0, p.yaw_rad);
    worst_rad =
        std::max(worst_rad, RotationDistance(step->route_from_body, truth));
  }
  EXPECT_LT(worst_rad, kRotationTolRad);
}

TEST(Teacher, RejectsNonFiniteOdometry) {
  PlanarWorld world(PlanarWorldOptions{});
  Teacher teacher = NewTeacher();
  Result<TeachStep> step =
      teacher.Observe(world.Observe({0.0, 0.0, 0.0}, 0.0), std::nullopt,
                      TeachOdometry{0.0, std::nan(""), 0.0});
  ASSERT_FALSE(step.has_value());
  EXPECT_EQ(step.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(step.error().pointer, "/odometry");
}

// Out along the corridor, round on the spot and back past the start: 0.1 m
// per frame, the wheels exact.
std::vector<PlanarPose2> OutAndBack(double length_m) {
  std::vector<PlanarPose2> poses;
  for (double x = 0.0; x <= length_m + 1e-9; x += 0.1)
    poses.push_back({x, 0.0, 0.0});
  for (int i = 1; i <= 31; ++i)
    poses.push_back({length_m, 0.0, std::min(kPi - 1e-3, 0.1 * i)});
  for (double x = length_m - 0.1; x >= -1.0 - 1e-9; x -= 0.1)
    poses.push_back({x, 0.0, kPi - 1e-3});
  return poses;
}

// Near landmarks only, sparse and noisy, without the route window: the
// chained route frame drifts on the way out and back. Back at the start, the
// start's landmarks are matched again and the route frame turns to the yaw
// they give, so the teach ends nearer the truth than without loop closure.
TEST(Teacher, LoopClosureTurnsTheRouteFrameBackToTheStart) {
  PlanarWorldOptions world_options;
  world_options.near_count = 200;
  world_options.far_count = 0;
  world_options.bearing_noise_rad = 0.006;
  double end_error_rad[2] = {0.0, 0.0};
  int closed = 0;
  int most_inliers = 0;
  for (int on = 0; on < 2; ++on) {
    PlanarWorld world(world_options);
    TeacherOptions options;
    options.route_window_refinement = false;
    options.loop_closure = on == 1;
    Teacher teacher = NewTeacher(options);
    for (const PlanarPose2& p : OutAndBack(10.0)) {
      Result<TeachStep> step = teacher.Observe(world.Observe(p, 0.0),
                                               std::nullopt, WheelsAt(p, 0.0));
      ASSERT_TRUE(step.has_value()) << step.error().message;
      end_error_rad[on] =
          std::abs(AngleDiff(YawOfRotation(step->route_from_body), p.yaw_rad));
      if (on == 1 && step->loop_closed) {
        ++closed;
        most_inliers = std::max(most_inliers, step->loop_inliers);
      }
    }
  }
  std::printf(
      "end yaw error without loop closure %.2f°, with %.2f° (%d "
      "viewframes closed, up to %d inliers)\n",
      RadToDeg(end_error_rad[0]), RadToDeg(end_error_rad[1]), closed,
      most_inliers);
  EXPECT_GT(closed, 0);
  EXPECT_GE(most_inliers, TeacherOptions{}.loop_closure_min_matches);
  EXPECT_LT(end_error_rad[1], end_error_rad[0]);
  EXPECT_LT(end_error_rad[1], DegToRad(0.5));
}

// A detector that finds each landmark in only half the frames: most of a
// viewframe's landmarks were not seen in the previous image, so the map does
// not keep them. With window_all_landmarks the route window sees them too
// (re-identified by descriptor against its older viewframes) and ties more
// landmarks across its viewframes; the route frame holds either way.
TEST(Teacher, WindowSeesEveryLandmarkOfTheViewframe) {
  PlanarWorldOptions world_options;
  world_options.dropout = 0.5;
  int shared[2] = {0, 0};
  double worst_rad[2] = {0.0, 0.0};
  for (int all = 0; all < 2; ++all) {
    PlanarWorld world(world_options);
    TeacherOptions options;
    options.window_all_landmarks = all == 1;
    Teacher teacher = NewTeacher(options);
    for (const PlanarPose2& p : WigglingDrive(6.0, 0.8)) {
      Result<TeachStep> step = teacher.Observe(world.Observe(p, 0.0),
                                               std::nullopt, WheelsAt(p, 0.0));
      ASSERT_TRUE(step.has_value()) << step.error().message;
      shared[all] += step->window_landmarks;
      worst_rad[all] = std::max(
          worst_rad[all],
          RotationDistance(step->route_from_body,
                           RotationFromRollPitchYaw(0.0, 0.0, p.yaw_rad)));
    }
  }
  std::printf(
      "window landmarks summed over the viewframes: kept only %d, all %d; "
      "worst %.2f / %.2f deg\n",
      shared[0], shared[1], RadToDeg(worst_rad[0]), RadToDeg(worst_rad[1]));
  EXPECT_GT(shared[1], shared[0]);
  EXPECT_LT(worst_rad[1], DegToRad(1.0));
}

TEST(TeacherOptions, ValidateNamesTheField) {
  TeacherOptions options;
  options.delta_t_threshold = 0.0;
  EXPECT_EQ(options.Validate().error().pointer, "/delta_t_threshold");

  options = TeacherOptions{};
  options.zinf.min_matches = -1;
  const Status zinf = options.Validate();
  ASSERT_FALSE(zinf.has_value());
  EXPECT_EQ(zinf.error().pointer.rfind("/zinf", 0), 0u);

  options = TeacherOptions{};
  options.min_viewframe_spacing_m = 1.0;
  options.max_viewframe_spacing_m = 0.5;
  EXPECT_EQ(options.Validate().error().pointer, "/max_viewframe_spacing_m");
  options = TeacherOptions{};
  options.route_link_min_matches = 0;
  EXPECT_EQ(options.Validate().error().pointer, "/route_link_min_matches");
  options = TeacherOptions{};
  options.route_link_gate_rad = 0.0;
  EXPECT_EQ(options.Validate().error().pointer, "/route_link_gate_rad");
  options = TeacherOptions{};
  options.loop_closure_radius_m = 0.0;
  EXPECT_EQ(options.Validate().error().pointer, "/loop_closure_radius_m");
  options = TeacherOptions{};
  options.loop_closure_min_far_inliers = -1;
  EXPECT_EQ(options.Validate().error().pointer,
            "/loop_closure_min_far_inliers");
}

}  // namespace
}  // namespace ltnav::engine
