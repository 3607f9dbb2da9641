#include "drivers/teach_odometry.h"

#include <algorithm>
#include <cmath>

namespace ltnav::drivers {

std::optional<engine::TeachOdometry> ToTeachOdometry(const Odometry& odometry) {
  const PlanarPose& p = odometry.odom_from_body;
  if (!std::isfinite(p.x_m) || !std::isfinite(p.y_m) ||
      !std::isfinite(p.yaw_rad)) {
    return std::nullopt;
  }
  return engine::TeachOdometry{p.x_m, p.y_m, p.yaw_rad};
}

std::optional<engine::Timestamp> StalledSince(
    const Odometry& odometry, engine::Timestamp observation_stamp) {
  if (!odometry.stalled_since) return std::nullopt;
  const engine::Duration held = std::max(
      engine::Duration::zero(), odometry.stamp - *odometry.stalled_since);
  return observation_stamp - held;
}

}  // namespace ltnav::drivers
