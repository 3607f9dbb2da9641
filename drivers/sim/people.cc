#include "drivers/sim/people.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "engine/common/check.h"
#include "engine/common/validate.h"

namespace ltnav::drivers::sim {
namespace {

// How far along its timetable a person looks to tell which way it walks, s.
constexpr double kHeadingLookS = 0.1;
// A person walks along the robot's line when its way is within 45° of the
// robot's heading or of its opposite.
constexpr double kAlongCos = 0.7071;
// Stepped aside further than this, a person does not try the other side.
constexpr double kSideTriedM = 0.1;

// The unit direction a person at timetable clock `clock_s` walks in when
// its clock runs forward (`sign` +1) or backward (-1); zero when it stands.
Eigen::Vector2d Heading(const MovingObject& m, double clock_s, double sign) {
  const Eigen::Vector2d here = MovingObjectPosition(m, clock_s);
  for (double look = kHeadingLookS; look < 2.0; look *= 2.0) {
    const Eigen::Vector2d d =
        MovingObjectPosition(m, clock_s + sign * look) - here;
    if (d.norm() > 1e-9) return d.normalized();
  }
  return Eigen::Vector2d::Zero();
}

// `offset` moved towards zero by at most `step_m`.
Eigen::Vector2d Shrunk(const Eigen::Vector2d& offset, double step_m) {
  const double n = offset.norm();
  if (n <= step_m) return Eigen::Vector2d::Zero();
  return offset * ((n - step_m) / n);
}

}  // namespace

engine::Status PeopleOptions::Validate() const {
  return engine::FirstError({
      engine::RequirePositive("people.clearance_m", clearance_m),
      engine::RequireNonNegative("people.lane_margin_m", lane_margin_m),
      engine::RequireNonNegative("people.side_step_mps", side_step_mps),
      engine::RequireNonNegative("people.max_side_step_m", max_side_step_m),
      engine::RequireNonNegative("people.return_mps", return_mps),
      engine::RequirePositive("people.patience_s", patience_s),
      engine::RequireNonNegative("people.wait_aside_s", wait_aside_s),
      engine::RequireNonNegative("people.keep_off_m", keep_off_m),
  });
}

People::People(const World& world, const PeopleOptions& options, double t_s)
    : world_(&world), options_(options) {
  LTNAV_CHECK(options_.Validate().has_value())
      << options_.Validate().error().message;
  for (const MovingObject& m : world.moving_objects) {
    State state;
    state.clock_s = t_s;
    state_.push_back(state);
    positions_.push_back(MovingObjectPosition(m, t_s));
  }
}

void People::Step(double dt_s, double t_s, const PlanarPose& world_from_body,
                  double robot_radius_m) {
  const Eigen::Vector2d robot_m(world_from_body.x_m, world_from_body.y_m);
  const Eigen::Vector2d robot_heading(std::cos(world_from_body.yaw_rad),
                                      std::sin(world_from_body.yaw_rad));
  for (size_t i = 0; i < state_.size(); ++i) {
    const MovingObject& m = world_->moving_objects[i];
    State& s = state_[i];
    if (!options_.give_way) {
      s.clock_s = t_s;
      positions_[i] = MovingObjectPosition(m, t_s);
      continue;
    }
    const Eigen::Vector2d here = positions_[i];
    const auto robot_gap = [&](const Eigen::Vector2d& p) {
      return (robot_m - p).norm() - m.radius_m - robot_radius_m;
    };
    // Is the robot in the lane ahead of it, along the way its timetable
    // runs forward?
    const Eigen::Vector2d forward = Heading(m, s.clock_s, 1.0);
    const Eigen::Vector2d rel = robot_m - here;
    const double along = rel.dot(forward);
    const double across = forward.x() * rel.y() - forward.y() * rel.x();
    const double gap = robot_gap(here);
    const double lane_m = m.radius_m + robot_radius_m + options_.lane_margin_m;
    const bool close = gap < options_.clearance_m;
    const bool in_way = close && along > 0.0 && std::abs(across) < lane_m;
    // And is it in the lane ahead of the robot?
    const Eigen::Vector2d from_robot = here - robot_m;
    const double robot_across =
        robot_heading.x() * from_robot.y() - robot_heading.y() * from_robot.x();
    // Crossing the robot's lane it walks on (that takes it out), and so does
    // one walking ahead the way the robot drives (it does not see the robot
    // behind it, and walks faster); meeting the robot it gives way.
    const bool along_robot =
        forward.dot(robot_heading) < -kAlongCos || forward.isZero();
    const bool in_robot_way = close && along_robot &&
                              from_robot.dot(robot_heading) > 0.0 &&
                              std::abs(robot_across) < lane_m;
    const bool blocked = in_way || in_robot_way;
    // Turned back: in one of the two lanes however far the robot is (it
    // walks back), or out of both (it waits aside).
    const bool in_lanes = (along > 0.0 && std::abs(across) < lane_m) ||
                          (along_robot && from_robot.dot(robot_heading) > 0.0 &&
                           std::abs(robot_across) < lane_m);
    // Walking back would take it towards the robot (its path's end).
    const bool path_end = s.mode == Mode::kTurnedBack &&
                          Heading(m, s.clock_s, -1.0).dot(rel) > 0.0;

    switch (s.mode) {
      case Mode::kWalking:
        if (blocked) {
          s.mode = Mode::kStopped;
          s.held_s = 0.0;
          s.side.setZero();
        }
        break;
      case Mode::kStopped:
        if (!blocked) {
          s.mode = Mode::kWalking;
        } else if ((s.held_s += dt_s) >= options_.patience_s) {
          s.mode = Mode::kTurnedBack;
          s.held_s = 0.0;  // now how long it waited aside
        }
        break;
      case Mode::kTurnedBack:
        // Out of the way it waits until the robot is past (no longer ahead
        // on its way) or for wait_aside_s at most.
        if (!in_lanes && along <= 0.0) {
          s.mode = Mode::kWalking;
        } else if (!in_lanes || path_end) {
          if ((s.held_s += dt_s) >= options_.wait_aside_s)
            s.mode = Mode::kWalking;
        }
        break;
    }

    double clock = s.clock_s;
    Eigen::Vector2d offset = s.offset_m;
    if (s.mode == Mode::kWalking) clock += dt_s;
    if (s.mode == Mode::kTurnedBack && in_lanes && !path_end) clock -= dt_s;
    if (s.mode == Mode::kStopped || s.mode == Mode::kTurnedBack) {
      // Aside: out of the robot's lane, across the robot's heading, when
      // it stands ahead of the robot in that lane (further to the side it
      // stands on, to the robot's left when dead ahead: a person meeting
      // the robot head on steps across its own way alike, but one the robot
      // meets at an angle or at its path's end must leave the robot's lane,
      // not its own); else across its own way, away from the robot when the
      // robot is in its lane, else further to the side of the robot's lane
      // it stands on; on the other side when the floor is taken; as far as
      // max_side_step_m from its path.
      const Eigen::Vector2d left(-forward.y(), forward.x());
      const Eigen::Vector2d robot_left(-robot_heading.y(), robot_heading.x());
      const bool in_robot_lane = from_robot.dot(robot_heading) > 0.0 &&
                                 std::abs(robot_across) < lane_m;
      // The direction is kept while it stops (no dithering across the lane).
      if (s.side.isZero()) {
        if (in_robot_lane) {
          s.side = robot_across < 0.0 ? -robot_left : robot_left;
        } else if (along > 0.0 && std::abs(across) < lane_m) {
          s.side = across > 0.0 ? -left : left;
        } else {
          s.side = left.dot(robot_left) * robot_across < 0.0 ? -left : left;
        }
      }
      for (int attempt = 0; attempt < 2; ++attempt) {
        const Eigen::Vector2d aside =
            offset + s.side * (options_.side_step_mps * dt_s);
        if (aside.norm() > options_.max_side_step_m) break;
        if (Clearance(*world_, MovingObjectPosition(m, clock) + aside,
                      std::nan(""), m.height_m) >= m.radius_m) {
          offset = aside;
          break;
        }
        // Taken at once: the other side; taken after a step aside: stay.
        if (offset.dot(s.side) > kSideTriedM) break;
        s.side = -s.side;
      }
    } else if (gap > options_.clearance_m) {
      offset = Shrunk(offset, options_.return_mps * dt_s);
    }
    // Onto floor where it keeps clear of the solids: else as far off its
    // path as it was, else back towards it (the path itself is the world's
    // business).
    const Eigen::Vector2d on_path = MovingObjectPosition(m, clock);
    const auto clear = [&](const Eigen::Vector2d& o) {
      return o.isZero() || Clearance(*world_, on_path + o, std::nan(""),
                                     m.height_m) >= m.radius_m;
    };
    if (!clear(offset)) {
      offset = clear(s.offset_m)
                   ? s.offset_m
                   : Shrunk(s.offset_m, options_.return_mps * dt_s);
    }
    const Eigen::Vector2d next = on_path + offset;
    // Never into the robot.
    const double next_gap = robot_gap(next);
    if (next_gap < options_.keep_off_m && next_gap < gap) continue;
    s.clock_s = clock;
    s.offset_m = offset;
    positions_[i] = next;
  }
}

double ClearanceAmong(const World& world,
                      const std::vector<Eigen::Vector2d>& people,
                      const Eigen::Vector2d& point, double height_m) {
  double best = Clearance(world, point, std::nan(""), height_m);
  for (size_t i = 0; i < people.size(); ++i) {
    best = std::min(
        best, (point - people[i]).norm() - world.moving_objects[i].radius_m);
  }
  return best;
}

}  // namespace ltnav::drivers::sim
