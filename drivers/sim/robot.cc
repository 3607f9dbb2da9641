#include "drivers/sim/robot.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "drivers/sim/internal/validate.h"

namespace ltnav::drivers::sim {
namespace {

// Stream of the robot's draws under the run seed.
constexpr uint64_t kRobotStream = 0x726f626f74;  // "robot"

// The disc counts as touching the geometry within this gap, m.
constexpr double kContactM = 1e-5;
// At a touch, how far along the arc a step looks to tell pushing into the
// geometry from moving along or away from it, m.
constexpr double kProbeM = 1e-4;
// Conservative advancement reaches a touch in a few iterations head-on and
// in more at a grazing angle; past this many the disc stops where it is (clear
// of the geometry, a hair from it).
constexpr int kMaxAdvances = 1000;

struct Ramp {
  double end;   // velocity at the end of the step
  double mean;  // time-average over the step (exact for a linear ramp)
};

// Moves `v` towards `target` for `dt_s` at `accel` when speeding up, at
// `decel` when slowing down.
Ramp RampTo(double v, double target, double accel, double decel, double dt_s) {
  const bool speeding_up = std::abs(target) > std::abs(v) && target * v >= 0.0;
  const double rate = speeding_up ? accel : decel;
  const double gap = target - v;
  const double ramp_s = std::abs(gap) / rate;
  if (ramp_s >= dt_s) {
    const double end = v + std::copysign(rate * dt_s, gap);
    return {end, 0.5 * (v + end)};
  }
  return {target,
          (0.5 * (v + target) * ramp_s + target * (dt_s - ramp_s)) / dt_s};
}

}  // namespace

engine::Status RobotOptions::Validate(const std::string& prefix) const {
  const std::pair<const char*, double> positive[] = {
      {"max_linear_mps", max_linear_mps},
      {"max_angular_radps", max_angular_radps},
      {"linear_accel_mps2", linear_accel_mps2},
      {"linear_decel_mps2", linear_decel_mps2},
      {"angular_accel_radps2", angular_accel_radps2},
      {"angular_decel_radps2", angular_decel_radps2},
      {"track_width_m", track_width_m},
      {"radius_m", radius_m},
      {"height_m", height_m},
      {"command_timeout_s", engine::ToSeconds(command_timeout)},
  };
  for (const auto& [name, value] : positive) {
    if (engine::Status s = engine::RequirePositive(name, value); !s) {
      return internal::UnderPointer(prefix, s);
    }
  }
  const std::pair<const char*, double> fractions[] = {
      {"slip_stddev", slip_stddev},
      {"encoder_scale_stddev", encoder_scale_stddev},
      {"encoder_noise_stddev", encoder_noise_stddev},
  };
  for (const auto& [name, value] : fractions) {
    if (engine::Status s =
            engine::RequireInRange(name, value, engine::ClosedOpen(0.0, 0.2));
        !s) {
      return internal::UnderPointer(prefix, s);
    }
  }
  return engine::OkStatus();
}

void IntegrateArc(double ds_m, double dtheta_rad, PlanarPose& pose) {
  const double yaw = pose.yaw_rad;
  if (std::abs(dtheta_rad) < 1e-12) {
    pose.x_m += ds_m * std::cos(yaw + 0.5 * dtheta_rad);
    pose.y_m += ds_m * std::sin(yaw + 0.5 * dtheta_rad);
  } else {
    const double r = ds_m / dtheta_rad;
    pose.x_m += r * (std::sin(yaw + dtheta_rad) - std::sin(yaw));
    pose.y_m -= r * (std::cos(yaw + dtheta_rad) - std::cos(yaw));
  }
  pose.yaw_rad = engine::WrapToPi(yaw + dtheta_rad);
}

DiffDriveRobot::DiffDriveRobot(const RobotOptions& options,
                               const PlanarPose& world_from_body, uint64_t seed)
    : options_(options),
      random_(seed, kRobotStream),
      world_from_body_(world_from_body) {
  LTNAV_CHECK(options_.Validate().has_value())
      << options_.Validate().error().message;
  left_scale_ = 1.0 + random_.Normal(0.0, options_.encoder_scale_stddev);
  right_scale_ = 1.0 + random_.Normal(0.0, options_.encoder_scale_stddev);
}

void DiffDriveRobot::Command(const VelocityCommand& command,
                             engine::Timestamp now) {
  LTNAV_CHECK(std::isfinite(command.linear_mps) &&
              std::isfinite(command.angular_radps))
      << "velocity command " << command.linear_mps << ", "
      << command.angular_radps;
  if (emergency_stopped()) return;
  target_.linear_mps = std::clamp(command.linear_mps, -options_.max_linear_mps,
                                  options_.max_linear_mps);
  target_.angular_radps =
      std::clamp(command.angular_radps, -options_.max_angular_radps,
                 options_.max_angular_radps);
  last_command_ = now;
  has_command_ = true;
}

double DiffDriveRobot::FreeShare(double ds_m, double dtheta_rad, double gap_m,
                                 const ClearanceField& clearance) const {
  const double length = std::abs(ds_m);  // the disc's centre moves this far
  if (length == 0.0) return 1.0;         // turning in place moves no outline
  const auto gap_at = [&](double share) {
    PlanarPose p = world_from_body_;
    IntegrateArc(share * ds_m, share * dtheta_rad, p);
    return clearance({p.x_m, p.y_m}) - options_.radius_m;
  };
  // Never nearer than at the start: a disc that something pressed into
  // (a person walking) may move out, not further in.
  const double floor = std::min(0.0, gap_m);
  double share = 0.0;
  double gap = gap_m;
  for (int i = 0; i < kMaxAdvances; ++i) {
    const double slack = gap - floor;
    if (slack <= kContactM) {
      // Touching: on along the arc only if that does not press in.
      const double probe = std::min(1.0 - share, kProbeM / length);
      const double next = gap_at(share + probe);
      if (next < gap - 1e-12) return share;
      share += probe;
      gap = next;
      if (share >= 1.0) return 1.0;
      continue;
    }
    // Conservative advancement: the centre moves at most `length` per unit
    // share and the clearance is 1-Lipschitz, so the disc cannot close
    // `slack` before this share. No step tunnels through a thin wall.
    const double advance = slack / length;
    if (share + advance >= 1.0) return 1.0;
    share += advance;
    gap = gap_at(share);
  }
  return share;
}

void DiffDriveRobot::SetContact(bool contact, engine::Timestamp now) {
  if (!contact) {
    stalled_since_.reset();
    return;
  }
  if (!stalled_since_) {
    stalled_since_ = now;
    ++contacts_;
  }
}

void DiffDriveRobot::Step(engine::Duration dt, engine::Timestamp now,
                          const ClearanceField& clearance) {
  LTNAV_CHECK(dt.count() > 0) << "robot step " << dt.count() << " ns";
  const double dt_s = engine::ToSeconds(dt);
  // The gap between the disc and the geometry, and whether something is
  // pressed into it.
  const double gap =
      clearance ? clearance({world_from_body_.x_m, world_from_body_.y_m}) -
                      options_.radius_m
                : std::numeric_limits<double>::infinity();
  const bool pressed = gap < -kContactM;
  if (emergency_stopped()) {
    linear_mps_ = angular_radps_ = 0.0;
    odom_linear_mps_ = odom_angular_radps_ = 0.0;
    has_command_ = false;
    SetContact(pressed, now);
    return;
  }
  const bool timed_out =
      !has_command_ || (now - dt) - last_command_ >= options_.command_timeout;
  const VelocityCommand target = timed_out ? VelocityCommand::Stop() : target_;
  const Ramp v =
      RampTo(linear_mps_, target.linear_mps, options_.linear_accel_mps2,
             options_.linear_decel_mps2, dt_s);
  const Ramp w = RampTo(angular_radps_, target.angular_radps,
                        options_.angular_accel_radps2,
                        options_.angular_decel_radps2, dt_s);
  linear_mps_ = v.end;
  angular_radps_ = w.end;

  // Wheel travel this step, then what the ground did and what the encoders
  // (as odometry believes them) said.
  const double half_track = 0.5 * options_.track_width_m;
  const double left = (v.mean - w.mean * half_track) * dt_s;
  const double right = (v.mean + w.mean * half_track) * dt_s;
  if (left == 0.0 && right == 0.0) {
    odom_linear_mps_ = odom_angular_radps_ = 0.0;
    SetContact(pressed, now);
    return;
  }
  const double true_left =
      left * (1.0 + random_.Normal(0.0, options_.slip_stddev));
  const double true_right =
      right * (1.0 + random_.Normal(0.0, options_.slip_stddev));
  const double odom_left =
      left * (left_scale_ + random_.Normal(0.0, options_.encoder_noise_stddev));
  const double odom_right =
      right *
      (right_scale_ + random_.Normal(0.0, options_.encoder_noise_stddev));
  const double true_ds = 0.5 * (true_left + true_right);
  const double true_dtheta = (true_right - true_left) / options_.track_width_m;
  const double odom_ds = 0.5 * (odom_left + odom_right);
  const double odom_dtheta = (odom_right - odom_left) / options_.track_width_m;
  // At a contact the wheels' common travel stops: the share of the arc
  // before it is driven, the rest of the turn happens in place (a disc's
  // outline does not move), and the encoders count the same.
  const double share =
      clearance ? FreeShare(true_ds, true_dtheta, gap, clearance) : 1.0;
  if (share == 1.0) {
    IntegrateArc(true_ds, true_dtheta, world_from_body_);
    IntegrateArc(odom_ds, odom_dtheta, odom_from_body_);
  } else {
    IntegrateArc(share * true_ds, share * true_dtheta, world_from_body_);
    IntegrateArc(0.0, (1.0 - share) * true_dtheta, world_from_body_);
    IntegrateArc(share * odom_ds, share * odom_dtheta, odom_from_body_);
    IntegrateArc(0.0, (1.0 - share) * odom_dtheta, odom_from_body_);
  }
  // Pushing: the motors drove the wheels' common travel into the
  // geometry (not the slip of a turn in place) and stall.
  const bool pushed = share < 1.0 && v.mean != 0.0;
  if (pushed) linear_mps_ = 0.0;
  odom_linear_mps_ = share * odom_ds / dt_s;
  odom_angular_radps_ = odom_dtheta / dt_s;
  SetContact(pressed || pushed, now);
}

}  // namespace ltnav::drivers::sim
