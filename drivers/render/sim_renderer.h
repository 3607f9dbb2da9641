#pragma once

// Images of the simulated world: what the catadioptric camera
// would see, so that the whole vision pipeline (unwarp, BRISK, matching,
// Z∞) runs in the simulator with ground truth.
//
// Scene: a floor and ceiling (sky) gradient; walls (planes inferred from the
// world's wall landmarks) and the obstacle prisms, flat-shaded per face;
// and every world landmark as a textured square patch on its surface
// (facing the camera when the landmark has no surface normal). Each patch's
// texture is a 4×4 grid of grey levels seeded by the world's seed and the
// landmark's id: deterministic, distinctive, with inner corners BRISK
// finds at the same place on the patch from frame to frame. A patch is
// drawn at the landmark's bearing, `patch_scale · size_m` a side, so it
// shrinks with distance (to at least `min_patch_px`), foreshortened by the
// surface's orientation. A patch is drawn where the OmniCameraModel finds
// the landmark visible (range, facing, line of sight through the obstacle
// prisms), per pixel behind nothing nearer (a depth buffer of the
// background surfaces, painter's order among patches).
//
// Panoramas follow engine::Panorama (column ↔ azimuth, 0.5°/px, the seam
// overlap copied as the unwarper does). Ring images follow
// engine::RingCalibration, exactly the model engine::Unwarper inverts: the
// ring pixel at radius ρ and image angle φ shows the bearing of elevation
// ElevationAtRadius(ρ) and azimuth s·(φ − forward_image_angle); the mirror
// disc lies on black, with the camera's dark reflection in its centre.

#include <cstdint>
#include <opencv2/core.hpp>
#include <vector>

#include "drivers/base.h"
#include "drivers/sim/omni_camera.h"
#include "drivers/sim/world.h"
#include "engine/common/result.h"
#include "engine/geometry/panorama.h"
#include "engine/vision/ring_calibration.h"

namespace ltnav::drivers {

struct SimRendererOptions {
  engine::Panorama::Options panorama;  // the rendered panoramas
  engine::RingCalibration ring;        // the rendered ring images
  // Ring images are resampled from a panorama this many times finer.
  int ring_supersample = 2;
  // A landmark's patch is this many times its size_m a side, and drawn at
  // least min_patch_px and at most max_patch_px wide.
  double patch_scale = 4.0;
  double min_patch_px = 7.0;
  double max_patch_px = 64.0;
  // Gaussian pixel noise, grey levels; drawn from the frame's seed.
  double noise_stddev = 0.0;
  // Optical blur, a Gaussian of this sigma in panorama pixels (0: none):
  // a corner's detector score then varies smoothly with sub-pixel motion.
  double blur_sigma_px = 0.8;

  // Names the field, the value and the rule.
  engine::Status Validate() const;
};

// Thread-compatible: Render*() are const but use scratch buffers; use one
// instance per thread. Holds `world` by reference: it must outlive the
// renderer.
class SimRenderer {
 public:
  // `camera` gives the camera height, range limits, the facing limit and
  // occlusion (its elevation band is replaced by the panorama's).
  static engine::Result<SimRenderer> Create(
      const sim::World& world, const sim::OmniCameraOptions& camera,
      const SimRendererOptions& options);

  // The panorama at `world_from_body` and simulated time `t_s` (moving
  // objects), 8-bit grey, panorama().width_px() × height_px() (with the
  // seam overlap). `frame_seed` seeds the pixel noise, when there is any.
  void RenderPanorama(const PlanarPose& world_from_body, double t_s,
                      cv::Mat& out, uint64_t frame_seed = 0) const;

  // The ring image, options().ring.image_width_px × image_height_px.
  void RenderRing(const PlanarPose& world_from_body, double t_s, cv::Mat& out,
                  uint64_t frame_seed = 0) const;

  const engine::Panorama& panorama() const { return panorama_; }
  const SimRendererOptions& options() const { return options_; }
  const sim::World& world() const { return *world_; }

  // The apparent side of landmark `id`'s patch, px, at `world_from_body`
  // (before the min/max clamp); for tests.
  double PatchSidePx(int32_t id, const PlanarPose& world_from_body,
                     double t_s) const;

 private:
  // A vertical face: a segment on the ground plane from z_min to z_max.
  struct Face {
    Eigen::Vector2d a_m, b_m;
    double z_min_m = 0.0, z_max_m = 0.0;
    Eigen::Vector2d normal;  // horizontal unit normal
    double grey = 128.0;
  };
  // The landmark textures: 32, 16, 8 and 4 texels a side.
  struct Texture {
    std::vector<cv::Mat> levels;
  };
  // One core-width canvas and its geometry.
  struct Canvas {
    engine::Panorama panorama;
    std::vector<double> column_azimuth_rad;  // core columns
    std::vector<double> row_elevation_rad;
  };

  SimRenderer(const sim::World& world, const sim::OmniCameraOptions& camera,
              const SimRendererOptions& options, engine::Panorama panorama,
              engine::Panorama fine);

  static Canvas MakeCanvas(const engine::Panorama& panorama);
  void RenderCore(const Canvas& canvas, const PlanarPose& world_from_body,
                  double t_s, cv::Mat& core) const;
  void DrawPatch(const Canvas& canvas, int32_t id,
                 const Eigen::Vector3d& position_m,
                 const Eigen::Vector3d& camera_m,
                 const PlanarPose& world_from_body, cv::Mat& core) const;
  void AddNoise(cv::Mat& image, uint64_t frame_seed) const;
  // Blurs a core image by `sigma_px`, wrapping around the seam.
  void Blur(cv::Mat& core, double sigma_px) const;

  const sim::World* world_;
  SimRendererOptions options_;
  sim::OmniCameraModel model_;
  engine::Panorama panorama_;
  Canvas canvas_;
  Canvas fine_canvas_;  // for ring images
  std::vector<Face> faces_;
  std::vector<Texture> textures_;        // by landmark id
  cv::Mat ring_map_xy_, ring_map_frac_;  // ring pixel -> fine panorama
  cv::Mat ring_mask_;      // 0 outside the ring, 1 inside, 2 the dark centre
  mutable cv::Mat depth_;  // range of the background per core pixel, m
  mutable cv::Mat core_, fine_core_, fine_full_, wrapped_;
  mutable std::vector<std::pair<double, int32_t>> order_;
};

}  // namespace ltnav::drivers
