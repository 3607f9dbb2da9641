#pragma once

// JPEG encoding for the dashboard's Camera view: the one place that turns a
// panorama image into drivers::EncodedImage (panorama_snapshot.h, the
// simulator's; vision_camera.h, a real camera's).

#include <opencv2/core.hpp>

#include "drivers/camera/panorama_snapshot.h"
#include "engine/common/result.h"

namespace ltnav::drivers {

// `image` (8-bit, grey or BGR) at JPEG quality 80; kInternal naming `what`
// if OpenCV cannot encode it.
engine::Result<EncodedImage> EncodeJpeg(const cv::Mat& image, const char* what);

}  // namespace ltnav::drivers
