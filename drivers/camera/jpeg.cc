#include "drivers/camera/jpeg.h"

#include <opencv2/imgcodecs.hpp>
#include <string>
#include <vector>

namespace ltnav::drivers {

engine::Result<EncodedImage> EncodeJpeg(const cv::Mat& image,
                                        const char* what) {
  std::vector<uchar> buffer;
  if (!cv::imencode(".jpg", image, buffer, {cv::IMWRITE_JPEG_QUALITY, 80})) {
    return engine::Internal(std::string(what) + ": JPEG encoding failed");
  }
  EncodedImage jpeg;
  jpeg.content_type = "image/jpeg";
  jpeg.bytes.assign(buffer.begin(), buffer.end());
  jpeg.width_px = image.cols;
  jpeg.height_px = image.rows;
  return jpeg;
}

}  // namespace ltnav::drivers
