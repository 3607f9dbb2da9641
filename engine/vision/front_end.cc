#include "engine/vision/front_end.h"

#include <utility>

#include "engine/common/check.h"

namespace ltnav::engine {

Result<VisionFrontEnd> VisionFrontEnd::Create(const FrontEndOptions& options) {
  Result<Panorama> panorama = Panorama::Create(options.panorama);
  if (!panorama) return panorama.error();
  Result<Unwarper> unwarper = options.ring
                                  ? Unwarper::ForRing(*options.ring, *panorama)
                                  : Unwarper::ForPanorama(*panorama);
  if (!unwarper) return unwarper.error();
  Result<FeatureExtractor> extractor =
      FeatureExtractor::Create(options.features, *panorama);
  if (!extractor) return extractor.error();
  return VisionFrontEnd(std::move(unwarper).value(),
                        std::move(extractor).value());
}

Status VisionFrontEnd::Unwarp(const cv::Mat& image) {
  features_.clear();
  return unwarper_.Unwarp(image, panorama_image_);
}

void VisionFrontEnd::Detect() {
  LTNAV_CHECK(!panorama_image_.empty()) << "Detect() before Unwarp()";
  features_ = extractor_.Detect(panorama_image_);
}

void VisionFrontEnd::Describe() {
  LTNAV_CHECK(!panorama_image_.empty()) << "Describe() before Unwarp()";
  extractor_.Describe(panorama_image_, features_);
}

Observation VisionFrontEnd::MakeObservation(Timestamp stamp) const {
  return Observation{stamp, extractor_.ToLandmarks(features_)};
}

Result<Observation> VisionFrontEnd::Process(const cv::Mat& image,
                                            Timestamp stamp) {
  if (Status s = Unwarp(image); !s) return s.error();
  Detect();
  Describe();
  return MakeObservation(stamp);
}

}  // namespace ltnav::engine
