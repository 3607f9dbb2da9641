#include "drivers/camera/panorama_snapshot.h"

#include <mutex>
#include <opencv2/core.hpp>
#include <utility>

#include "drivers/camera/jpeg.h"
#include "drivers/render/sim_renderer.h"

namespace ltnav::drivers {

struct PanoramaSnapshot::Impl {
  explicit Impl(SimRenderer r) : renderer(std::move(r)) {}
  std::mutex mutex;
  SimRenderer renderer;
  cv::Mat full;
};

PanoramaSnapshot::PanoramaSnapshot(std::unique_ptr<Impl> impl)
    : impl_(std::move(impl)) {}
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
  const cv::Mat core =
      impl_->full(cv::Rect(panorama.options().overlap_px, 0,
                           panorama.core_width_px(), panorama.height_px()));
  return EncodeJpeg(core, "panorama snapshot");
}

}  // namespace ltnav::drivers
