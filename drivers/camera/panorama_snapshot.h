#pragma once

// Panorama snapshots for the dashboard's Camera view (Fig. 5):
// the simulated world drawn by SimRenderer at a pose, cropped to the
// panorama's core (360°, no seam overlap; engine::Panorama's column ↔
// azimuth convention) and encoded as a JPEG. OpenCV stays behind this
// header (cmake/check_layering.sh): callers see bytes.

#include <memory>
#include <string>

#include "drivers/base.h"
#include "drivers/sim/omni_camera.h"
#include "drivers/sim/world.h"
#include "engine/common/result.h"

namespace ltnav::drivers {

struct EncodedImage {
  std::string content_type;  // "image/jpeg"
  std::string bytes;
  int width_px = 0;
  int height_px = 0;
};

// Thread-safe (one render at a time, under a mutex). Holds `world` by
// reference: it must outlive the snapshot.
class PanoramaSnapshot {
 public:
  // The default SimRendererOptions (0.5°/px, 720 × 172 core).
  static engine::Result<std::unique_ptr<PanoramaSnapshot>> Create(
      const sim::World& world, const sim::OmniCameraOptions& camera);
  ~PanoramaSnapshot();
  PanoramaSnapshot(const PanoramaSnapshot&) = delete;
  PanoramaSnapshot& operator=(const PanoramaSnapshot&) = delete;

  // The core panorama seen at `world_from_body`, simulated time `t_s`, as a
  // JPEG; kInternal if encoding fails.
  engine::Result<EncodedImage> RenderJpeg(const PlanarPose& world_from_body,
                                          double t_s) const;

 private:
  struct Impl;
  explicit PanoramaSnapshot(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace ltnav::drivers
