#pragma once

// A real camera behind the CameraSource seam (drivers/camera.h): images from
// an ImageSource run through the engine's vision front-end and come out as
// landmark observations. OpenCV-free, so the server can build one.

#include <memory>
#include <string>

#include "drivers/camera.h"
#include "drivers/camera/panorama_snapshot.h"
#include "drivers/clock.h"
#include "engine/common/result.h"

namespace ltnav::drivers {

struct VisionCameraOptions {
  std::string input{};   // folder or video file; with `capture`, a device
  bool capture = false;  // OpenCV capture device (V4L2 index or URL)
  double rate_hz = 5.0;
  bool loop = false;  // replay only
  bool paced = true;  // replay only: wait for each frame's time
  // The ring calibration file's text (engine/vision/ring_calibration.h);
  // empty: estimated from the first frame.
  std::string calibration_json{};
  bool panorama_input = false;  // the images are panoramas already
  int target_features = 500;
};

// Next() and rate_hz() are robot-loop only (CameraSource);
// LatestPanoramaJpeg() may be called from any thread at any time.
class VisionCameraSource : public CameraSource {
 public:
  // The dashboard's Camera view (Fig. 5): the panorama core (360°,
  // no seam overlap; engine::Panorama's column ↔ azimuth convention, as
  // PanoramaSnapshot's: azimuth +180° at the left edge, ahead in the middle)
  // of the last frame Next() processed, encoded as a JPEG on this call.
  // kUnavailable before the first frame, kInternal if encoding fails.
  virtual engine::Result<EncodedImage> LatestPanoramaJpeg() const = 0;
};

// Opens the image source (replay fails here when the path is wrong; a
// capture device connects on the first frame). The clock must outlive the
// camera.
engine::Result<std::unique_ptr<VisionCameraSource>> OpenVisionCamera(
    const VisionCameraOptions& options, const Clock& clock);

}  // namespace ltnav::drivers
