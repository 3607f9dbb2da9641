#pragma once

// Bearings (DESIGN §2): unit vectors in a frame that follows REP-103 (x
// forward, y left, z up). Azimuth a counter-clockwise from +x about +z,
// elevation e up from the x-y plane: l = (cos e cos a, cos e sin a, sin e).

#include <Eigen/Core>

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

}  // namespace ltnav::engine
