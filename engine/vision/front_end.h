#pragma once

// The vision front-end: camera image -> engine Observation.
// Unwarp (ring -> panorama, or panorama pass-through), detect (adaptive
// BRISK), describe (U-BRISK), pixel -> bearing. The stages are callable one
// by one so a driver or benchmark can time them (the engine reads no
// clock); Process() runs them all.

#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "engine/common/observation.h"
#include "engine/common/result.h"
#include "engine/geometry/panorama.h"
#include "engine/vision/features.h"
#include "engine/vision/ring_calibration.h"
#include "engine/vision/unwarper.h"

namespace ltnav::engine {

struct FrontEndOptions {
  // nullopt: the input images are already panoramas.
  std::optional<RingCalibration> ring;
  Panorama::Options panorama;
  FeatureOptions features;
};

// Thread-compatible: one instance per camera; robot-loop only.
class VisionFrontEnd {
 public:
  // Validates all options.
  static Result<VisionFrontEnd> Create(const FrontEndOptions& options);

  // Stage 1. kInvalidArgument when the image does not fit the calibration.
  Status Unwarp(const cv::Mat& image);
  // Stage 2 and 3, on the last unwarped panorama.
  void Detect();
  void Describe();
  // The described features as landmarks in the body frame.
  Observation MakeObservation(Timestamp stamp) const;

  // All stages.
  Result<Observation> Process(const cv::Mat& image, Timestamp stamp);

  const cv::Mat& panorama_image() const { return panorama_image_; }
  const std::vector<PanoramaFeature>& features() const { return features_; }
  const Panorama& panorama() const { return unwarper_.panorama(); }
  const FeatureExtractor& extractor() const { return extractor_; }

 private:
  VisionFrontEnd(Unwarper unwarper, FeatureExtractor extractor)
      : unwarper_(std::move(unwarper)), extractor_(std::move(extractor)) {}

  Unwarper unwarper_;
  FeatureExtractor extractor_;
  cv::Mat panorama_image_;
  std::vector<PanoramaFeature> features_;
};

}  // namespace ltnav::engine
