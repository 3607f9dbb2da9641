#pragma once

// The camera seam (drivers/README.md): where landmark observations enter the
// system. A real camera source runs the engine's vision front-end on its
// panoramas; the simulator produces the landmarks directly. Nothing above
// this interface knows which one it talks to.

#include "engine/common/observation.h"
#include "engine/common/result.h"
#include "engine/common/time.h"

namespace ltnav::drivers {

// Robot-loop only: one thread calls Next(). Owned by the composition root
// through a unique_ptr.
class CameraSource {
 public:
  virtual ~CameraSource() = default;

  // Blocks until the next frame, at most `timeout` of the source's own time.
  // Returns the frame's landmarks stamped with the capture time (body frame,
  // REP-103). kDeadlineExceeded when no frame came in time, kUnavailable when
  // the source has failed or ended.
  virtual engine::Result<engine::Observation> Next(
      engine::Duration timeout) = 0;

  // The nominal frame rate, Hz (the simulator's default is 5 Hz, paper §VI).
  virtual double rate_hz() const = 0;
};

}  // namespace ltnav::drivers
