#pragma once

// Automatic ring calibration from one catadioptric image. Two kinds of
// mirror:
// - a bright disc on a darker surround: the disc's circular edge, which
//   must step from bright to dark on most of its visible length;
// - a mirror without a dark surround (a bright housing or tube): the rim is
//   the texture boundary, the circle on which most rays meet a radial edge
//   and beyond which the out-of-focus housing is smooth. Its centre is then
//   taken from the camera's own reflection (a small circle seen all round,
//   which the image never clips), and both centres must agree.
// Finds the centre, the outer radius and the dark centre's radius; the
// elevation model is left at the defaults of `RingEstimateOptions` (a ring
// image alone does not tell it). When neither kind is found with
// confidence it refuses, and the message gives the measured values and the
// rules they missed.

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
