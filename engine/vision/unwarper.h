#pragma once

// Catadioptric ring image -> panorama (paper §VI: 474×474 rings unwarped to
// 720×172 at 0.5°/px, with a small overlap at the seam). The remap table is
// computed once; each frame is one cv::remap with fixed-point maps. Images
// that are already panoramas pass through (the overlap is added when only
// the 360° core is given).

#include <opencv2/core.hpp>

#include "engine/common/result.h"
#include "engine/geometry/panorama.h"
#include "engine/vision/ring_calibration.h"

namespace ltnav::engine {

// Thread-compatible: use one instance per thread (it keeps a scratch image
// for BGR input).
class Unwarper {
 public:
  // Ring input. Validates the calibration; panorama rows whose elevation the
  // ring does not see come out black.
  static Result<Unwarper> ForRing(const RingCalibration& calibration,
                                  const Panorama& panorama);
  // Panorama input: width_px() × height_px() images are copied,
  // core_width_px() × height_px() images get the seam overlap added.
  static Result<Unwarper> ForPanorama(const Panorama& panorama);

  // `image` is 8-bit grey or BGR of the configured size; `out` becomes the
  // 8-bit grey panorama, width_px() × height_px(). kInvalidArgument on a
  // wrong size or type. Reuses `out`'s buffer when it has the right shape.
  Status Unwarp(const cv::Mat& image, cv::Mat& out) const;

  const Panorama& panorama() const { return panorama_; }
  bool is_ring() const { return !map_xy_.empty(); }

 private:
  Unwarper(const Panorama& panorama, cv::Size input_size)
      : panorama_(panorama), input_size_(input_size) {}

  Panorama panorama_;
  cv::Size input_size_;
  cv::Mat map_xy_;    // CV_16SC2, empty for panorama input
  cv::Mat map_frac_;  // CV_16UC1 interpolation table
  mutable cv::Mat grey_;  // scratch for BGR input (not thread-safe)
};

}  // namespace ltnav::engine
