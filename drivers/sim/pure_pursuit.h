#pragma once

// The scripted operator: drives a teach path by pure pursuit on its
// waypoints, so teaching runs unattended in tests and experiments. It plays
// the human with the gamepad, who sees where the robot is: it reads the
// true pose, which the navigation engine never does.
//
// Like that human it recovers when the robot is blocked (it bumped into
// something, or has made no headway along the path for a while): it backs
// off a little straight behind, waits, turns on the spot towards the path
// ahead and follows it again. It does so as often as it is blocked.

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "drivers/base.h"
#include "drivers/sim/world.h"
#include "engine/common/angles.h"
#include "engine/common/time.h"

namespace ltnav::drivers::sim {

struct PurePursuitOptions {
  double lookahead_m = 0.6;
  double goal_tolerance_m = 0.1;
  double slow_down_m = 0.8;  // the speed ramps down over the last metres
  double min_speed_mps = 0.05;
  double max_angular_radps = engine::DegToRad(45.0);
  // A heading error above this turns on the spot first (sharp corners).
  double turn_in_place_rad = engine::DegToRad(60.0);

  // Recovery (the Command overload with time and contact). Blocked: in
  // contact for `contact_s`, or less than `stuck_progress_m` of progress
  // along the path in `stuck_s`. Then: reverse at `back_off_mps` until
  // `back_off_m` from where it was blocked (at most for twice the time that
  // takes, plus a second: what it backs into stops it), stand for
  // `wait_s`, turn on the spot until its heading is within `rejoin_rad` of
  // the pursuit target (at most `rejoin_turn_s`), and follow again.
  bool recover = true;
  double contact_s = 0.5;
  double stuck_s = 8.0;
  double stuck_progress_m = 0.05;
  double back_off_m = 0.3;
  double back_off_mps = 0.15;
  double wait_s = 3.0;
  double rejoin_rad = engine::DegToRad(15.0);
  double rejoin_turn_s = 10.0;
};

// What the operator is doing.
enum class OperatorMode { kFollowing, kBackingOff, kWaiting, kRejoining };

// Thread-compatible. Copies the path.
class PurePursuitOperator {
 public:
  PurePursuitOperator(const TeachPath& path,
                      const PurePursuitOptions& options = {});

  // The command for a robot at `world_from_body`; Stop() once done. Never
  // recovers from a block.
  VelocityCommand Command(const PlanarPose& world_from_body);
  // The same at time `now` (any clock, increasing), `in_contact` when the
  // robot touches something (the base's stall or bumper, what the human
  // feels): recovers from a block when options().recover.
  VelocityCommand Command(const PlanarPose& world_from_body,
                          engine::Timestamp now, bool in_contact);

  OperatorMode mode() const { return mode_; }
  // Blocks recovered from (or being recovered from) so far.
  int recoveries() const { return recoveries_; }

  // The robot is within the goal tolerance of the last waypoint, having
  // passed the others.
  bool done() const { return done_; }
  // Path length driven so far (of the projection onto the path), m.
  double progress_m() const { return progress_m_; }
  double length_m() const { return cumulative_m_.back(); }

 private:
  Eigen::Vector2d PointAt(double s_m) const;
  // Projects onto the path (progress), marks done; the pursuit target.
  Eigen::Vector2d Track(const Eigen::Vector2d& position);
  VelocityCommand Pursue(const PlanarPose& world_from_body,
                         const Eigen::Vector2d& target) const;
  void Enter(OperatorMode mode, engine::Timestamp now,
             const PlanarPose& world_from_body);

  std::vector<Eigen::Vector2d> waypoints_;
  std::vector<double> cumulative_m_;  // path length at each waypoint
  double speed_mps_;
  PurePursuitOptions options_;
  size_t segment_ = 0;
  double progress_m_ = 0.0;
  bool done_ = false;

  OperatorMode mode_ = OperatorMode::kFollowing;
  bool started_ = false;
  engine::Timestamp mode_since_{};
  Eigen::Vector2d mode_from_{0, 0};  // where the mode began
  std::optional<engine::Timestamp> contact_since_;
  engine::Timestamp headway_since_{};  // last progress of stuck_progress_m
  double headway_m_ = 0.0;             // progress then
  int recoveries_ = 0;
};

}  // namespace ltnav::drivers::sim
