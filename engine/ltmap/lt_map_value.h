#pragma once

// What each stored landmark of an LT-map is worth to a repeat, pruning by
// that worth to a byte budget, and a prediction of how followable a
// (pruned) map is (engine/README.md, "Pruning by value").
//
// Level pruning (LtMap::PruneLevels) removes whole tree levels: coarse,
// and it removes the near landmarks of a viewframe together with the
// viewframe itself. Value pruning keeps every viewframe and thins the
// nodes instead, least valuable landmarks first, so that each viewframe
// keeps what the Repeater needs there:
//  - homing and arrival use the landmarks of the viewframe's own end node
//    (their bearings were measured there): a near landmark, whose bearing
//    changes from viewframe to viewframe, gives direction and a δ_t
//    gradient; a stored landmark that was stored again further on (the
//    teach re-stores a track whose bearing drifted) shows that parallax;
//  - the rotation uses the whole branch: a far landmark whose bearing stays
//    valid for every viewframe below its node, in as many azimuth sectors
//    as possible.
// Everything is measured from the map itself, so a stored route can be
// pruned and previewed without its teach.

#include <cstdint>
#include <vector>

#include "engine/common/result.h"
#include "engine/ltmap/lt_map.h"
#include "engine/ltmap/lt_map_types.h"

namespace ltnav::engine {

// The size of a map as a linear function of its counts: what a serializer
// writes, or the in-memory accounting (LtMap::Memory(), the default).
struct MapByteCost {
  int64_t fixed_bytes = 0;
  int64_t landmark_bytes = static_cast<int64_t>(sizeof(Landmark));
  int64_t node_bytes = LtMap::NodeBytes(0);
  int64_t viewframe_bytes = LtMap::ViewframeBytes();

  int64_t Of(const MemoryUsage& usage) const;
  int64_t Of(const LtMap& map) const { return Of(map.Memory()); }
  // Names the field and the rule: every figure >= 0, landmark_bytes > 0.
  Status Validate() const;
};

// Removes whole lowest levels (LtMap::PruneLevels) until cost.Of(map) <=
// budget_bytes. kInvalidArgument, map unchanged, when even the map cut to
// its root does not fit.
Status PruneLevelsToBudget(LtMap& map, int64_t budget_bytes,
                           const MapByteCost& cost = {});

struct ValueOptions {
  // Two stored landmarks whose descriptors are at most this many bits apart
  // and whose nodes lie on one branch are one physical landmark stored
  // twice (different landmarks are about 256 bits apart).
  int same_landmark_max_bits = 80;
  // A re-stored copy is looked for in the nodes of this many later
  // viewframes.
  int search_viewframes = 8;
  // Bearing change per viewframe at which a landmark counts as fully near
  // (its homing value saturates), rad.
  double near_parallax_rad_per_viewframe = 0.05;
  // Homing value of a landmark with no measured parallax (not seen stored
  // twice: far, or near and briefly seen), in [0, 1].
  double unknown_homing_value = 0.25;
  // Azimuth sectors over which the landmarks kept in a node are spread.
  int azimuth_sectors = 12;
  // Landmarks of its own end node every viewframe keeps (the Repeater
  // homes on its end node and adds upper nodes until it has its
  // min_translation_landmarks, 50: fewer here would pull in bearings
  // measured elsewhere), and landmarks every other node keeps (rotation).
  int homing_floor = 50;
  int rotation_floor = 10;

  Status Validate() const;
};

// The worth of one stored landmark; parallel to LtMap::node_landmarks.
struct LandmarkValue {
  // Angle to the other stored copy of the same landmark (stored again
  // further along the route, or stored before); NaN when none was found.
  double parallax_rad = 0.0;
  int parallax_viewframes = 0;  // viewframes between the two copies
  double homing = 0.0;          // [0, 1]: for the node's own viewframe
  // [0, 1]: share of the viewframes below its node for which its bearing is
  // still the stored one (1 when never stored again).
  double rotation = 0.0;
  double value = 0.0;  // what pruning ranks by, [0, 1]
};

struct MapValue {
  std::vector<std::vector<LandmarkValue>> nodes;  // [node][landmark]
  // The first viewframe whose branch ends at each node (-1: none).
  std::vector<int> owner;
};

MapValue MeasureValue(const LtMap& map, const ValueOptions& options = {});

// Thins the nodes of `map` until cost.Of(map) <= budget_bytes, keeping the
// most valuable landmarks in every node, spread over azimuth, and each
// node's floor (ValueOptions). The result is exact to one landmark:
// budget_bytes - cost.Of(map) < cost.landmark_bytes unless every landmark
// was kept. No node and no viewframe is removed, so the structure (and
// every viewframe) stays. When the floors do not fit, they shrink in
// proportion. kInvalidArgument, map unchanged, when the budget is below
// the map without any landmark, or for invalid options.
Status PruneByValue(LtMap& map, int64_t budget_bytes,
                    const MapByteCost& cost = {},
                    const ValueOptions& options = {});

}  // namespace ltnav::engine
