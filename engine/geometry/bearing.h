#pragma once

// Bearings (engine/README.md): unit vectors in a frame that follows REP-103 (x
// forward, y left, z up). Azimuth a counter-clockwise from +x about +z,
// elevation e up from the x-y plane: l = (cos e cos a, cos e sin a, sin e).

#include <Eigen/Core>
#include <vector>

namespace ltnav::engine {

using Bearing = Eigen::Vector3d;  // unit norm by construction

struct AzEl {
  double azimuth_rad = 0.0;    // [-π, π)
  double elevation_rad = 0.0;  // [-π/2, π/2]
};

Bearing BearingFromAzEl(double azimuth_rad, double elevation_rad);
inline Bearing BearingFromAzEl(const AzEl& a) {
  return BearingFromAzEl(a.azimuth_rad, a.elevation_rad);
}

// The azimuth and elevation of a non-zero vector (normalised first). At the
// poles the azimuth is 0.
AzEl AzElFromBearing(const Eigen::Vector3d& bearing);

// The angle between two non-zero vectors in [0, π], accurate near 0 and π
// (atan2 of |a × b| and a · b, not acos).
double AngleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b);

// The median heading of Eq. 7 (paper §V-B): the circular median of the
// azimuths and, separately, of the elevations. Precondition (checked): not
// empty.
AzEl MedianHeading(const std::vector<AzEl>& headings);

// The heading vector of Eq. 8: (cos a, sin a, sin e). As in the paper it is
// not a unit vector: its horizontal part has unit length and its z component
// is the sine of the elevation, so a controller can read the planar heading
// directly and the climb separately.
Eigen::Vector3d HeadingVector(const AzEl& heading);

}  // namespace ltnav::engine
