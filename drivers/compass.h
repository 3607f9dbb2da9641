#pragma once

// The optional compass/IMU seam. Compass headings (clockwise from north)
// become yaw (counter-clockwise from +x = east) inside the driver, never
// later (drivers/README.md): yaw_rad = WrapToPi(π/2 - heading_rad).

#include "engine/common/result.h"
#include "engine/common/time.h"

namespace ltnav::drivers {

struct CompassReading {
  engine::Timestamp stamp;
  double yaw_rad = 0.0;     // body yaw in the east-north-up frame, [-π, π)
  double stddev_rad = 0.0;  // the driver's one-sigma noise estimate
};

// Robot-loop only.
class Compass {
 public:
  virtual ~Compass() = default;

  // The latest reading; kUnavailable when the device has none.
  virtual engine::Result<CompassReading> Read() = 0;
};

}  // namespace ltnav::drivers
