#pragma once

// The simulated robot the server runs by default: a world, a simulator paced
// to the wall clock, and the camera and base drivers over it. Owns them all;
// the robot loop uses the camera and base by reference.

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "drivers/render/rendered_camera.h"
#include "drivers/sim/sim_drivers.h"
#include "drivers/sim/world.h"

namespace ltnav::server {

class SimRig {
 public:
  // Loads `world` (a name from `search_dirs` or a file) and builds the
  // simulator; errors name the world and the places tried. Simulated time
  // runs `sim_speed` times faster than `wall` (tests use > 1). With
  // `rendered` the camera draws the world and runs the vision pipeline on the
  // images (drivers::RenderedCamera) instead of simulating the features.
  static engine::Result<std::unique_ptr<SimRig>> Create(
      const std::string& world, const std::vector<std::string>& search_dirs,
      const drivers::Clock& wall, uint64_t seed, double sim_speed = 1.0,
      bool rendered = false);

  drivers::CameraSource& camera() {
    return rendered_ ? static_cast<drivers::CameraSource&>(*rendered_)
                     : *camera_;
  }
  drivers::RobotBase& base() { return *base_; }
  const std::string& world_file() const { return world_file_; }
  // The world and the camera model (immutable after Create: any thread).
  const drivers::sim::World& world() const { return *world_; }
  const drivers::sim::OmniCameraOptions& camera_options() const {
    return simulator_->options().camera;
  }
  // The true pose of the last frame (robot-loop thread only).
  std::optional<drivers::PlanarPose> truth() const;

 private:
  SimRig() = default;

  std::string world_file_;
  std::unique_ptr<drivers::sim::World> world_;
  std::unique_ptr<drivers::sim::Simulator> simulator_;
  std::unique_ptr<drivers::sim::Pacer> pacer_;
  std::unique_ptr<drivers::sim::SimCamera> camera_;
  std::unique_ptr<drivers::RenderedCamera> rendered_;  // null: camera_
  std::unique_ptr<drivers::sim::SimBase> base_;
};

}  // namespace ltnav::server
