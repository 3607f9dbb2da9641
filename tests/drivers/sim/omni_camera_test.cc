#include "drivers/sim/omni_camera.h"

#include <gtest/gtest.h>

#include <string>

#include "engine/geometry/bearing.h"

namespace ltnav::drivers::sim {
namespace {

constexpr double kBearingTolRad = 1e-12;
constexpr int kFrames = 400;  // draws per probability estimate

// A camera that sees every visible landmark, exactly where it is.
OmniCameraOptions ExactOptions() {
  OmniCameraOptions o;
  o.detection_max = 1.0;
  o.bearing_noise_rad = 0.0;
  o.exposure_s = 0.0;
  o.descriptor_noise = 0.0;
  o.wrong_match_probability = 0.0;
  o.clutter_per_frame = 0;
  return o;
}

WorldLandmark BigPoint(const Eigen::Vector3d& position_m, int32_t id = 0) {
  WorldLandmark l;
  l.id = id;
  l.position_m = position_m;
  l.size_m = 1.0;  // many pixels at any test range: always detected
  for (size_t i = 0; i < l.descriptor.bytes.size(); ++i) {
    l.descriptor.bytes[i] = static_cast<uint8_t>(37 * (id + 1) * (i + 3));
  }
  return l;
}

Obstacle Box(double x0, double y0, double x1, double y1, double height_m) {
  Obstacle o;
  o.footprint_m = {{x0, y0}, {x1, y0}, {x1, y1}, {x0, y1}};
  o.height_m = height_m;
  o.min_m = {x0, y0};
  o.max_m = {x1, y1};
  return o;
}

struct Frame {
  engine::Observation observation;
  FrameTruth truth;
};

Frame Observe(const OmniCameraModel& camera, const PlanarPose& pose,
              uint64_t seed = 1, BodyMotion motion = {}, double t_s = 0.0) {
  Random random(seed);
  Frame f;
  camera.Observe(pose, motion, t_s, random, f.observation, f.truth);
  return f;
}

TEST(OmniCameraModel, BearingIsTheLandmarkDirectionInTheBodyFrame) {
  World world;
  world.landmarks = {BigPoint({0.0, 5.0, 0.6})};  // camera height: elevation 0
  const OmniCameraModel camera(ExactOptions(), world);

  const Frame f = Observe(camera, PlanarPose{0.0, 0.0, engine::kPi / 2});

  ASSERT_EQ(f.observation.landmarks.size(), 1u);
  const engine::Bearing& l = f.observation.landmarks[0].bearing_in_body;
  EXPECT_NEAR(l.x(), 1.0, kBearingTolRad);  // dead ahead of a robot facing +y
  EXPECT_NEAR(l.y(), 0.0, kBearingTolRad);
  EXPECT_NEAR(l.z(), 0.0, kBearingTolRad);
  EXPECT_EQ(f.truth.landmarks[0].landmark_id, 0);
  EXPECT_DOUBLE_EQ(f.truth.landmarks[0].range_m, 5.0);
}

TEST(OmniCameraModel, ObstacleHidesWhatIsBehindItButNotWhatIsAboveIt) {
  World world;
  world.landmarks = {BigPoint({6.0, 0.0, 0.5}, 0), BigPoint({6.0, 0.0, 4.0}, 1),
                     BigPoint({0.0, 6.0, 0.5}, 2)};
  world.obstacles = {Box(2.0, -1.0, 3.0, 1.0, /*height_m=*/1.0)};
  const OmniCameraModel camera(ExactOptions(), world);
  const Eigen::Vector3d at = camera.CameraPosition(PlanarPose{});

  EXPECT_FALSE(camera.LineOfSight(at, world.landmarks[0].position_m));
  EXPECT_TRUE(
      camera.LineOfSight(at, world.landmarks[1].position_m));  // over the top
  EXPECT_TRUE(
      camera.LineOfSight(at, world.landmarks[2].position_m));  // beside it
  const Frame f = Observe(camera, PlanarPose{});
  ASSERT_EQ(f.truth.landmarks.size(), 2u);
  for (const LandmarkTruth& t : f.truth.landmarks) EXPECT_NE(t.landmark_id, 0);
}

TEST(OmniCameraModel, PointsOutsideTheElevationBandOrRangeAreNotSeen) {
  World world;
  world.landmarks = {
      BigPoint({1.0, 0.0, 3.0}, 0),       // 67° up: above the mirror's band
      BigPoint({1.0, 0.0, 0.0}, 1),       // 31° down: inside
      BigPoint({0.0, 3000.0, 10.0}, 2)};  // beyond max range
  const OmniCameraModel camera(ExactOptions(), world);
  const Eigen::Vector3d at = camera.CameraPosition(PlanarPose{});

  EXPECT_FALSE(
      camera.Visible(world.landmarks[0], world.landmarks[0].position_m, at));
  EXPECT_TRUE(
      camera.Visible(world.landmarks[1], world.landmarks[1].position_m, at));
  EXPECT_FALSE(
      camera.Visible(world.landmarks[2], world.landmarks[2].position_m, at));
}

TEST(OmniCameraModel, TextureIsNotSeenFromBehindOrAtGrazingAngles) {
  World world;
  WorldLandmark facing_away = BigPoint({3.0, 0.0, 0.6}, 0);
  facing_away.normal = {1.0, 0.0};  // faces +x, the camera is at -x of it
  WorldLandmark grazing = BigPoint({0.0, 3.0, 0.6}, 1);
  grazing.normal = {1.0, 0.0};  // 90° to the sight line
  WorldLandmark facing = BigPoint({-3.0, 0.0, 0.6}, 2);
  facing.normal = {1.0, 0.0};
  world.landmarks = {facing_away, grazing, facing};
  const OmniCameraModel camera(ExactOptions(), world);

  const Frame f = Observe(camera, PlanarPose{});

  ASSERT_EQ(f.truth.landmarks.size(), 1u);
  EXPECT_EQ(f.truth.landmarks[0].landmark_id, 2);
}

TEST(OmniCameraModel, DetectionFallsWithDistanceAndViewingAngle) {
  World world;
  WorldLandmark l = BigPoint({0.0, 0.0, 0.6});
  l.size_m = 0.05;
  l.normal = {1.0, 0.0};
  world.landmarks = {l};
  const OmniCameraModel camera(OmniCameraOptions{}, world);
  auto p = [&](double x_m, double y_m) {
    const PlanarPose pose{x_m, y_m, 0.0};
    return camera.DetectionProbability(l, l.position_m,
                                       camera.CameraPosition(pose), pose, {});
  };

  EXPECT_GT(p(2.0, 0.0), p(6.0, 0.0));  // 2.9 px against 1 px apparent size
  EXPECT_GT(p(6.0, 0.0), p(20.0, 0.0));
  EXPECT_GT(p(2.0, 0.0), p(2.0, 2.0));  // 0° against 45° off the normal
  EXPECT_DOUBLE_EQ(p(0.3, 3.0), 0.0);   // 84°: beyond the grazing limit
  EXPECT_DOUBLE_EQ(p(-2.0, 0.0), 0.0);  // behind the surface
}

TEST(OmniCameraModel, NearBuildingHidesTheLowerFacadeBehindIt) {
  // Camera at (-10, 0); an 8 m block at x 0..10, a 30 m tower face at x 20.
  const World world = ParseWorld(R"({"version": 1, "name": "blocks",
      "start_pose": {"x_m": -10, "y_m": 0},
      "landmarks": [
        {"type": "facade", "footprint_m": [[0, -5], [10, -5], [10, 5], [0, 5]],
         "height_m": 8, "density_per_m2": 0.5},
        {"type": "facade", "footprint_m": [[20, -8], [30, -8], [30, 8], [20, 8]],
         "height_m": 30, "density_per_m2": 0.5}],
      "teach_paths": [{"name": "p", "waypoints_m": [[-10, 0], [-10, 1]]}]})")
                          .value();
  const OmniCameraModel camera(ExactOptions(), world);
  const Eigen::Vector3d at = camera.CameraPosition(world.world_from_start);

