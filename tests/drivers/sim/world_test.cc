#include "drivers/sim/world.h"

#include <gtest/gtest.h>

#include <string>

#include "engine/common/angles.h"
#include "tests/support/source_dir.h"

namespace ltnav::drivers::sim {
namespace {

constexpr double kPositionTolM = 1e-9;

// A small valid world; tests replace one piece of it.
std::string MinimalWorld(
    const std::string& landmarks =
        R"([{"type": "wall", "from_m": [0, 0], "to_m": [4, 0],
                                  "z_max_m": 2.5, "density_per_m2": 10}])",
    const std::string& extra = "") {
  return R"({"version": 1, "name": "tiny", "seed": 3,
             "start_pose": {"x_m": 1, "y_m": 1, "yaw_deg": 90},
             "landmarks": )" +
         landmarks + R"(,
             "teach_paths": [{"name": "main", "waypoints_m": [[1, 1], [3, 1]]}])" +
         extra + "}";
}

engine::Error ParseError(const std::string& text) {
  engine::Result<World> world = ParseWorld(text);
  EXPECT_FALSE(world.has_value());
  return world.has_value() ? engine::Error{} : world.error();
}

TEST(ParseWorld, WallExpandsToDensityTimesAreaFacingItsLeft) {
  const engine::Result<World> world = ParseWorld(MinimalWorld());

  ASSERT_TRUE(world.has_value()) << world.error().message;
  ASSERT_EQ(world->landmarks.size(), 100u);  // 10 /m^2 * 4 m * 2.5 m
  for (const WorldLandmark& l : world->landmarks) {
    EXPECT_NEAR(l.position_m.y(), 0.0, kPositionTolM);
    EXPECT_GE(l.position_m.x(), 0.0);
    EXPECT_LE(l.position_m.x(), 4.0);
    EXPECT_GE(l.position_m.z(), 0.0);
    EXPECT_LE(l.position_m.z(), 2.5);
    EXPECT_NEAR(l.normal.y(), 1.0, kPositionTolM);  // left of +x is +y
  }
  EXPECT_NEAR(world->world_from_start.yaw_rad, engine::kPi / 2, kPositionTolM);
}

TEST(ParseWorld, SameFileGivesSameLandmarksAndSeedChangesThem) {
  std::string other = MinimalWorld();
  other.replace(other.find("\"seed\": 3"), 9, "\"seed\": 4");

  const World a = ParseWorld(MinimalWorld()).value();
  const World b = ParseWorld(MinimalWorld()).value();
  const World c = ParseWorld(other).value();

  ASSERT_EQ(a.landmarks.size(), b.landmarks.size());
  for (size_t i = 0; i < a.landmarks.size(); ++i) {
    EXPECT_EQ(a.landmarks[i].position_m, b.landmarks[i].position_m);
    EXPECT_EQ(a.landmarks[i].descriptor, b.landmarks[i].descriptor);
  }
  EXPECT_NE(a.landmarks[0].descriptor, c.landmarks[0].descriptor);
}

TEST(ParseWorld, ExplicitPointsKeepPositionNormalAndSize) {
  const World world =
      ParseWorld(MinimalWorld(
                     R"([{"type": "points", "size_m": 0.1, "points": [
           {"position_m": [1, 2, 3], "normal_deg": 90, "size_m": 0.5},
           {"position_m": [4, 5, 6]}]}])"))
          .value();

  ASSERT_EQ(world.landmarks.size(), 2u);
  EXPECT_EQ(world.landmarks[0].position_m, Eigen::Vector3d(1, 2, 3));
  EXPECT_NEAR(world.landmarks[0].normal.x(), 0.0, kPositionTolM);
  EXPECT_NEAR(world.landmarks[0].normal.y(), 1.0, kPositionTolM);
  EXPECT_DOUBLE_EQ(world.landmarks[0].size_m, 0.5);
  EXPECT_TRUE(world.landmarks[1].normal.isZero());   // no normal: isotropic
  EXPECT_DOUBLE_EQ(world.landmarks[1].size_m, 0.1);  // the generator's size
}

TEST(ParseWorld, NegativeDensityIsRejectedNamingTheField) {
  const engine::Error e = ParseError(MinimalWorld(
      R"([{"type": "wall", "from_m": [0, 0], "to_m": [4, 0], "z_max_m": 2,
           "density_per_m2": -1}])"));

  EXPECT_EQ(e.code, engine::ErrorCode::kInvalidArgument);
  EXPECT_EQ(e.pointer, "/landmarks/0/density_per_m2");
  EXPECT_EQ(e.message, "density_per_m2 must be > 0, got -1");
}

TEST(ParseWorld, UnknownFieldIsRejectedNamingIt) {
  const engine::Error e = ParseError(MinimalWorld(
      R"([{"type": "wall", "from_m": [0, 0], "to_m": [4, 0], "z_max_m": 2,
           "density_per_m2": 1, "densty_per_m2": 2}])"));

  EXPECT_EQ(e.pointer, "/landmarks/0/densty_per_m2");
  EXPECT_EQ(e.message, "unknown field 'densty_per_m2'");
}

