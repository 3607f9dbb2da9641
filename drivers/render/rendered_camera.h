#pragma once

// The simulator seen through the vision pipeline: a CameraSource
// that takes the simulator's frames like sim::SimCamera (same pose, time and
// stepping), but instead of the simulated feature front-end draws the
// image the catadioptric camera would see (SimRenderer) and runs the
// engine's vision front-end on it (unwarp, adaptive BRISK, U-BRISK, pixel
// -> bearing). Ground truth stays next to the frame, never in the
// Observation. OpenCV-free, so the server can build one.

#include <memory>

#include "drivers/camera.h"
#include "drivers/sim/sim_drivers.h"
#include "drivers/sim/simulator.h"
#include "engine/common/result.h"

namespace ltnav::drivers {

struct RenderedCameraOptions {
  // true: render 474×474 ring images and unwarp them (the real camera's
  // path); false: render the panorama directly (faster).
  bool ring = true;
  int target_features = 500;
  double noise_stddev = 1.0;  // grey levels of pixel noise
  double patch_scale = 4.0;   // SimRendererOptions::patch_scale
};

// Robot-loop only. Holds `simulator` (and `pacer`, may be null) by
// reference; both must outlive the camera.
class RenderedCamera final : public CameraSource {
 public:
  // Fails with the renderer's or the front-end's option errors.
  static engine::Result<std::unique_ptr<RenderedCamera>> Create(
      sim::Simulator& simulator, const RenderedCameraOptions& options,
      sim::Pacer* pacer = nullptr);
  ~RenderedCamera() override;

  // Advances the simulation to the next frame, renders it and runs the
  // front-end. When that frame is more than `timeout` away, advances by
  // `timeout` and returns kDeadlineExceeded.
  engine::Result<engine::Observation> Next(engine::Duration timeout) override;
  double rate_hz() const override;

  // The true pose of the last frame returned (its `landmarks` are empty:
  // rendered features are not labelled).
  const sim::FrameTruth& last_truth() const { return truth_; }
  int frames() const { return frames_; }

 private:
  struct Impl;
  RenderedCamera(sim::Simulator& simulator, sim::Pacer* pacer,
                 std::unique_ptr<Impl> impl);

  sim::Simulator& simulator_;
  sim::Pacer* pacer_;
  std::unique_ptr<Impl> impl_;
  sim::FrameTruth truth_;
  int frames_ = 0;
};

}  // namespace ltnav::drivers
