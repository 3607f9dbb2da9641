#include "drivers/camera/panorama_snapshot.h"

#include <opencv2/core.hpp>
#include <utility>

#include "drivers/camera/jpeg.h"
#include "drivers/render/sim_renderer.h"
#include "engine/common/thread_annotations.h"

namespace ltnav::drivers {

struct PanoramaSnapshot::Impl {
  explicit Impl(SimRenderer r) : renderer(std::move(r)) {}
  // One render at a time: the renderer and its output image are reused.
  Mutex mutex;
  SimRenderer renderer LTNAV_GUARDED_BY(mutex);
  cv::Mat full LTNAV_GUARDED_BY(mutex);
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
  // Through a reference to the Impl, so the analysis can tell that the
  // mutex held is the one the panorama needs.
  Impl& impl = *impl_;
  MutexLock lock(impl.mutex);
  const engine::Panorama& panorama = impl.renderer.panorama();
  impl.renderer.RenderPanorama(world_from_body, t_s, impl.full);
  const cv::Mat core =
      impl.full(cv::Rect(panorama.options().overlap_px, 0,
                         panorama.core_width_px(), panorama.height_px()));
  return EncodeJpeg(core, "panorama snapshot");
}

}  // namespace ltnav::drivers
