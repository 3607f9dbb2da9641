#include "engine/geometry/bearing.h"

#include <Eigen/Geometry>
#include <cmath>
#include <utility>
#include <vector>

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

double AngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

AzEl MedianHeading(const std::vector<AzEl>& headings) {
  LTNAV_CHECK(!headings.empty()) << "median heading of no headings";
  std::vector<double> azimuths;
  std::vector<double> elevations;
  azimuths.reserve(headings.size());
  elevations.reserve(headings.size());
  for (const AzEl& h : headings) {
    azimuths.push_back(h.azimuth_rad);
    elevations.push_back(h.elevation_rad);
  }
  AzEl out;
  out.azimuth_rad = CircularMedian(std::move(azimuths));
  out.elevation_rad = CircularMedian(std::move(elevations));
  return out;
}

Eigen::Vector3d HeadingVector(const AzEl& heading) {
  return Eigen::Vector3d(std::cos(heading.azimuth_rad),
                         std::sin(heading.azimuth_rad),
                         std::sin(heading.elevation_rad));
}

}  // namespace ltnav::engine
