#pragma once

// The vision pipeline benchmark behind `ltnav bench vision`:
// images from a folder, preloaded and cropped to the paper's 474×474 ring,
// run through unwarp, detect, describe, frame-to-frame matching and Z∞, each
// stage timed with the given clock on the calling thread (one core).
// OpenCV-free, so the server can call it. Prints nothing.

#include <string>
#include <vector>

#include "drivers/clock.h"
#include "engine/common/result.h"

namespace ltnav::drivers {

struct VisionBenchOptions {
  std::string input_dir{};  // ring images (name order)
  // Instead of input_dir: a world file. Its first teach path is driven in
  // the simulator and each frame rendered as a 474×474 ring image
  // (SimRenderer, with its exact calibration), preloaded before timing.
  std::string render_world{};
  std::string calibration_json{};  // empty: estimated from the first image
  // Each ring image is cropped to its rim's square and resized to this many
  // pixels a side (0: used as is; ignored with a calibration).
  int ring_size_px = 474;
  int frames = 200;       // frames timed (images are cycled)
  int warmup_frames = 5;  // run first, not timed
  int target_features = 500;
  engine::Status Validate() const;
};

struct VisionStageTimes {
  double unwarp_ms = 0.0;
  double detect_ms = 0.0;
  double describe_ms = 0.0;
  double match_ms = 0.0;
  double zinf_ms = 0.0;
  double total_ms = 0.0;
};

struct VisionBenchReport {
  int frames = 0;
  int image_width_px = 0;  // as fed to the pipeline
  int image_height_px = 0;
  int panorama_width_px = 0;
  int panorama_height_px = 0;
  VisionStageTimes median;  // per stage, median over the timed frames
  double fps = 0.0;         // 1000 / median total_ms
  double median_features = 0.0;
  double median_matches = 0.0;
  double median_far_inliers = 0.0;
  int final_threshold = 0;
  int distinct_images = 0;        // loaded or rendered, cycled over the frames
  double median_render_ms = 0.0;  // render mode: per ring image (not in fps)
};

// kNotFound / kInvalidArgument for a bad folder, world or calibration,
// kFailedPrecondition when no ring can be estimated from the first image.
engine::Result<VisionBenchReport> RunVisionBench(
    const VisionBenchOptions& options, const Clock& clock);

}  // namespace ltnav::drivers
