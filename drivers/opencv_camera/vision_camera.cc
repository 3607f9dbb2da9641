#include "drivers/opencv_camera/vision_camera.h"

#include <optional>
#include <utility>

#include "drivers/opencv_camera/image_source.h"
#include "engine/vision/front_end.h"
#include "engine/vision/ring_calibration.h"
#include "engine/vision/ring_estimator.h"

namespace ltnav::drivers {
namespace {

using engine::Result;

// Robot-loop only. Owns its image source; the front-end is built on the
// first frame when the ring is to be estimated from it.
class VisionCamera final : public CameraSource {
 public:
  VisionCamera(std::unique_ptr<ImageSource> source,
               engine::FrontEndOptions options, bool estimate_ring)
      : source_(std::move(source)),
        options_(std::move(options)),
        estimate_ring_(estimate_ring) {}

  Result<engine::Observation> Next(engine::Duration timeout) override {
    Result<CameraImage> image = source_->Grab(timeout);
    if (!image) return image.error();
    if (!front_end_) {
      if (estimate_ring_) {
        Result<engine::RingCalibration> ring =
            engine::EstimateRingCalibration(image->image);
        if (!ring) return ring.error();
        options_.ring = *ring;
      }
      Result<engine::VisionFrontEnd> f = engine::VisionFrontEnd::Create(options_);
      if (!f) return f.error();
      front_end_.emplace(std::move(f).value());
    }
    return front_end_->Process(image->image, image->stamp);
  }

  double rate_hz() const override { return source_->rate_hz(); }

 private:
  std::unique_ptr<ImageSource> source_;
  engine::FrontEndOptions options_;
  bool estimate_ring_;
  std::optional<engine::VisionFrontEnd> front_end_;
};

}  // namespace

Result<std::unique_ptr<CameraSource>> OpenVisionCamera(
    const VisionCameraOptions& options, const Clock& clock) {
  engine::FrontEndOptions front_end;
  front_end.features.target_count = options.target_features;
  if (engine::Status s = front_end.features.Validate(); !s) return s.error();
  const bool estimate = !options.panorama_input && options.calibration_json.empty();
  if (!options.panorama_input && !estimate) {
    Result<engine::RingCalibration> ring =
        engine::ParseRingCalibration(options.calibration_json);
    if (!ring) return ring.error();
    front_end.ring = *ring;
  }
  std::unique_ptr<ImageSource> source;
  if (options.capture) {
    Result<std::unique_ptr<CaptureSource>> c = CaptureSource::Create(
        {.device = options.input, .rate_hz = options.rate_hz}, clock);
    if (!c) return c.error();
    source = std::move(c).value();
  } else {
    Result<std::unique_ptr<ReplaySource>> r = ReplaySource::Open(
        {.path = options.input,
         .rate_hz = options.rate_hz,
         .loop = options.loop,
         .paced = options.paced},
        clock);
    if (!r) return r.error();
    source = std::move(r).value();
  }
  return std::unique_ptr<CameraSource>(
      new VisionCamera(std::move(source), std::move(front_end), estimate));
}

}  // namespace ltnav::drivers
