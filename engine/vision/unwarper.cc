#include "engine/vision/unwarper.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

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
  Unwarper u(panorama,
             {calibration.image_width_px, calibration.image_height_px});
  const double handedness = calibration.azimuth_counter_clockwise ? 1.0 : -1.0;
  // Continuous image coordinates (pixel centres at +0.5) of every panorama
  // pixel; NaN where the ring does not see the elevation.
  const float kOutside = std::numeric_limits<float>::quiet_NaN();
  cv::Mat map(panorama.height_px(), panorama.width_px(), CV_32FC2);
  for (int r = 0; r < map.rows; ++r) {
    cv::Vec2f* row = map.ptr<cv::Vec2f>(r);
    for (int c = 0; c < map.cols; ++c) {
      const AzEl ae =
          AzElFromBearing(panorama.BearingFromPixel({c + 0.5, r + 0.5}));
      const double radius = calibration.RadiusAtElevation(ae.elevation_rad);
      if (radius < 0.0) {
        row[c] = cv::Vec2f(kOutside, kOutside);
        continue;
      }
      const double phi =
          calibration.forward_image_angle_rad + handedness * ae.azimuth_rad;
      row[c] = cv::Vec2f(
          static_cast<float>(calibration.centre_x_px + radius * std::cos(phi)),
          static_cast<float>(calibration.centre_y_px - radius * std::sin(phi)));
    }
  }

  // The working resolution: the median distance between neighbouring
  // samples (along the row and down the column, their geometric mean), and
  // the bounding box of all samples.
  std::vector<double> spacing;
  spacing.reserve(static_cast<size_t>(map.rows) * map.cols);
  double x_min = std::numeric_limits<double>::infinity(), y_min = x_min;
  double x_max = -x_min, y_max = -x_min;
  for (int r = 0; r + 1 < map.rows; ++r) {
    for (int c = 0; c + 1 < map.cols; ++c) {
      const cv::Vec2f p = map.at<cv::Vec2f>(r, c);
      const cv::Vec2f right = map.at<cv::Vec2f>(r, c + 1);
      const cv::Vec2f down = map.at<cv::Vec2f>(r + 1, c);
      if (std::isnan(p[0]) || std::isnan(right[0]) || std::isnan(down[0]))
        continue;
      spacing.push_back(std::sqrt(cv::norm(right - p) * cv::norm(down - p)));
    }
  }
  for (int r = 0; r < map.rows; ++r) {
    for (int c = 0; c < map.cols; ++c) {
      const cv::Vec2f p = map.at<cv::Vec2f>(r, c);
      if (std::isnan(p[0])) continue;
      x_min = std::min<double>(x_min, p[0]);
      x_max = std::max<double>(x_max, p[0]);
      y_min = std::min<double>(y_min, p[1]);
      y_max = std::max<double>(y_max, p[1]);
    }
  }
  int k = 1;
  if (!spacing.empty()) {
    std::nth_element(spacing.begin(), spacing.begin() + spacing.size() / 2,
                     spacing.end());
    k = std::max(1, static_cast<int>(std::floor(spacing[spacing.size() / 2])));
  }
  cv::Rect roi(0, 0, u.input_size_.width, u.input_size_.height);
  if (k > 1 && x_min <= x_max) {
    // The samples' box, a block of margin, clipped, a multiple of k.
    const cv::Rect box(cv::Point(static_cast<int>(std::floor(x_min)) - k,
                                 static_cast<int>(std::floor(y_min)) - k),
                       cv::Point(static_cast<int>(std::ceil(x_max)) + k + 1,
                                 static_cast<int>(std::ceil(y_max)) + k + 1));
    roi = box & roi;
    roi.width -= roi.width % k;
    roi.height -= roi.height % k;
    if (roi.width < k || roi.height < k) {
      k = 1;
      roi = cv::Rect(0, 0, u.input_size_.width, u.input_size_.height);
    }
  }
  u.working_factor_ = k;
  u.working_roi_ = roi;
  // Continuous input coordinates -> OpenCV's (pixel centres at integers) of
  // the working image: block j covers input [x0 + j k, x0 + (j + 1) k).
  for (int r = 0; r < map.rows; ++r) {
    cv::Vec2f* row = map.ptr<cv::Vec2f>(r);
    for (int c = 0; c < map.cols; ++c) {
      if (std::isnan(row[c][0])) {
        row[c] = cv::Vec2f(-1e4f, -1e4f);  // outside: the border colour
        continue;
      }
      row[c] = cv::Vec2f(static_cast<float>((row[c][0] - roi.x) / k - 0.5),
                         static_cast<float>((row[c][1] - roi.y) / k - 0.5));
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
    const cv::Mat* source = grey;
    if (working_factor_ > 1) {
      cv::resize((*grey)(working_roi_), small_,
                 cv::Size(working_roi_.width / working_factor_,
                          working_roi_.height / working_factor_),
                 0.0, 0.0, cv::INTER_AREA);
      source = &small_;
    }
    cv::remap(*source, out, map_xy_, map_frac_, cv::INTER_LINEAR,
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
    // Another panorama size: taken to span 360° and the panorama's
    // elevation range, resampled to the core (area filter when shrinking).
    const bool shrinking = image.cols > core || image.rows > height;
    cv::resize(*grey, small_, cv::Size(core, height), 0.0, 0.0,
               shrinking ? cv::INTER_AREA : cv::INTER_LINEAR);
    grey = &small_;
  }
  // Margins are copies of the columns across the seam (Panorama).
  out.create(height, panorama_.width_px(), CV_8UC1);
  (*grey)(cv::Rect(core - overlap, 0, overlap, height))
      .copyTo(out(cv::Rect(0, 0, overlap, height)));
  (*grey)(cv::Rect(0, 0, core, height))
      .copyTo(out(cv::Rect(overlap, 0, core, height)));
  (*grey)(cv::Rect(0, 0, overlap, height))
      .copyTo(out(cv::Rect(overlap + core, 0, overlap, height)));
  return OkStatus();
}

}  // namespace ltnav::engine
