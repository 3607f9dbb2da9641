#pragma once

// Z∞ between two camera images (`ltnav vision estimate`): both
// images through the vision front-end, their landmarks matched, the matches
// into the Z∞ estimator. Reads the image files (a driver does I/O; the
// engine does not). OpenCV-free, so the server can call it.

#include <Eigen/Core>
#include <string>

#include "engine/common/result.h"
#include "engine/vision/ring_calibration.h"
#include "engine/zinf/zinf_types.h"

namespace ltnav::drivers {

struct ImagePairOptions {
  std::string reference_path{};
  std::string current_path{};
  // Ring calibration JSON; empty: estimated from the reference image.
  std::string calibration_json{};
  bool panorama_input = false;  // the images are panoramas already
  int target_features = 500;
};

struct ImagePairEstimate {
  engine::ZinfEstimate estimate;
  int reference_landmarks = 0;
  int current_landmarks = 0;
  int matches = 0;
};

// `ltnav vision calibrate`: the ring calibration estimated from one image
// (engine/vision/ring_estimator.h). With `preview_path`, also writes a PNG
// for a person to check it: the image (at most 1024 px wide) with the rim
// circles drawn (outer green, inner red, centre cross), and below it the
// unwarped panorama core. kNotFound for an unreadable image,
// kFailedPrecondition (with the estimator's reason) when no rim is found,
// kInternal when the preview cannot be written.
engine::Result<engine::RingCalibration> CalibrateRingImage(
    const std::string& image_path, const std::string& preview_path = "");

// kNotFound for an unreadable image, kInvalidArgument for a bad calibration
// or images that do not fit it, kFailedPrecondition when no ring can be
// estimated. Degenerate geometry is the estimate's status, not an error.
engine::Result<ImagePairEstimate> EstimateImagePair(
    const ImagePairOptions& options);

}  // namespace ltnav::drivers
