#pragma once

// The ring estimator's second search, for a mirror without a dark surround
// (a bright housing or a glass tube): the rim as the texture boundary, its
// centre fixed by the camera's own reflection. Private to engine/vision.

#include <opencv2/core.hpp>
#include <optional>
#include <string>

#include "engine/vision/internal/rim_circle.h"

namespace ltnav::engine::internal {

struct TextureResult {
  std::optional<Circle> rim;
  std::string why_not;  // when !rim
};

// The rim in `grey_work`, a grey copy of the image exactly kWorkingHeightPx
// tall (the constants are in its pixels); or, when none is found with
// confidence, the measured values and the rules they missed.
TextureResult FindTextureRim(const cv::Mat& grey_work);

}  // namespace ltnav::engine::internal
