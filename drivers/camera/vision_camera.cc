#include "drivers/camera/vision_camera.h"

#include <opencv2/core.hpp>
#include <optional>
#include <utility>

#include "drivers/camera/image_source.h"
#include "drivers/camera/jpeg.h"
#include "engine/common/thread_annotations.h"
#include "engine/vision/front_end.h"
#include "engine/vision/ring_calibration.h"
#include "engine/vision/ring_estimator.h"

namespace ltnav::drivers {
namespace {

using engine::Result;

// Next() robot-loop only. Owns its image source; the front-end is built on
// the first frame when the ring is to be estimated from it. The last
// panorama core is kept for LatestPanoramaJpeg() on other threads.
class VisionCamera final : public VisionCameraSource {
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
      Result<engine::VisionFrontEnd> f =
          engine::VisionFrontEnd::Create(options_);
      if (!f) return f.error();
      front_end_.emplace(std::move(f).value());
    }
    Result<engine::Observation> observation =
        front_end_->Process(image->image, image->stamp);
    if (observation) KeepPanorama();
    return observation;
  }

  double rate_hz() const override { return source_->rate_hz(); }

  Result<EncodedImage> LatestPanoramaJpeg() const override {
    cv::Mat core;
    {
      MutexLock lock(latest_mutex_);
      if (latest_.empty()) return engine::Unavailable("no camera frame yet");
      core = latest_.clone();
    }
    return EncodeJpeg(core, "camera panorama");
  }

 private:
  std::unique_ptr<ImageSource> source_;
  engine::FrontEndOptions options_;
  bool estimate_ring_;
  std::optional<engine::VisionFrontEnd> front_end_;
  // The last panorama core: written into spare_ off the lock, then swapped
  // in (a reader only ever copies latest_, under the lock).
  cv::Mat spare_;
  mutable Mutex latest_mutex_;
  cv::Mat latest_ LTNAV_GUARDED_BY(latest_mutex_);

  // The core of the front-end's last unwarped panorama, without the seam
  // overlap (as PanoramaSnapshot crops the simulator's).
  void KeepPanorama() {
    const engine::Panorama& panorama = front_end_->panorama();
    front_end_
        ->panorama_image()(cv::Rect(panorama.options().overlap_px, 0,
                                    panorama.core_width_px(),
                                    panorama.height_px()))
        .copyTo(spare_);
    MutexLock lock(latest_mutex_);
    cv::swap(latest_, spare_);
  }
};

}  // namespace

Result<std::unique_ptr<VisionCameraSource>> OpenVisionCamera(
    const VisionCameraOptions& options, const Clock& clock) {
  engine::FrontEndOptions front_end;
  front_end.features.target_count = options.target_features;
  if (engine::Status s = front_end.features.Validate(); !s) return s.error();
  const bool estimate =
      !options.panorama_input && options.calibration_json.empty();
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
    Result<std::unique_ptr<ReplaySource>> r =
        ReplaySource::Open({.path = options.input,
                            .rate_hz = options.rate_hz,
                            .loop = options.loop,
                            .paced = options.paced},
                           clock);
    if (!r) return r.error();
    source = std::move(r).value();
  }
  return std::unique_ptr<VisionCameraSource>(
      new VisionCamera(std::move(source), std::move(front_end), estimate));
}

}  // namespace ltnav::drivers