  int block_face_seen = 0;
  int low_tower_seen = 0;
  int high_tower_seen = 0;
  for (const WorldLandmark& l : world.landmarks) {
    const Eigen::Vector3d& p = l.position_m;
    const bool visible = camera.Visible(l, p, at);
    if (p.x() < 0.0) block_face_seen += visible ? 1 : 0;
    if (std::abs(p.x() - 20.0) > 0.01 || std::abs(p.y()) > 8.0) continue;
    // The sight line crosses the block's front (x = 0) at height
    // 0.6 + (z - 0.6) / 3: below its 8 m top for z < 22.8 m.
    if (p.z() < 22.0) low_tower_seen += visible ? 1 : 0;
    if (p.z() > 23.5) high_tower_seen += visible ? 1 : 0;
  }

  EXPECT_GT(block_face_seen,
            20);  // 0.5 /m^2 * 10 m * 8 m = 40, some above the band
  EXPECT_EQ(low_tower_seen, 0);
  EXPECT_GT(high_tower_seen, 5);
}

TEST(OmniCameraModel, NearLandmarksFlickerWhileDrivingAndFarOnesPersist) {
  World world;
  WorldLandmark near = BigPoint({0.0, 0.8, 0.6}, 0);  // beside the robot
  near.size_m = 0.05;
  WorldLandmark far = BigPoint({0.0, 60.0, 0.6}, 1);
  far.size_m = 2.0;
  world.landmarks = {near, far};
  OmniCameraOptions o = OmniCameraOptions{};
  o.clutter_per_frame = 0;
  const OmniCameraModel camera(o, world);
  const BodyMotion driving{0.5, 0.0};

  int near_seen = 0;
  int far_seen = 0;
  for (int i = 0; i < kFrames; ++i) {
    for (const LandmarkTruth& t :
         Observe(camera, PlanarPose{}, i + 1, driving).truth.landmarks) {
      (t.landmark_id == 0 ? near_seen : far_seen) += 1;
    }
  }

  EXPECT_LT(near_seen, kFrames / 2);
  EXPECT_GT(far_seen, 4 * kFrames / 5);
}

TEST(OmniCameraModel, DescriptorsDriftApartWithViewingAngle) {
  World world;
  world.landmarks = {BigPoint({0.0, 0.0, 0.0})};
  const OmniCameraModel camera(OmniCameraOptions{}, world);
  const engine::Descriptor front =
      camera.ViewDescriptor(world.landmarks[0], 0.0);

  const int small = engine::HammingDistance(
      front, camera.ViewDescriptor(world.landmarks[0], engine::DegToRad(10)));
  const int wide = engine::HammingDistance(
      front, camera.ViewDescriptor(world.landmarks[0], engine::DegToRad(70)));

  EXPECT_EQ(front, world.landmarks[0].descriptor);
  EXPECT_LT(small, 30);  // 0.25 * 10/80 * 512 = 16 expected
  EXPECT_GT(wide, 80);   // 0.25 * 70/80 * 512 = 112 expected: beyond matching
}

TEST(OmniCameraModel, PerFrameNoiseFlipsAboutThreePercentOfTheBits) {
  World world;
  world.landmarks = {BigPoint({0.0, 4.0, 0.6})};
  OmniCameraOptions o = ExactOptions();
  o.descriptor_noise = 0.03;
  const OmniCameraModel camera(o, world);

  int bits = 0;
  for (int i = 0; i < kFrames; ++i) {
    bits += engine::HammingDistance(Observe(camera, PlanarPose{}, i + 1)
                                        .observation.landmarks.at(0)
                                        .descriptor,
                                    world.landmarks[0].descriptor);
  }

  EXPECT_NEAR(static_cast<double>(bits) / kFrames, 0.03 * 512, 1.5);
}

TEST(OmniCameraModel, WrongMatchesCarryAnotherLandmarksDescriptor) {
  World world;
  world.landmarks = {BigPoint({0.0, 4.0, 0.6}, 0),
                     BigPoint({4.0, 0.0, 0.6}, 1)};
  OmniCameraOptions o = ExactOptions();
  o.wrong_match_probability = 1.0;
  const OmniCameraModel camera(o, world);

  const Frame f = Observe(camera, PlanarPose{});

  ASSERT_EQ(f.truth.landmarks.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    const LandmarkTruth& t = f.truth.landmarks[i];
    EXPECT_EQ(t.descriptor_id, 1 - t.landmark_id);
    EXPECT_EQ(f.observation.landmarks[i].descriptor,
              world.landmarks[static_cast<size_t>(t.descriptor_id)].descriptor);
  }
}

TEST(OmniCameraModel, ClutterComesWithoutALandmark) {
  World world;
  world.landmarks = {BigPoint({0.0, 4.0, 0.6})};
  OmniCameraOptions o = ExactOptions();
  o.clutter_per_frame = 7;
  const OmniCameraModel camera(o, world);

  const Frame f = Observe(camera, PlanarPose{});

  ASSERT_EQ(f.observation.landmarks.size(), 8u);
  int clutter = 0;
  for (const LandmarkTruth& t : f.truth.landmarks)
    clutter += t.landmark_id < 0 ? 1 : 0;
  EXPECT_EQ(clutter, 7);
}

TEST(OmniCameraModel, LandmarksOfMovingObjectsMoveWithIt) {
  World world;
  world.moving_objects.push_back(
      MovingObject{{{0.0, 5.0}, {10.0, 5.0}}, 1.0, false, 0.0});
  WorldLandmark on_person = BigPoint({0.25, 0.0, 1.0});
  on_person.moving_object = 0;
  world.landmarks = {on_person};
  const OmniCameraModel camera(ExactOptions(), world);

  const Eigen::Vector3d at0 = camera.LandmarkPosition(0, 0.0);
  const Eigen::Vector3d at2 = camera.LandmarkPosition(0, 2.0);

  EXPECT_NEAR(at0.x(), 0.25, kBearingTolRad);
  EXPECT_NEAR(at2.x(), 2.25, kBearingTolRad);
  EXPECT_NEAR(at2.y(), 5.0, kBearingTolRad);
}

TEST(OmniCameraOptions, ValidateNamesTheField) {
  OmniCameraOptions o;
  o.rate_hz = 0.0;

  const engine::Status s = o.Validate("/camera");

  ASSERT_FALSE(s.has_value());
  EXPECT_EQ(s.error().pointer, "/camera/rate_hz");
  EXPECT_EQ(s.error().message, "rate_hz must be > 0, got 0");
}

}  // namespace
}  // namespace ltnav::drivers::sim
