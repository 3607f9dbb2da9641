#include "server/sim_rig.h"

namespace ltnav::server {

engine::Result<std::unique_ptr<SimRig>> SimRig::Create(
    const std::string& world, const std::vector<std::string>& search_dirs,
    const drivers::Clock& wall, uint64_t seed, double sim_speed,
    bool rendered) {
  engine::Result<std::string> file =
      drivers::sim::FindWorldFile(world, search_dirs);
  if (!file) return file.error();
  engine::Result<drivers::sim::World> loaded =
      drivers::sim::LoadWorldFile(*file);
  if (!loaded) return loaded.error();

  std::unique_ptr<SimRig> rig(new SimRig());
  rig->world_file_ = *file;
  rig->world_ = std::make_unique<drivers::sim::World>(std::move(*loaded));
  drivers::sim::SimulatorOptions options;
  if (engine::Status s = options.Validate(); !s) return s.error();
  rig->simulator_ =
      std::make_unique<drivers::sim::Simulator>(*rig->world_, options, seed);
  rig->pacer_ = std::make_unique<drivers::sim::Pacer>(
      wall, /*real_time_factor=*/sim_speed);
  rig->camera_ = std::make_unique<drivers::sim::SimCamera>(*rig->simulator_,
                                                           rig->pacer_.get());
  rig->base_ = std::make_unique<drivers::sim::SimBase>(*rig->simulator_);
  if (rendered) {
    auto camera = drivers::RenderedCamera::Create(
        *rig->simulator_, drivers::RenderedCameraOptions{}, rig->pacer_.get());
    if (!camera) return camera.error();
    rig->rendered_ = std::move(camera).value();
  }
  return rig;
}

std::optional<drivers::PlanarPose> SimRig::truth() const {
  return rendered_ ? rendered_->last_truth().world_from_body
                   : camera_->last_truth().world_from_body;
}

}  // namespace ltnav::server
