#pragma once

// People (and the world's other moving objects) that give way to the
// robot, as people do: each walks its timetable (MovingObject: its path,
// speed and phase) until the robot is in its way (ahead of it, close) or it
// is in the robot's way (ahead of the robot, close, walking towards it
// along the robot's line: one crossing it, or walking ahead the same way,
// walks on), then stops, steps aside where the floor beside it is free (out
// of the robot's lane, across the robot's heading, when it stands in that
// lane; else across its own way), and walks on once neither holds,
// drifting back onto its path. One that cannot get past (a narrow passage)
// holds its ground for patience_s (a few seconds: people do not stand face to
// face with a robot for long), then turns back: it walks back along its path,
// stepping aside as soon as the floor beside it lets it, and waits there, out
// of the robot's way, until the robot is past it (or for wait_aside_s); it
// walks back no further than the end of its path. A robot that waits for it is
// let through where the passage ends; one that stops for good keeps it
// waiting at most wait_aside_s. A person never steps into the robot: every
// contact left is the robot driving into someone. People still cross the
// route, hide the scene from the camera and hold the robot up; they do not
// walk through it.
//
// Deterministic: no draws, the same world, robot motion and options give
// the same positions bit for bit. Positions are world frame, metres, on the
// ground plan; times in seconds of simulated time.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "drivers/base.h"
#include "drivers/sim/world.h"
#include "engine/common/result.h"

namespace ltnav::drivers::sim {

struct PeopleOptions {
  // false: every moving object walks its timetable whatever the robot does
  // (MovingObjectPosition), and walks into it when their paths meet.
  bool give_way = true;
  // The robot is in a person's way when its disc is ahead of the person
  // (along the way the person walks) with at most this gap between the two
  // discs, and overlaps the lane the person sweeps widened by `lane_margin_m`
  // on each side; the person is in the robot's way alike, along the
  // robot's heading, when it walks towards the robot (or stands).
  double clearance_m = 1.0;
  double lane_margin_m = 0.15;
  // Stepping aside: sideways (out of the robot's lane, or across the way
  // it walks, away from the robot) at this speed, at most this far from its
  // path, only onto floor where its disc keeps clear of the world's solids.
  double side_step_mps = 0.5;
  double max_side_step_m = 0.9;
  // Back towards its path, once the robot is further than clearance_m.
  double return_mps = 0.3;
  // Held up this long (it cannot step aside), a person turns back: it
  // walks its timetable backwards, stepping aside where the floor lets it,
  // while it is in the robot's lane or the robot in its own (however far),
  // and then waits out of the way until the robot is no longer ahead of it
  // (went past), or for wait_aside_s at most (also at its path's end,
  // where walking back would take it towards the robot); then it goes on
  // (and may stop again). 8 s until the robot learnt to wait: a person who
  // cannot pass a robot makes way within a few seconds.
  double patience_s = 4.0;
  double wait_aside_s = 30.0;
  // A person never moves so that the gap between its disc and the robot's
  // falls below this (unless the gap grows), m.
  double keep_off_m = 0.05;

  // Names the field ("/people/...") and the rule.
  engine::Status Validate() const;
};

// Robot-loop only; a value.
class People {
 public:
  // Everyone where its timetable puts it at `t_s`.
  People(const World& world, const PeopleOptions& options, double t_s);

  // Advances everyone by `dt_s` to `t_s` (the end of the step), the robot
  // at `world_from_body` with a disc of `robot_radius_m`.
  void Step(double dt_s, double t_s, const PlanarPose& world_from_body,
            double robot_radius_m);

  // Centre of moving object `i` (World::moving_objects order), world frame.
  const std::vector<Eigen::Vector2d>& positions() const { return positions_; }
  // Whether moving object `i` is giving way (stopped, stepping aside or
  // turned back) now.
  bool giving_way(size_t i) const { return state_[i].mode != Mode::kWalking; }

 private:
  enum class Mode { kWalking, kStopped, kTurnedBack };
  struct State {
    double clock_s = 0.0;            // where along its timetable it is
    Eigen::Vector2d offset_m{0, 0};  // off its path
    Mode mode = Mode::kWalking;
    double held_s = 0.0;  // how long stopped with the robot in its way
    // The unit direction it steps aside in (world frame), zero: none yet.
    Eigen::Vector2d side{0, 0};
  };

  const World* world_;
  PeopleOptions options_;
  std::vector<State> state_;
  std::vector<Eigen::Vector2d> positions_;
};

// The signed distance from `point` to the nearest solid of `world` below
// `height_m` or person of `people` (a disc of its radius_m); negative inside
// one. Clearance() with the people where `people` says.
double ClearanceAmong(const World& world,
                      const std::vector<Eigen::Vector2d>& people,
                      const Eigen::Vector2d& point, double height_m);

}  // namespace ltnav::drivers::sim
