#pragma once

// The simulated world: landmarks with descriptors, occluding
// obstacles, moving objects, the robot's start pose and teach paths, loaded
// from a JSON file whose schema is drivers/sim/README.md. Generators (walls,
// furniture clusters, trees, façades, a horizon ring) are expanded once, at
// load time, from the world's own seed: a world file always means the same
// landmarks. Frames: "world" is the fixed frame of the file, REP-103, z up,
// the ground at z = 0.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "drivers/base.h"
#include "engine/common/observation.h"
#include "engine/common/result.h"

namespace ltnav::drivers::sim {

enum class LandmarkKind {
  kPoint,
  kWall,
  kCluster,
  kTree,
  kFacade,
  kHorizon,
  kMoving
};

struct WorldLandmark {
  int32_t id = 0;  // its index in World::landmarks
  LandmarkKind kind = LandmarkKind::kPoint;
  // Static landmarks: the position in the world. Landmarks of a moving object:
  // the offset from the object's centre (on the ground), world axes.
  Eigen::Vector3d position_m = Eigen::Vector3d::Zero();
  // Horizontal unit normal of the textured surface the point lies on, world
  // axes; zero for a point that looks the same from every side.
  Eigen::Vector2d normal = Eigen::Vector2d::Zero();
  double size_m = 0.05;    // physical size of the feature (its detector scale)
  double stability = 1.0;  // (0, 1]: scales the detection probability
  int32_t moving_object = -1;  // index into World::moving_objects, -1: static
  // The generator that made it: its index in the file's `landmarks` array;
  // -1 for a moving object's landmarks. One piece of furniture is one
  // cluster generator: what moves or goes between teach and repeat.
  int32_t generator = -1;
  // Landmarks of one descriptor family (repeated texture,
  // drivers/sim/descriptor_model.h) change alike with view angle and
  // scale: the key of those changes. 0: none, the landmark's own.
  uint64_t look_key = 0;
  engine::Descriptor descriptor;  // the landmark's "true" appearance
};

// A prism standing on the ground that blocks the line of sight.
struct Obstacle {
  std::vector<Eigen::Vector2d> footprint_m;  // simple polygon, world frame
  double height_m = 0.0;
  Eigen::Vector2d min_m = Eigen::Vector2d::Zero();  // bounding box
  Eigen::Vector2d max_m = Eigen::Vector2d::Zero();
  // The landmark generator whose furniture or building it is (its index in
  // the file's `landmarks`); -1 for one of the file's `obstacles`.
  int32_t generator = -1;
};

// `o` moved by `offset_m` (footprint and bounding box).
Obstacle Shifted(const Obstacle& o, const Eigen::Vector2d& offset_m);

// What the robot cannot drive into (drivers/sim/README.md, "Collision
// geometry"): a vertical prism over a footprint, from `bottom_m` to `top_m`
// above the ground. The footprint is a polygon, or a disc (a tree's trunk or
// crown) when radius_m > 0. Walls, furniture, trees, façades and the file's
// obstacles each give one; whether it occludes is the Obstacle's business.
struct Solid {
  std::vector<Eigen::Vector2d> footprint_m;  // simple polygon; empty: a disc
  Eigen::Vector2d centre_m = Eigen::Vector2d::Zero();  // the disc's centre
  double radius_m = 0.0;                               // > 0: a disc
  double bottom_m = 0.0;
  double top_m = 0.0;
  Eigen::Vector2d min_m = Eigen::Vector2d::Zero();  // bounding box
  Eigen::Vector2d max_m = Eigen::Vector2d::Zero();
  // The landmark generator that made it (its index in the file's
  // `landmarks`; moved or removed with its furniture between teach and
  // repeat); -1 for one of the file's `obstacles`.
  int32_t generator = -1;
};

// `s` moved by `offset_m`.
Solid Shifted(const Solid& s, const Eigen::Vector2d& offset_m);

// The distance from `point` to the footprint of `s`, negative inside.
double SignedDistance(const Solid& s, const Eigen::Vector2d& point);

// An object (a person, a cart) moving along a polyline at constant speed,
// carrying its own landmarks: outliers to any rigid motion of the robot.
struct MovingObject {
  std::vector<Eigen::Vector2d> path_m;  // >= 2 points, world frame
  double speed_mps = 1.0;
  bool loop = true;        // true: closed loop; false: back and forth
  double phase_s = 0.0;    // time offset along the path
  double radius_m = 0.25;  // the cylinder its landmarks sit on
  double height_m = 1.7;
};

// Where the object's centre is at simulated time `t_s`.
Eigen::Vector2d MovingObjectPosition(const MovingObject& object, double t_s);

// Waypoints the scripted operator drives (pure pursuit), world frame.
struct TeachPath {
  std::string name;
  std::vector<Eigen::Vector2d> waypoints_m;  // >= 2
  double speed_mps = 0.4;
};

// Immutable after loading; a value, shared by const reference.
struct World {
  std::string name;
  std::string description;
  uint64_t seed = 0;
  PlanarPose world_from_start;  // the robot's start pose
  std::vector<WorldLandmark> landmarks;
  std::vector<Obstacle> obstacles;
  std::vector<Solid> solids;  // the collision geometry, moving objects aside
  std::vector<MovingObject> moving_objects;
  std::vector<TeachPath> teach_paths;

  // The teach path called `name`; the first one when `name` is empty.
  engine::Result<const TeachPath*> FindTeachPath(std::string_view name) const;
};

// The signed distance from `point` (on the ground plan) to the nearest
// solid of `world` that reaches below `height_m` and, at simulated time
// `t_s`, the nearest moving object (a person is solid: a disc of its
// radius_m); negative inside one, +infinity when there is nothing. The field
// is 1-Lipschitz in `point`. `t_s` NaN: the solids only.
double Clearance(const World& world, const Eigen::Vector2d& point, double t_s,
                 double height_m);

// Parses and validates a world. Errors are kInvalidArgument with a message
// naming the field, the value and the rule, and the JSON pointer of the field
// (e.g. "/landmarks/2/density_per_m2"). Never throws.
engine::Result<World> ParseWorld(std::string_view json_text);

// Reads the file at `path` and parses it; the message is prefixed with it.
engine::Result<World> LoadWorldFile(const std::string& path);

// Resolves `name_or_path`: an existing regular file as given, else
// "<dir>/<name>.json" for the first of `search_dirs` that has it.
// kNotFound names the places tried.
engine::Result<std::string> FindWorldFile(
    const std::string& name_or_path,
    const std::vector<std::string>& search_dirs);

}  // namespace ltnav::drivers::sim
