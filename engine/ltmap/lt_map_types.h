#pragma once

// Plain data of the Landmark-Tree map (paper §III, engine/README.md):
// landmarks, viewframes and the byte accounting every caller (pruner, API,
// benchmarks) uses. Values only; the tree itself lives in
// engine/ltmap/lt_map.h.

#include <Eigen/Core>
#include <cstdint>

#include "engine/common/observation.h"
#include "engine/geometry/bearing.h"

namespace ltnav::engine {

// One stored landmark L = (d, φ): the 512-bit descriptor and the
// rotation-compensated azimuth and elevation (route frame) under which it was
// measured when it entered the map. 72 bytes, no padding.
struct Landmark {
  Descriptor descriptor;
  float azimuth_rad = 0.0f;
  float elevation_rad = 0.0f;

  Bearing bearing_in_route() const {
    return BearingFromAzEl(azimuth_rad, elevation_rad);
  }
  friend bool operator==(const Landmark&, const Landmark&) = default;
};
static_assert(sizeof(Landmark) == 72, "landmark payload must stay 72 bytes");

// A rotation-compensated bearing stored as the two floats of a Landmark.
Landmark MakeLandmark(const Descriptor& descriptor,
                      const Bearing& bearing_in_route);

// A landmark the teach front-end is tracking when a viewframe is triggered.
// `track_id` names one continuous track: the same id at two viewframes means
// the landmark was followed from one to the other without loss. 0 is
// reserved ("not tracked") and rejected.
struct TrackedLandmark {
  uint64_t track_id = 0;
  Descriptor descriptor;
  Bearing bearing_in_route = Bearing::UnitX();  // unit, rotation-compensated
};

// A viewframe (paper §III): the branch from the root to `end_node`; its
// landmarks are the union of that branch's nodes. `merged_count` is the
// number of taught viewframes it stands for (1 until pruning merges some);
// `position_in_route` is where it was recorded, when the caller knew it (the
// simulator does), and the centroid of the merged ones after a merge.
struct Viewframe {
  int32_t end_node = 0;
  int32_t merged_count = 1;
  bool has_position = false;
  Eigen::Vector3d position_in_route = Eigen::Vector3d::Zero();

  friend bool operator==(const Viewframe& a, const Viewframe& b) {
    return a.end_node == b.end_node && a.merged_count == b.merged_count &&
           a.has_position == b.has_position &&
           a.position_in_route == b.position_in_route;
  }
};

// Bytes held by a map, by kind. `total_bytes()` is what budgets compare with.
struct MemoryUsage {
  int64_t landmark_bytes = 0;   // payload: 72 per stored landmark
  int64_t node_bytes = 0;       // per-node bookkeeping
  int64_t viewframe_bytes = 0;  // per-viewframe bookkeeping
  int64_t landmark_count = 0;
  int64_t node_count = 0;
  int64_t viewframe_count = 0;

  int64_t total_bytes() const {
    return landmark_bytes + node_bytes + viewframe_bytes;
  }
};

}  // namespace ltnav::engine
