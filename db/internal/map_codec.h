#pragma once

// The packed landmark format of the landmark_blobs table (migration 2): per
// landmark the 64 descriptor bytes, then azimuth and elevation as
// little-endian IEEE float32 (72 bytes, the payload itself); track ids as
// little-endian uint64. Nodes follow in index order.

#include <cstdint>
#include <span>
#include <vector>

#include "engine/common/result.h"
#include "engine/ltmap/lt_map.h"

namespace ltnav::db::internal {

inline constexpr std::size_t kPackedLandmarkBytes = 72;
inline constexpr std::size_t kPackedTrackIdBytes = 8;

struct PackedMap {
  std::vector<uint8_t> landmarks;
  std::vector<uint8_t> track_ids;
};

// One row of the nodes table.
struct NodeLayout {
  int32_t parent = -1;
  int64_t landmark_count = 0;
  bool has_track_ids = false;
};

PackedMap PackLandmarks(const engine::LtMapSnapshot& snapshot);

// Fills out->nodes from the layout and the two blobs. Fails, naming the
// node, when the blobs are shorter or longer than the layout says.
engine::Status UnpackLandmarks(std::span<const NodeLayout> layout,
                               std::span<const uint8_t> landmarks,
                               std::span<const uint8_t> track_ids,
                               engine::LtMapSnapshot* out);

}  // namespace ltnav::db::internal
