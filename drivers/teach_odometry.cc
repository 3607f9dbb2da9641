#include "drivers/teach_odometry.h"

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

}  // namespace ltnav::drivers
