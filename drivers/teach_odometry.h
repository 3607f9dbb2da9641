#pragma once

// The one conversion from a base's wheel odometry (drivers/base.h) to the
// odometry input of the engine's Teacher and Repeater, and of its stall to
// the Repeater's. Every caller that hands a base's reading to the engine
// goes through it, so they all drop the same readings: none at all, or one
// with a non-finite pose (a driver bug or a corrupt report), which the
// engine would refuse.

#include <optional>

#include "drivers/base.h"
#include "engine/common/result.h"
#include "engine/teach_repeat/teacher.h"

namespace ltnav::drivers {

// The pose of `odometry` (odom_from_body), or nothing when x_m, y_m or
// yaw_rad is not finite.
std::optional<engine::TeachOdometry> ToTeachOdometry(const Odometry& odometry);

// Nothing for no reading.
inline std::optional<engine::TeachOdometry> ToTeachOdometry(
    const std::optional<Odometry>& odometry) {
  if (!odometry) return std::nullopt;
  return ToTeachOdometry(*odometry);
}
inline std::optional<engine::TeachOdometry> ToTeachOdometry(
    const engine::Result<Odometry>& odometry) {
  if (!odometry) return std::nullopt;
  return ToTeachOdometry(*odometry);
}

// The stall of `odometry` (Odometry::stalled_since) moved onto the clock of
// an observation stamped `observation_stamp`, for Repeater::Step: as long
// before that stamp as the stall had lasted at the reading's own stamp
// (a base's clock need not be the camera's). Nothing while the wheels turn
// freely or for no reading. A stall stamped after its reading counts as
// just begun.
std::optional<engine::Timestamp> StalledSince(
    const Odometry& odometry, engine::Timestamp observation_stamp);
inline std::optional<engine::Timestamp> StalledSince(
    const std::optional<Odometry>& odometry,
    engine::Timestamp observation_stamp) {
  if (!odometry) return std::nullopt;
  return StalledSince(*odometry, observation_stamp);
}
inline std::optional<engine::Timestamp> StalledSince(
    const engine::Result<Odometry>& odometry,
    engine::Timestamp observation_stamp) {
  if (!odometry) return std::nullopt;
  return StalledSince(*odometry, observation_stamp);
}

}  // namespace ltnav::drivers
