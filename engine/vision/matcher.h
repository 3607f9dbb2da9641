#pragma once

// Descriptor matching (paper §V-A: frame-to-frame tracking, and against the
// current viewframe while repeating). Brute-force Hamming distance with
// Lowe's ratio test and a mutual (cross) check. The cost is |reference| ×
// |current| and independent of the map's size: callers match against one
// frame or one viewframe, never the whole map. OpenCV-free.

#include <algorithm>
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
// tracks held from the previous frames. A track missed by the detector in a
// frame is held for up to `max_missed_frames` more frames and re-matched by
// descriptor, so one missed detection does not end it (the LT-map's upper
// levels need landmarks tracked across several viewframes, paper §III). The
// cost per frame is |held| × |current|: constant however long the run. A
// landmark matched to a held track keeps its id; the others start new
// tracks. Thread-compatible.
class FeatureTracker {
 public:
  // max_missed_frames 0: a track lives only while seen in every frame.
  explicit FeatureTracker(const MatchOptions& options,
                          int max_missed_frames = 0);

  struct Frame {
    std::vector<uint64_t> track_ids;  // one per landmark of the frame
    // Landmarks that continued a held track (seen before, maybe not in the
    // previous frame).
    std::vector<char> continued;
    // previous frame -> this frame: the continued tracks that were also
    // seen in the previous frame (indices into both frames' landmarks).
    std::vector<DescriptorMatch> matches;
  };
  Frame Track(const std::vector<LandmarkObservation>& landmarks);

  // Holds tracks known from elsewhere (a resumed teach: the last
  // viewframe's landmarks with their track ids), as if seen in a frame
  // before the next one but not in the previous one. Ids must be > 0 and
  // must not collide with the ids this tracker gives out: see
  // ReserveIdsThrough.
  void Hold(const std::vector<Descriptor>& descriptors,
            const std::vector<uint64_t>& track_ids);

  // New tracks get ids above `id` (ids used elsewhere stay unique).
  void ReserveIdsThrough(uint64_t id) { next_id_ = std::max(next_id_, id + 1); }

  // Tracks held for the next frame.
  size_t held_count() const { return held_.size(); }

 private:
  struct HeldTrack {
    Descriptor descriptor;  // the latest seen
    uint64_t id = 0;
    int missed = 0;           // frames since last seen
    int previous_index = -1;  // index in the previous frame when missed == 0
  };
  MatchOptions options_;
  int max_missed_frames_ = 0;
  std::vector<HeldTrack> held_;
  uint64_t next_id_ = 1;
};

}  // namespace ltnav::engine
