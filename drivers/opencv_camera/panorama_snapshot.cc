#include "drivers/opencv_camera/panorama_snapshot.h"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <mutex>
#include <utility>
#include <vector>

#include "drivers/opencv_camera/sim_renderer.h"

namespace ltnav::drivers {

struct PanoramaSnapshot::Impl {
  explicit Impl(SimRenderer r) : renderer(std::move(r)) {}
  std::mutex mutex;
  SimRenderer renderer;
  cv::Mat full;
};

PanoramaSnapshot::PanoramaSnapshot(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
PanoramaSnapshot::~PanoramaSnapshot() = default;

engine::Result<std::unique_ptr<PanoramaSnapshot>> PanoramaSnapshot::Create(
    const sim::World& world, const sim::OmniCameraOptions& camera) {
  engine::Result<SimRenderer> renderer =
      SimRenderer::Create(world, camera, SimRendererOptions{});
  if (!renderer) return renderer.error();
  return std::unique_ptr<PanoramaSnapshot>(
      new PanoramaSnapshot(std::make_unique<Impl>(std::move(*renderer))));
}

engine::Result<EncodedImage> PanoramaSnapshot::RenderJpeg(
    const PlanarPose& world_from_body, double t_s) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  const engine::Panorama& panorama = impl_->renderer.panorama();
  impl_->renderer.RenderPanorama(world_from_body, t_s, impl_->full);
  const cv::Mat core = impl_->full(cv::Rect(panorama.options().overlap_px, 0,
                                            panorama.core_width_px(),
                                            panorama.height_px()));
  std::vector<uchar> buffer;
  if (!cv::imencode(".jpg", core, buffer, {cv::IMWRITE_JPEG_QUALITY, 80})) {
    return engine::Internal("panorama snapshot: JPEG encoding failed");
  }
  EncodedImage image;
  image.content_type = "image/jpeg";
  image.bytes.assign(buffer.begin(), buffer.end());
  image.width_px = core.cols;
  image.height_px = core.rows;
  return image;
}

}  // namespace ltnav::drivers
