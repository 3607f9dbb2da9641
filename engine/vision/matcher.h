#pragma once

// Descriptor matching (paper §V-A: frame-to-frame tracking, and against the
// current viewframe while repeating). Brute-force Hamming distance with
// Lowe's ratio test and a mutual (cross) check. The cost is |reference| ×
// |current| and independent of the map's size: callers match against one
// frame or one viewframe, never the whole map. OpenCV-free.

#include <cstdint>
#include <vector>

#include "engine/common/observation.h"
#include "engine/common/result.h"

namespace ltnav::engine {

struct MatchOptions {
  int max_distance_bits = 90;  // of 512; larger distances never match
  double ratio = 0.8;          // best < ratio × second best (Lowe)
  bool mutual = true;          // the reference's best must be this current

  // Names the field, the value and the rule.
  Status Validate() const;
};

struct DescriptorMatch {
  int reference_index = 0;
  int current_index = 0;
  int distance_bits = 0;
};

// Matches, ordered by current_index. Each reference and each current
// descriptor appears in at most one match when `mutual` is set. Options are
// checked (a bug if invalid: validate at the edge).
std::vector<DescriptorMatch> MatchDescriptors(
    const std::vector<Descriptor>& reference,
    const std::vector<Descriptor>& current, const MatchOptions& options);

// Convenience for landmark sets.
std::vector<DescriptorMatch> MatchLandmarks(
    const std::vector<LandmarkObservation>& reference,
    const std::vector<LandmarkObservation>& current,
    const MatchOptions& options);

// Frame-to-frame tracking: each frame's landmarks are matched against the
// previous frame's only (constant memory and time per frame, however long
// the run). A landmark matched to the previous frame keeps its track id;
// the others start new tracks. Thread-compatible.
class FeatureTracker {
 public:
  explicit FeatureTracker(const MatchOptions& options);

  struct Frame {
    std::vector<uint64_t> track_ids;      // one per landmark of the frame
    std::vector<DescriptorMatch> matches; // previous -> this frame
  };
  Frame Track(const std::vector<LandmarkObservation>& landmarks);

  // Landmarks held from the previous frame (what the next frame is matched
  // against).
  size_t held_count() const { return previous_.size(); }

 private:
  MatchOptions options_;
  std::vector<Descriptor> previous_;
  std::vector<uint64_t> previous_ids_;
  uint64_t next_id_ = 1;
};

}  // namespace ltnav::engine
