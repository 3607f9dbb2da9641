#pragma once

// Landmarks from a panorama (paper §V–VI): BRISK keypoints with the
// detection threshold adapted frame by frame to a target count, described by
// U-BRISK (the upright, rotation-variant BRISK: on a panorama "up" is known,
// so orientation would only cost time and distinctiveness) or, on request,
// OpenCV's oriented BRISK. Both stages run on the 360° core wrapped around
// the seam, so keypoints at the seam are found and described like any
// other; keypoints in the overlap margins are dropped (their twins in the
// core are kept). Pixel -> bearing through the Panorama.

#include <memory>
#include <opencv2/core.hpp>
#include <vector>

#include "engine/common/observation.h"
#include "engine/common/result.h"
#include "engine/geometry/panorama.h"

namespace ltnav::engine {

struct FeatureOptions {
  int target_count = 500;      // paper §VI: about 400 indoors, 500 outdoors
  int initial_threshold = 30;  // BRISK's AGAST threshold, grey levels
  int min_threshold = 4;
  int max_threshold = 150;
  // Keep at most this many times target_count keypoints (strongest first),
  // so a frame that suddenly has many corners costs no more to describe.
  double max_count_factor = 1.25;
  int octaves = 0;      // BRISK scale octaves (0: one scale)
  bool upright = true;  // U-BRISK; false: OpenCV's oriented BRISK

  // Names the field, the value and the rule.
  Status Validate() const;
};

struct PanoramaFeature {
  PanoramaPixel pixel;    // continuous, pixel centres at +0.5
  double size_px = 0.0;   // keypoint diameter
  double response = 0.0;  // detector score
  Descriptor descriptor;  // filled by Describe()
};

// Thread-compatible; one instance per camera (it keeps the adaptive
// threshold).
class FeatureExtractor {
 public:
  static Result<FeatureExtractor> Create(const FeatureOptions& options,
                                         const Panorama& panorama);
  ~FeatureExtractor();
  FeatureExtractor(FeatureExtractor&&) noexcept;
  FeatureExtractor& operator=(FeatureExtractor&&) noexcept;

  // Stage 1: keypoints of a grey panorama of the panorama's size (checked),
  // core only, strongest first, at most max_count_factor · target_count.
  // Then moves the threshold towards the target count for the next frame.
  std::vector<PanoramaFeature> Detect(const cv::Mat& panorama_image);

  // Stage 2: fills the descriptors; drops features whose pattern would leave
  // the image (none in the core for the default overlap and sizes).
  void Describe(const cv::Mat& panorama_image,
                std::vector<PanoramaFeature>& features);

  // Pixel -> bearing in the body frame; descriptor -> landmark.
  std::vector<LandmarkObservation> ToLandmarks(
      const std::vector<PanoramaFeature>& features) const;

  int threshold() const { return threshold_; }
  const FeatureOptions& options() const { return options_; }

 private:
  struct Impl;
  FeatureExtractor(const FeatureOptions& options, const Panorama& panorama);

  FeatureOptions options_;
  Panorama panorama_;
  int threshold_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ltnav::engine
