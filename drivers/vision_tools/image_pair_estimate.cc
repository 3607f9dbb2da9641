#include "drivers/vision_tools/image_pair_estimate.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <utility>
#include <vector>

#include "engine/vision/front_end.h"
#include "engine/vision/matcher.h"
#include "engine/vision/ring_calibration.h"
#include "engine/vision/ring_estimator.h"
#include "engine/zinf/zinf_estimator.h"

namespace ltnav::drivers {

engine::Result<engine::RingCalibration> CalibrateRingImage(
    const std::string& image_path, const std::string& preview_path) {
  const cv::Mat image = cv::imread(image_path, cv::IMREAD_COLOR);
  if (image.empty()) return engine::NotFound("cannot read image " + image_path);
  engine::Result<engine::RingCalibration> ring =
      engine::EstimateRingCalibration(image);
  if (!ring) return ring.error();
  if (preview_path.empty()) return ring;

  // The image with the rim circles, at most kPreviewWidthPx wide.
  constexpr int kPreviewWidthPx = 1024;
  const double s =
      std::min(1.0, static_cast<double>(kPreviewWidthPx) / image.cols);
  cv::Mat shown;
  cv::resize(image, shown, cv::Size(), s, s,
             s < 1.0 ? cv::INTER_AREA : cv::INTER_LINEAR);
  // Continuous coordinates -> OpenCV's, in 1/16 px (cv::circle's shift 4).
  const auto fixed = [&](double v) {
    return static_cast<int>(std::lround((v * s - 0.5) * 16.0));
  };
  const cv::Point centre(fixed(ring->centre_x_px), fixed(ring->centre_y_px));
  const int thickness =
      std::max(1, static_cast<int>(std::lround(2.0 * shown.cols / 800.0)));
  cv::circle(shown, centre,
             static_cast<int>(std::lround(ring->outer_radius_px * s * 16.0)),
             cv::Scalar(0, 255, 0), thickness, cv::LINE_AA, 4);
  cv::circle(shown, centre,
             static_cast<int>(std::lround(ring->inner_radius_px * s * 16.0)),
             cv::Scalar(0, 0, 255), thickness, cv::LINE_AA, 4);
  cv::drawMarker(shown, cv::Point(centre.x / 16, centre.y / 16),
                 cv::Scalar(0, 255, 255), cv::MARKER_CROSS, 20, thickness);
  // The unwarped panorama core below, as wide as the image.
  engine::FrontEndOptions options;
  options.ring = *ring;
  engine::Result<engine::VisionFrontEnd> front_end =
      engine::VisionFrontEnd::Create(options);
  if (!front_end) return front_end.error();
  if (engine::Status st = front_end->Unwarp(image); !st) return st.error();
  const engine::Panorama& p = front_end->panorama();
  cv::Mat core = front_end->panorama_image()(
      cv::Rect(p.options().overlap_px, 0, p.core_width_px(), p.height_px()));
  cv::Mat panorama;
  const double ps = static_cast<double>(shown.cols) / core.cols;
  cv::resize(core, panorama, cv::Size(), ps, ps, cv::INTER_LINEAR);
  cv::cvtColor(panorama, panorama, cv::COLOR_GRAY2BGR);
  cv::Mat preview;
  cv::vconcat(shown, panorama, preview);
  try {
    if (!cv::imwrite(preview_path, preview)) {
      return engine::Internal("cannot write preview " + preview_path);
    }
  } catch (const cv::Exception& e) {
    return engine::Internal("cannot write preview " + preview_path + ": " +
                            e.what());
  }
  return ring;
}

engine::Result<ImagePairEstimate> EstimateImagePair(
    const ImagePairOptions& options) {
  const cv::Mat reference =
      cv::imread(options.reference_path, cv::IMREAD_GRAYSCALE);
  if (reference.empty()) {
    return engine::NotFound("cannot read image " + options.reference_path);
  }
  const cv::Mat current =
      cv::imread(options.current_path, cv::IMREAD_GRAYSCALE);
  if (current.empty()) {
    return engine::NotFound("cannot read image " + options.current_path);
  }
  engine::FrontEndOptions front_end_options;
  front_end_options.features.target_count = options.target_features;
  if (!options.panorama_input) {
    engine::Result<engine::RingCalibration> ring =
        options.calibration_json.empty()
            ? engine::EstimateRingCalibration(reference)
            : engine::ParseRingCalibration(options.calibration_json);
    if (!ring) return ring.error();
    front_end_options.ring = *ring;
  }
  engine::Result<engine::VisionFrontEnd> front_end =
      engine::VisionFrontEnd::Create(front_end_options);
  if (!front_end) return front_end.error();
  engine::Result<engine::Observation> a =
      front_end->Process(reference, engine::Timestamp{});
  if (!a) return a.error();
  engine::Result<engine::Observation> b =
      front_end->Process(current, engine::Timestamp{});
  if (!b) return b.error();

  std::vector<engine::BearingMatch> matches;
  for (const engine::DescriptorMatch& m : engine::MatchLandmarks(
           a->landmarks, b->landmarks, engine::MatchOptions{})) {
    engine::BearingMatch match;
    match.bearing_in_reference =
        a->landmarks[m.reference_index].bearing_in_body;
    match.bearing_in_current = b->landmarks[m.current_index].bearing_in_body;
    matches.push_back(match);
  }
  engine::ZinfEstimator zinf(engine::ZinfEstimator::Options{}, /*seed=*/1);
  engine::Result<engine::ZinfEstimate> estimate = zinf.Estimate(matches);
  if (!estimate) return estimate.error();
  ImagePairEstimate out;
  out.estimate = std::move(estimate).value();
  out.reference_landmarks = static_cast<int>(a->landmarks.size());
  out.current_landmarks = static_cast<int>(b->landmarks.size());
  out.matches = static_cast<int>(matches.size());
  return out;
}

}  // namespace ltnav::drivers
