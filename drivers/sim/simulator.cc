#include "drivers/sim/simulator.h"

#include <cmath>

#include "engine/common/validate.h"

namespace ltnav::drivers::sim {
namespace {

constexpr uint64_t kCameraStream = 0x63616d657261;     // "camera"
constexpr uint64_t kCompassStream = 0x636f6d70617373;  // "compass"

}  // namespace

engine::Status SimulatorOptions::Validate() const {
  if (engine::Status s = robot.Validate("/robot"); !s) return s;
  if (engine::Status s = camera.Validate("/camera"); !s) return s;
  if (engine::Status s = people.Validate(); !s) return s;
  const double step_s = engine::ToSeconds(physics_step);
  return engine::FirstError({
      engine::Require(step_s > 0.0 && step_s * camera.rate_hz <= 1.0,
                      "physics_step_s", "in (0, 1/rate_hz]", step_s),
      engine::RequireNonNegative("compass.bias_stddev_rad",
                                 compass.bias_stddev_rad),
      engine::RequireNonNegative("compass.drift_rad_per_sqrt_s",
                                 compass.drift_rad_per_sqrt_s),
      engine::RequireNonNegative("compass.noise_stddev_rad",
                                 compass.noise_stddev_rad),
  });
}

Simulator::Simulator(const World& world, const SimulatorOptions& options,
                     uint64_t seed)
    : world_(world),
      options_(options),
      seed_(seed),
      robot_(options.robot, world.world_from_start, seed),
      camera_(options.camera, world),
      people_(world, options.people, 0.0),
      camera_random_(seed, kCameraStream),
      compass_random_(seed, kCompassStream),
      frame_period_(engine::FromSeconds(1.0 / options.camera.rate_hz)) {
  LTNAV_CHECK(options_.Validate().has_value())
      << options_.Validate().error().message;
  compass_bias_rad_ =
      compass_random_.Normal(0.0, options_.compass.bias_stddev_rad);
  // People who give way are where People puts them, for the camera too;
  // without, the timetables, exactly as before.
  if (options_.people.give_way) camera_.UseMovingCentres(&people_.positions());
}

void Simulator::AdvanceTo(engine::Timestamp until) {
  // The world's geometry, people where they are at the end of the step.
  const bool give_way = options_.people.give_way;
  const ClearanceField clearance = [this,
                                    give_way](const Eigen::Vector2d& point) {
    if (give_way) {
      return ClearanceAmong(world_, people_.positions(), point,
                            options_.robot.height_m);
    }
    return Clearance(world_, point, engine::ToSeconds(now_.time_since_epoch()),
                     options_.robot.height_m);
  };
  const double dt_s = engine::ToSeconds(options_.physics_step);
  while (now_ + options_.physics_step <= until) {
    now_ += options_.physics_step;
    // Without give_way this is the timetable (people() for the caller).
    people_.Step(dt_s, engine::ToSeconds(now_.time_since_epoch()),
                 robot_.world_from_body(), options_.robot.radius_m);
    robot_.Step(options_.physics_step, now_, clearance);
  }
}

void Simulator::CaptureFrame(engine::Observation& observation,
                             FrameTruth& truth) {
  AdvanceTo(next_frame_);
  // Frames fall between physics steps when the period is not a multiple of
  // the step; the frame sees the state of the last step before it.
  observation.stamp = next_frame_;
  truth.stamp = next_frame_;
  truth.world_from_body = robot_.world_from_body();
  truth.odom_from_body = robot_.odom_from_body();
  const BodyMotion motion{robot_.linear_mps(), robot_.angular_radps()};
  camera_.Observe(robot_.world_from_body(), motion,
                  engine::ToSeconds(next_frame_.time_since_epoch()),
                  camera_random_, observation, truth);
  next_frame_ += frame_period_;
}

engine::Result<CompassReading> Simulator::ReadCompass() {
  if (!options_.compass.enabled)
    return engine::Unavailable("the simulated compass is disabled");
  const double dt_s = engine::ToSeconds(now_ - compass_time_);
  compass_time_ = now_;
  compass_bias_rad_ +=
      compass_random_.Normal(0.0, options_.compass.drift_rad_per_sqrt_s *
                                      std::sqrt(std::max(dt_s, 0.0)));
  // The device reports a heading clockwise from north (world +y); the driver
  // turns it into yaw at once (drivers/README.md).
  const double heading_rad = engine::WrapToPi(
      engine::kPi / 2 - robot_.world_from_body().yaw_rad - compass_bias_rad_ -
      compass_random_.Normal(0.0, options_.compass.noise_stddev_rad));
  CompassReading reading;
  reading.stamp = now_;
  reading.yaw_rad = engine::WrapToPi(engine::kPi / 2 - heading_rad);
  reading.stddev_rad = options_.compass.noise_stddev_rad;
  return reading;
}

}  // namespace ltnav::drivers::sim
