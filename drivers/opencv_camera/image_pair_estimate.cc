#include "drivers/opencv_camera/image_pair_estimate.h"

#include <opencv2/imgcodecs.hpp>

#include <utility>
#include <vector>

#include "engine/vision/front_end.h"
#include "engine/vision/matcher.h"
#include "engine/vision/ring_calibration.h"
#include "engine/vision/ring_estimator.h"
#include "engine/zinf/zinf_estimator.h"

namespace ltnav::drivers {

engine::Result<ImagePairEstimate> EstimateImagePair(
    const ImagePairOptions& options) {
  const cv::Mat reference = cv::imread(options.reference_path, cv::IMREAD_GRAYSCALE);
  if (reference.empty()) {
    return engine::NotFound("cannot read image " + options.reference_path);
  }
  const cv::Mat current = cv::imread(options.current_path, cv::IMREAD_GRAYSCALE);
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
  for (const engine::DescriptorMatch& m :
       engine::MatchLandmarks(a->landmarks, b->landmarks, engine::MatchOptions{})) {
    engine::BearingMatch match;
    match.bearing_in_reference = a->landmarks[m.reference_index].bearing_in_body;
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
