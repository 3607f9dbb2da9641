#include "engine/geometry/bearing.h"

#include <cmath>

#include "engine/common/angles.h"
#include "engine/common/check.h"

namespace ltnav::engine {

Bearing BearingFromAzEl(double azimuth_rad, double elevation_rad) {
  const double c = std::cos(elevation_rad);
  return Bearing(c * std::cos(azimuth_rad), c * std::sin(azimuth_rad),
                 std::sin(elevation_rad));
}

AzEl AzElFromBearing(const Eigen::Vector3d& bearing) {
  const double norm = bearing.norm();
  LTNAV_CHECK(norm > 0.0) << "azimuth/elevation of a zero vector";
  const Eigen::Vector3d l = bearing / norm;
  const double horizontal = std::hypot(l.x(), l.y());
  AzEl out;
  out.elevation_rad = std::atan2(l.z(), horizontal);
  out.azimuth_rad = horizontal > 0.0 ? WrapToPi(std::atan2(l.y(), l.x())) : 0.0;
  return out;
}

}  // namespace ltnav::engine
