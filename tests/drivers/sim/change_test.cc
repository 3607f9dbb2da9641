#include "drivers/sim/change.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "drivers/sim/descriptor_model.h"
#include "drivers/sim/omni_camera.h"
#include "engine/common/angles.h"
#include "tests/drivers/sim/test_world.h"
#include "tests/support/source_dir.h"

namespace ltnav::drivers::sim {
namespace {

World IndoorLab() {
  const std::string dir = ltnav::test::SourceDir() + "/drivers/sim/worlds";
  return LoadWorldFile(FindWorldFile("indoor-lab", {dir}).value()).value();
}

bool SameLandmarks(const World& a, const World& b) {
  if (a.landmarks.size() != b.landmarks.size()) return false;
  for (size_t i = 0; i < a.landmarks.size(); ++i) {
    const WorldLandmark& x = a.landmarks[i];
    const WorldLandmark& y = b.landmarks[i];
    if (x.position_m != y.position_m || x.stability != y.stability ||
        x.descriptor != y.descriptor)
      return false;
  }
  return true;
}

TEST(ChangeLevel, ParsesItsNamesAndNamesABadOne) {
  EXPECT_EQ(ParseChangeLevel("none").value(), ChangeLevel::kNone);
  EXPECT_EQ(ParseChangeLevel("mild").value(), ChangeLevel::kMild);
  EXPECT_EQ(ParseChangeLevel("strong").value(), ChangeLevel::kStrong);
  const auto bad = ParseChangeLevel("wild");
  ASSERT_FALSE(bad.has_value());
  EXPECT_NE(bad.error().message.find("'wild'"), std::string::npos);
}

TEST(ChangeOptions, ValidateNamesTheField) {
  ChangeOptions c;
  c.relit_share = 1.5;
  const engine::Status s = c.Validate("/change");
  ASSERT_FALSE(s.has_value());
  EXPECT_EQ(s.error().pointer, "/change/relit_share");
  EXPECT_TRUE(ChangeFor(ChangeLevel::kMild).Validate().has_value());
  EXPECT_TRUE(ChangeFor(ChangeLevel::kStrong).Validate().has_value());
}

TEST(ChangedWorld, NoneChangesNothing) {
  const World world = IndoorLab();
  const ChangeOptions none = ChangeFor(ChangeLevel::kNone);

  const World changed = ChangedWorld(world, none, 7);
  const World timetabled = TimetabledWorld(world, none, 7);
  const OmniCameraOptions nominal;
  const OmniCameraOptions sensor = SensorFor(nominal, none, 7, 8);

  EXPECT_TRUE(SameLandmarks(world, changed));
  EXPECT_EQ(changed.obstacles.size(), world.obstacles.size());
  EXPECT_EQ(timetabled.moving_objects[0].phase_s,
            world.moving_objects[0].phase_s);
  EXPECT_EQ(sensor.bearing_noise_rad, nominal.bearing_noise_rad);
  EXPECT_EQ(sensor.mirror_centre_offset_px, 0.0);
  EXPECT_EQ(sensor.elevation_scale_error, 0.0);
  EXPECT_EQ(sensor.floor_tilt_max_rad, 0.0);
  EXPECT_FALSE(sensor.moving_objects_occlude);
  EXPECT_FALSE(none.calibrated_descriptors);
  EXPECT_EQ(none.command_latency_frames, 0);
}

TEST(ChangedWorld, MildRelightsAShareAndMovesOrRemovesFurniture) {
  const World world = IndoorLab();
  const ChangeOptions mild = ChangeFor(ChangeLevel::kMild);
  int static_count = 0;
  int relit = 0;
  int moved_or_removed_clusters = 0;
  for (uint64_t seed = 1; seed <= 8; ++seed) {
    const World changed = ChangedWorld(world, mild, seed);
    std::vector<int> cluster_changed(world.landmarks.size(), 0);
    for (size_t i = 0; i < world.landmarks.size(); ++i) {
      const WorldLandmark& a = world.landmarks[i];
      const WorldLandmark& b = changed.landmarks[i];
      if (a.moving_object >= 0) continue;
      ++static_count;
      if (a.descriptor != b.descriptor) ++relit;
      if (a.kind == LandmarkKind::kCluster &&
          (a.position_m != b.position_m || b.stability == 0.0))
        cluster_changed[static_cast<size_t>(a.generator)] = 1;
      // Only furniture moves.
      if (a.kind != LandmarkKind::kCluster) {
        EXPECT_EQ(a.position_m, b.position_m);
      }
    }
    for (int c : cluster_changed) moved_or_removed_clusters += c;
    // A moved cluster takes its obstacle along; a removed one leaves none.
    EXPECT_LE(changed.obstacles.size(), world.obstacles.size());
  }
  const double share = static_cast<double>(relit) / static_count;
  std::printf(
      "mild: %.3f of static landmarks relit; %d of %d clusters "
      "moved or removed over 8 seeds\n",
      share, moved_or_removed_clusters, 6 * 8);
  EXPECT_NEAR(share, mild.relit_share, 0.02);
  // 25 % of 6 clusters × 8 seeds = 12 expected.
  EXPECT_GE(moved_or_removed_clusters, 5);
  EXPECT_LE(moved_or_removed_clusters, 22);
}

// The smallest distance from furniture `generator`'s solids to the
// polylines of the world's teach paths (sampled every 2 cm).
double GapToTheRoute(const World& world, int32_t generator) {
  double gap = 1e9;
  for (const TeachPath& path : world.teach_paths) {
    for (size_t i = 0; i + 1 < path.waypoints_m.size(); ++i) {
      const Eigen::Vector2d a = path.waypoints_m[i];
      const Eigen::Vector2d b = path.waypoints_m[i + 1];
      for (double f = 0.0; f <= 1.0; f += 0.02 / (b - a).norm()) {
        for (const Solid& solid : world.solids) {
          if (solid.generator == generator)
            gap = std::min(gap, SignedDistance(solid, a + f * (b - a)));
        }
      }
    }
  }
  return gap;
}

// How many (seed, cluster) moves brought furniture closer to the route than
// min(where it stood, clearance), with every cluster moved 0.8 m.
int WalkwayIntrusions(double walkway_clearance_m, double clearance_m) {
  const World world = IndoorLab();
  ChangeOptions change = ChangeFor(ChangeLevel::kMild);
  change.cluster_moved_share = 1.0;
  change.cluster_removed_share = 0.0;
  change.moved_min_m = 0.8;
  change.walkway_clearance_m = walkway_clearance_m;
  std::vector<int32_t> generators;
  for (const Solid& solid : world.solids) {
    if (solid.generator >= 0 && std::find(generators.begin(), generators.end(),
                                          solid.generator) == generators.end())
      generators.push_back(solid.generator);
  }
  int intrusions = 0;
  for (uint64_t seed = 1; seed <= 20; ++seed) {
    const World changed = ChangedWorld(world, change, seed);
    for (const int32_t g : generators) {
      const double before = GapToTheRoute(world, g);
      if (GapToTheRoute(changed, g) < std::min(before, clearance_m) - 0.03)
        ++intrusions;
    }
  }
  return intrusions;
}

TEST(ChangedWorld, MovedFurnitureStaysOutOfTheWalkway) {
  // indoor-lab has furniture beside its route; moved 0.8 m in a random
  // direction, some of it lands on the route unless the rule keeps it off.
  EXPECT_EQ(WalkwayIntrusions(0.6, 0.6), 0);
  EXPECT_GT(WalkwayIntrusions(0.0, 0.6), 0);
}

TEST(TimetabledWorld, PeopleWalkOnATimetableOfTheRun) {
  const World world = TestWorld();
  const ChangeOptions mild = ChangeFor(ChangeLevel::kMild);

  const World a = TimetabledWorld(world, mild, 1);
  const World b = TimetabledWorld(world, mild, 2);

  EXPECT_NE(a.moving_objects[0].phase_s, world.moving_objects[0].phase_s);
  EXPECT_NE(a.moving_objects[0].phase_s, b.moving_objects[0].phase_s);
  EXPECT_EQ(TimetabledWorld(world, mild, 1).moving_objects[0].phase_s,
            a.moving_objects[0].phase_s);
}

TEST(SensorFor, MildDrawsNoisePerRunAndCalibrationPerRobot) {
  const ChangeOptions mild = ChangeFor(ChangeLevel::kMild);
  const OmniCameraOptions nominal;
  double lo = 1e9;
  double hi = 0.0;
  for (uint64_t run = 1; run <= 40; ++run) {
    const OmniCameraOptions o = SensorFor(nominal, mild, 5, run);
    lo = std::min(lo, o.bearing_noise_rad);
    hi = std::max(hi, o.bearing_noise_rad);
    // The robot's calibration error does not change from run to run.
    EXPECT_EQ(o.mirror_centre_offset_px,
              SensorFor(nominal, mild, 5, 1).mirror_centre_offset_px);
    EXPECT_LE(o.mirror_centre_offset_px, mild.mirror_centre_offset_max_px);
    EXPECT_LE(std::abs(o.elevation_scale_error),
              mild.elevation_scale_error_max);
    EXPECT_EQ(o.floor_tilt_max_rad, engine::DegToRad(1.0));
    EXPECT_TRUE(o.moving_objects_occlude);
  }
  // 0.4–0.7° around the nominal 0.5°, and spread over it.
  EXPECT_GE(lo, engine::DegToRad(0.4));
  EXPECT_LE(hi, engine::DegToRad(0.7));
  EXPECT_GT(hi - lo, engine::DegToRad(0.2));
  EXPECT_NE(SensorFor(nominal, mild, 5, 1).mirror_centre_offset_px,
            SensorFor(nominal, mild, 6, 1).mirror_centre_offset_px);
}

TEST(OmniCameraRealism, FloorTiltIsBoundedAndOffByDefault) {
  const World world = IndoorLab();
  OmniCameraOptions o;
  const OmniCameraModel level(o, world);
  o.floor_tilt_max_rad = engine::DegToRad(1.0);
  const OmniCameraModel tilted(o, world);
  double max_tilt = 0.0;
  for (double x = 0.5; x < 8.0; x += 0.37) {
    for (double y = 0.5; y < 6.0; y += 0.41) {
      const PlanarPose p{x, y, 0.3 * x};
      EXPECT_TRUE(level.RollPitch(p).isZero());
      max_tilt = std::max(max_tilt, tilted.RollPitch(p).norm());
    }
  }
  EXPECT_LE(max_tilt, engine::DegToRad(1.0) + 1e-12);
  EXPECT_GT(max_tilt, engine::DegToRad(0.5));
  // Tilted, a level bearing to the horizon is seen off the horizon.
  const engine::Bearing b =
      tilted.Distort(Eigen::Vector3d::UnitX(), {0.0, engine::DegToRad(1.0)});
  EXPECT_NEAR(std::abs(std::asin(b.z())), engine::DegToRad(1.0), 1e-9);
  EXPECT_EQ(level.Distort(Eigen::Vector3d::UnitX(), {0.0, 0.0}),
            Eigen::Vector3d::UnitX());
}

TEST(OmniCameraRealism, MirrorCentreOffsetMovesElevationWithAzimuth) {
  const World world = TestWorld();
  OmniCameraOptions o;
  o.mirror_centre_offset_px = 2.0;
  o.mirror_centre_azimuth_rad = 0.0;
  const OmniCameraModel camera(o, world);

  const engine::Bearing ahead =
      camera.Distort(Eigen::Vector3d::UnitX(), Eigen::Vector2d::Zero());
  const engine::Bearing behind =
      camera.Distort(-Eigen::Vector3d::UnitX(), Eigen::Vector2d::Zero());

  // Towards the offset: 2 px × 0.5°/px higher; opposite: lower.
  EXPECT_NEAR(std::asin(ahead.z()), engine::DegToRad(1.0), 1e-9);
  EXPECT_NEAR(std::asin(behind.z()), -engine::DegToRad(1.0), 1e-9);
}

TEST(OmniCameraRealism, PeopleHideWhatIsBehindThemOnlyWhenAsked) {
  World world;
  world.moving_objects.push_back(MovingObject{{{2.0, -1.0}, {2.0, 1.0}}});
  world.moving_objects[0].speed_mps = 0.001;  // stands at (2, -1) … (2, 1)
  world.moving_objects[0].loop = false;
  OmniCameraOptions o;
  const Eigen::Vector3d camera_m(0.0, -1.0, 0.6);
  const Eigen::Vector3d behind_m(5.0, -1.0, 1.0);
  const Eigen::Vector3d beside_m(5.0, 2.0, 1.0);

  const OmniCameraModel off(o, world);
  o.moving_objects_occlude = true;
  const OmniCameraModel on(o, world);

  EXPECT_FALSE(off.HiddenByPeople(camera_m, behind_m, 0.0, -1));
  EXPECT_TRUE(on.HiddenByPeople(camera_m, behind_m, 0.0, -1));
  EXPECT_FALSE(on.HiddenByPeople(camera_m, beside_m, 0.0, -1));
  // Its own landmarks are not hidden by itself.
  EXPECT_FALSE(on.HiddenByPeople(camera_m, behind_m, 0.0, 0));
}

// The share of what teaching saw that a repeat at the same place still
// matches correctly, along indoor-lab's teach path.
std::vector<PlanarPose> AlongTheLabPath() {
  const World world = IndoorLab();
  std::vector<PlanarPose> poses;
  const std::vector<Eigen::Vector2d>& w = world.teach_paths[0].waypoints_m;
  for (size_t i = 1; i < w.size(); ++i) {
    const Eigen::Vector2d d = w[i] - w[i - 1];
    for (double u = 0.0; u < 1.0; u += 0.25) {
      const Eigen::Vector2d p = w[i - 1] + u * d;
      poses.push_back({p.x(), p.y(), std::atan2(d.y(), d.x())});
    }
  }
  return poses;
}

TEST(ChangeEffect, MildLowersTheTrueMatchRateByTenToTwentyFivePercent) {
  const World lab = IndoorLab();
  const std::vector<PlanarPose> poses = AlongTheLabPath();
  const engine::MatchOptions match;  // the engine's matcher
  // The descriptor model is the same at both levels: what is measured is
  // the change between teach and repeat.
  const DescriptorModel model = CalibratedDescriptorModel();
  const World world = WithDescriptorFamilies(lab, model.families);
  const OmniCameraOptions nominal =
      WithDescriptorModel(OmniCameraOptions{}, model);
  double none_rate = 0.0;
  double mild_rate = 0.0;
  double strong_rate = 0.0;
  const int kSeeds = 3;
  for (uint64_t seed = 1; seed <= kSeeds; ++seed) {
    none_rate +=
        MeasureTrueMatchRate(world, nominal, world, nominal, poses, seed, match)
            .rate;
    for (ChangeLevel level : {ChangeLevel::kMild, ChangeLevel::kStrong}) {
      const ChangeOptions c = ChangeFor(level);
      const World teach = TimetabledWorld(world, c, seed);
      const World repeat =
          TimetabledWorld(ChangedWorld(world, c, seed + 100), c, seed + 100);
      const double rate =
          MeasureTrueMatchRate(teach, SensorFor(nominal, c, seed, seed), repeat,
                               SensorFor(nominal, c, seed, seed + 100), poses,
                               seed, match)
              .rate;
      (level == ChangeLevel::kMild ? mild_rate : strong_rate) += rate;
    }
  }
  none_rate /= kSeeds;
  mild_rate /= kSeeds;
  strong_rate /= kSeeds;
  const double mild_drop = 1.0 - mild_rate / none_rate;
  const double strong_drop = 1.0 - strong_rate / none_rate;
  std::printf(
      "true-match rate teach -> repeat: none %.3f, mild %.3f (%.1f %% "
      "lower), strong %.3f (%.1f %% lower)\n",
      none_rate, mild_rate, 100 * mild_drop, strong_rate, 100 * strong_drop);

  EXPECT_GE(mild_drop, 0.10);
  EXPECT_LE(mild_drop, 0.25);
  EXPECT_GT(strong_drop, mild_drop + 0.05);
}

}  // namespace
}  // namespace ltnav::drivers::sim
