#pragma once

// Automatic ring calibration from one catadioptric image: the
// mirror shows as a bright disc on a darker background, with the camera's
// own dark reflection at its centre. Finds the disc's centre and outer
// radius and the dark centre's radius; the elevation model is left at the
// defaults of `RingEstimateOptions` (a ring image alone does not tell it).

#include <opencv2/core.hpp>

#include "engine/common/result.h"
#include "engine/vision/ring_calibration.h"

namespace ltnav::engine {

struct RingEstimateOptions {
  // Elevations given to the estimated ring (linear model).
  double elevation_at_inner_rad = -0.52359877559829887;  // −30°
  double elevation_at_outer_rad = 0.97738438111682457;   // +56°
  // The usable ring is shrunk by this fraction of the outer radius at both
  // edges, so the blurred rim and the centre's edge are not unwarped.
  double margin_fraction = 0.02;
};

// `image` is 8-bit grey or BGR. Fails with kFailedPrecondition when no
// disc-like bright region is found (e.g. a panorama, or an image without a
// visible mirror rim), kInvalidArgument for an empty or non-8-bit image.
Result<RingCalibration> EstimateRingCalibration(
    const cv::Mat& image, const RingEstimateOptions& options = {});

}  // namespace ltnav::engine
