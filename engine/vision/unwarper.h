#pragma once

// Catadioptric ring image -> panorama (paper §VI: 474×474 rings unwarped to
// 720×172 at 0.5°/px, with a small overlap at the seam). The remap table is
// computed once; each frame is one cv::remap with fixed-point maps. Images
// that are already panoramas pass through (the overlap is added when only
// the 360° core is given; a panorama of another size, taken to span 360° and
// the panorama's elevation range, is resampled to it).
//
// Any ring size: the panorama's angular resolution fixes how many samples
// the ring gets, so a ring of many pixels would be sampled sparsely and
// alias (every bilinear sample reads 4 of the k² pixels it stands for). The
// unwarper therefore picks one working resolution from the calibration: the
// ring's bounding box is first averaged over k × k blocks (an area filter,
// the integer-factor fast path of cv::resize INTER_AREA), with k the median
// distance, in image pixels, between neighbouring panorama samples on the
// ring (rounded down, at least 1: rings up to the paper's size are sampled
// as they are). Detection then sees the same angular scale at any camera
// resolution.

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
  // The area-averaging factor k of a ring image (1: sampled as it is).
  int working_factor() const { return working_factor_; }

 private:
  Unwarper(const Panorama& panorama, cv::Size input_size)
      : panorama_(panorama), input_size_(input_size) {}

  Panorama panorama_;
  cv::Size input_size_;
  cv::Mat map_xy_;    // CV_16SC2, empty for panorama input
  cv::Mat map_frac_;  // CV_16UC1 interpolation table
  int working_factor_ = 1;
  cv::Rect working_roi_;   // of the input, a multiple of k on each side
  mutable cv::Mat grey_;   // scratch for BGR input (not thread-safe)
  mutable cv::Mat small_;  // the k × k averaged ROI (not thread-safe)
};

}  // namespace ltnav::engine