TEST(ParseWorld, UnknownGeneratorTypeIsRejected) {
  const engine::Error e = ParseError(MinimalWorld(R"([{"type": "cloud"}])"));

  EXPECT_EQ(e.pointer, "/landmarks/0/type");
  EXPECT_NE(e.message.find("got 'cloud'"), std::string::npos) << e.message;
}

TEST(ParseWorld, MissingTeachPathsIsRejected) {
  const engine::Error e = ParseError(
      R"({"version": 1, "name": "x", "start_pose": {"x_m": 0, "y_m": 0},
          "landmarks": [{"type": "horizon", "count": 5}]})");

  EXPECT_EQ(e.pointer, "/teach_paths");
  EXPECT_EQ(e.message, "teach_paths is required");
}

TEST(ParseWorld, TeachSpeedAbovePioneerLimitIsRejected) {
  std::string text = MinimalWorld();
  text.replace(text.find("[[1, 1], [3, 1]]"), 16,
               "[[1, 1], [3, 1]], \"speed_mps\": 1.2");

  const engine::Error e = ParseError(text);

  EXPECT_EQ(e.pointer, "/teach_paths/0/speed_mps");
  EXPECT_EQ(e.message, "speed_mps must be <= 0.75, got 1.2");
}

TEST(ParseWorld, BadPointInPolylineIsRejectedWithItsIndex) {
  const engine::Error e = ParseError(MinimalWorld(
      R"([{"type": "facade", "footprint_m": [[0, 0], [1, 0], [1, "a"]],
           "height_m": 5, "density_per_m2": 1}])"));

  EXPECT_EQ(e.pointer, "/landmarks/0/footprint_m/2");
}

TEST(ParseWorld, StartInsideAnObstacleIsRejected) {
  const engine::Error e = ParseError(MinimalWorld(
      R"([{"type": "horizon", "count": 5}])",
      R"(, "obstacles": [{"footprint_m": [[0, 0], [2, 0], [2, 2], [0, 2]],
                          "height_m": 1}])"));

  EXPECT_EQ(e.pointer, "/start_pose");
}

TEST(ParseWorld, WrongVersionAndBadJsonAreRejected) {
  std::string text = MinimalWorld();
  text.replace(text.find("\"version\": 1"), 12, "\"version\": 2");

  EXPECT_EQ(ParseError(text).pointer, "/version");
  EXPECT_EQ(ParseError("{\"version\": 1,").message,
            "the world is not valid JSON");
}

TEST(ParseWorld, FacadeOccludesAndFacesOutwardWhateverItsWinding) {
  const char* kClockwise =
      R"([{"type": "facade", "footprint_m": [[10, 10], [10, 12], [12, 12], [12, 10]],
           "height_m": 6, "density_per_m2": 2}])";

  const World world = ParseWorld(MinimalWorld(kClockwise)).value();

  ASSERT_EQ(world.obstacles.size(), 1u);
  EXPECT_DOUBLE_EQ(world.obstacles[0].height_m, 6.0);
  ASSERT_EQ(world.landmarks.size(), 96u);  // 2 /m^2 * 8 m * 6 m
  const Eigen::Vector2d centre(11, 11);
  for (const WorldLandmark& l : world.landmarks) {
    EXPECT_GT(l.normal.dot(l.position_m.head<2>() - centre), 0.0);
  }
}

TEST(MovingObjectPosition, LoopsOrGoesBackAndForth) {
  MovingObject object;
  object.path_m = {{0, 0}, {2, 0}};
  object.speed_mps = 1.0;

  object.loop = false;
  EXPECT_NEAR(MovingObjectPosition(object, 3.0).x(), 1.0, kPositionTolM);
  object.loop = true;  // closed: 0 -> 2 -> back to 0, 4 m around
  EXPECT_NEAR(MovingObjectPosition(object, 3.0).x(), 1.0, kPositionTolM);
  EXPECT_NEAR(MovingObjectPosition(object, 5.0).x(), 1.0, kPositionTolM);
  EXPECT_NEAR(MovingObjectPosition(object, 0.5).x(), 0.5, kPositionTolM);
}

TEST(FindWorldFile, DirectoryOfTheSameNameIsNotAWorldFile) {
  const std::string dir = ltnav::test::SourceDir() + "/drivers/sim";

  const engine::Result<std::string> found =
      FindWorldFile(dir + "/worlds", {dir});

  EXPECT_FALSE(found.has_value());
}

TEST(FindWorldFile, MissingWorldNamesThePlacesTried) {
  const std::string dir = ltnav::test::SourceDir() + "/drivers/sim/worlds";

  const engine::Result<std::string> missing =
      FindWorldFile("no-such-world", {dir});

  ASSERT_FALSE(missing.has_value());
  EXPECT_EQ(missing.error().code, engine::ErrorCode::kNotFound);
  EXPECT_NE(missing.error().message.find(dir + "/no-such-world.json"),
            std::string::npos);
}

}  // namespace
}  // namespace ltnav::drivers::sim
