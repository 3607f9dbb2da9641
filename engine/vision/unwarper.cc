#include "engine/vision/unwarper.h"

#include <opencv2/imgproc.hpp>

#include <cmath>
#include <string>

#include "engine/common/angles.h"

namespace ltnav::engine {
namespace {

std::string SizeText(cv::Size s) {
  return std::to_string(s.width) + "x" + std::to_string(s.height);
}

}  // namespace

Result<Unwarper> Unwarper::ForRing(const RingCalibration& calibration,
                                   const Panorama& panorama) {
  if (Status s = calibration.Validate(); !s) return s.error();
  Unwarper u(panorama, {calibration.image_width_px, calibration.image_height_px});
  const double handedness = calibration.azimuth_counter_clockwise ? 1.0 : -1.0;
  cv::Mat map(panorama.height_px(), panorama.width_px(), CV_32FC2);
  for (int r = 0; r < map.rows; ++r) {
    cv::Vec2f* row = map.ptr<cv::Vec2f>(r);
    for (int c = 0; c < map.cols; ++c) {
      const AzEl ae =
          AzElFromBearing(panorama.BearingFromPixel({c + 0.5, r + 0.5}));
      const double radius = calibration.RadiusAtElevation(ae.elevation_rad);
      if (radius < 0.0) {
        row[c] = cv::Vec2f(-1e4f, -1e4f);  // outside: the border colour
        continue;
      }
      const double phi =
          calibration.forward_image_angle_rad + handedness * ae.azimuth_rad;
      // Continuous image coordinates (pixel centres at +0.5) -> OpenCV's
      // (pixel centres at integers).
      row[c] = cv::Vec2f(
          static_cast<float>(calibration.centre_x_px + radius * std::cos(phi) - 0.5),
          static_cast<float>(calibration.centre_y_px - radius * std::sin(phi) - 0.5));
    }
  }
  cv::convertMaps(map, cv::noArray(), u.map_xy_, u.map_frac_, CV_16SC2);
  return u;
}

Result<Unwarper> Unwarper::ForPanorama(const Panorama& panorama) {
  return Unwarper(panorama, {panorama.width_px(), panorama.height_px()});
}

Status Unwarper::Unwarp(const cv::Mat& image, cv::Mat& out) const {
  if (image.empty() || image.depth() != CV_8U ||
      (image.channels() != 1 && image.channels() != 3)) {
    return InvalidArgument("image must be a non-empty 8-bit grey or BGR image");
  }
  const cv::Mat* grey = &image;
  if (image.channels() == 3) {
    cv::cvtColor(image, grey_, cv::COLOR_BGR2GRAY);
    grey = &grey_;
  }
  if (is_ring()) {
    if (image.size() != input_size_) {
      return InvalidArgument("ring image must be " + SizeText(input_size_) +
                             " as calibrated, got " + SizeText(image.size()));
    }
    cv::remap(*grey, out, map_xy_, map_frac_, cv::INTER_LINEAR,
              cv::BORDER_CONSTANT, cv::Scalar(0));
    return OkStatus();
  }
  const int overlap = panorama_.options().overlap_px;
  const int core = panorama_.core_width_px();
  const int height = panorama_.height_px();
  if (image.size() == input_size_) {
    grey->copyTo(out);
    return OkStatus();
  }
  if (image.size() != cv::Size(core, height)) {
    return InvalidArgument("panorama image must be " + SizeText(input_size_) +
                           " or " + SizeText({core, height}) + " (no overlap), got " +
                           SizeText(image.size()));
  }
  // Margins are copies of the columns across the seam (Panorama).
  out.create(height, panorama_.width_px(), CV_8UC1);
  (*grey)(cv::Rect(core - overlap, 0, overlap, height))
      .copyTo(out(cv::Rect(0, 0, overlap, height)));
  grey->copyTo(out(cv::Rect(overlap, 0, core, height)));
  (*grey)(cv::Rect(0, 0, overlap, height))
      .copyTo(out(cv::Rect(overlap + core, 0, overlap, height)));
  return OkStatus();
}

}  // namespace ltnav::engine
