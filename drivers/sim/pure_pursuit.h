#pragma once

// The scripted operator: drives a teach path by pure pursuit on its
// waypoints, so teaching runs unattended in tests and experiments. It plays
// the human with the gamepad, who sees where the robot is: it reads the
// true pose, which the navigation engine never does.

#include <Eigen/Core>
#include <vector>

#include "drivers/base.h"
#include "drivers/sim/world.h"
#include "engine/common/angles.h"

namespace ltnav::drivers::sim {

struct PurePursuitOptions {
  double lookahead_m = 0.6;
  double goal_tolerance_m = 0.1;
  double slow_down_m = 0.8;  // the speed ramps down over the last metres
  double min_speed_mps = 0.05;
  double max_angular_radps = engine::DegToRad(45.0);
  // A heading error above this turns on the spot first (sharp corners).
  double turn_in_place_rad = engine::DegToRad(60.0);
};

// Thread-compatible. Copies the path.
class PurePursuitOperator {
 public:
  PurePursuitOperator(const TeachPath& path,
                      const PurePursuitOptions& options = {});

  // The command for a robot at `world_from_body`; Stop() once done.
  VelocityCommand Command(const PlanarPose& world_from_body);

  // The robot is within the goal tolerance of the last waypoint, having
  // passed the others.
  bool done() const { return done_; }
  // Path length driven so far (of the projection onto the path), m.
  double progress_m() const { return progress_m_; }
  double length_m() const { return cumulative_m_.back(); }

 private:
  Eigen::Vector2d PointAt(double s_m) const;

  std::vector<Eigen::Vector2d> waypoints_;
  std::vector<double> cumulative_m_;  // path length at each waypoint
  double speed_mps_;
  PurePursuitOptions options_;
  size_t segment_ = 0;
  double progress_m_ = 0.0;
  bool done_ = false;
};

}  // namespace ltnav::drivers::sim
