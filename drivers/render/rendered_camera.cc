#include "drivers/render/rendered_camera.h"

#include <opencv2/core.hpp>
#include <utility>

#include "drivers/render/sim_renderer.h"
#include "drivers/sim/random.h"
#include "engine/vision/front_end.h"

namespace ltnav::drivers {

struct RenderedCamera::Impl {
  SimRenderer renderer;
  engine::VisionFrontEnd front_end;
  bool ring;
  cv::Mat image;
  engine::Observation simulated;  // the simulator's own, discarded
};

RenderedCamera::RenderedCamera(sim::Simulator& simulator, sim::Pacer* pacer,
                               std::unique_ptr<Impl> impl)
    : simulator_(simulator), pacer_(pacer), impl_(std::move(impl)) {}

RenderedCamera::~RenderedCamera() = default;

engine::Result<std::unique_ptr<RenderedCamera>> RenderedCamera::Create(
    sim::Simulator& simulator, const RenderedCameraOptions& options,
    sim::Pacer* pacer) {
  SimRendererOptions render;
  render.noise_stddev = options.noise_stddev;
  render.patch_scale = options.patch_scale;
  engine::Result<SimRenderer> renderer = SimRenderer::Create(
      simulator.world(), simulator.options().camera, render);
  if (!renderer) return renderer.error();
  engine::FrontEndOptions front;
  front.panorama = render.panorama;
  front.features.target_count = options.target_features;
  if (options.ring) front.ring = render.ring;
  engine::Result<engine::VisionFrontEnd> front_end =
      engine::VisionFrontEnd::Create(front);
  if (!front_end) return front_end.error();
  auto impl = std::make_unique<Impl>(Impl{std::move(renderer).value(),
                                          std::move(front_end).value(),
                                          options.ring,
                                          {},
                                          {}});
  return std::unique_ptr<RenderedCamera>(
      new RenderedCamera(simulator, pacer, std::move(impl)));
}

double RenderedCamera::rate_hz() const {
  return simulator_.options().camera.rate_hz;
}

engine::Result<engine::Observation> RenderedCamera::Next(
    engine::Duration timeout) {
  if (engine::Status due = sim::AwaitFrame(simulator_, pacer_, timeout); !due) {
    return due.error();
  }
  simulator_.CaptureFrame(impl_->simulated, truth_);
  truth_.landmarks.clear();
  const double t_s = engine::ToSeconds(truth_.stamp.time_since_epoch());
  const uint64_t frame_seed =
      sim::Mix64(simulator_.seed()) ^ static_cast<uint64_t>(frames_);
  if (impl_->ring) {
    impl_->renderer.RenderRing(truth_.world_from_body, t_s, impl_->image,
                               frame_seed);
  } else {
    impl_->renderer.RenderPanorama(truth_.world_from_body, t_s, impl_->image,
                                   frame_seed);
  }
  ++frames_;
  engine::Result<engine::Observation> observation =
      impl_->front_end.Process(impl_->image, truth_.stamp);
  if (pacer_ != nullptr) pacer_->WaitUntil(truth_.stamp);
  return observation;
}

}  // namespace ltnav::drivers
