#include "db/internal/map_codec.h"

#include <algorithm>
#include <bit>
#include <string>

namespace ltnav::db::internal {
namespace {

void PutU32(uint32_t v, uint8_t* out) {
  for (int i = 0; i < 4; ++i) out[i] = static_cast<uint8_t>(v >> (8 * i));
}
void PutU64(uint64_t v, uint8_t* out) {
  for (int i = 0; i < 8; ++i) out[i] = static_cast<uint8_t>(v >> (8 * i));
}
uint32_t GetU32(const uint8_t* in) {
  uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<uint32_t>(in[i]) << (8 * i);
  return v;
}
uint64_t GetU64(const uint8_t* in) {
  uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<uint64_t>(in[i]) << (8 * i);
  return v;
}

}  // namespace

PackedMap PackLandmarks(const engine::LtMapSnapshot& snapshot) {
  std::size_t landmark_count = 0;
  std::size_t track_count = 0;
  for (const auto& node : snapshot.nodes) {
    landmark_count += node.landmarks.size();
    track_count += node.track_ids.size();
  }
  PackedMap packed;
  packed.landmarks.resize(landmark_count * kPackedLandmarkBytes);
  packed.track_ids.resize(track_count * kPackedTrackIdBytes);
  uint8_t* l = packed.landmarks.data();
  uint8_t* t = packed.track_ids.data();
  for (const auto& node : snapshot.nodes) {
    for (const engine::Landmark& landmark : node.landmarks) {
      std::copy(landmark.descriptor.bytes.begin(),
                landmark.descriptor.bytes.end(), l);
      PutU32(std::bit_cast<uint32_t>(landmark.azimuth_rad), l + 64);
      PutU32(std::bit_cast<uint32_t>(landmark.elevation_rad), l + 68);
      l += kPackedLandmarkBytes;
    }
    for (uint64_t id : node.track_ids) {
      PutU64(id, t);
      t += kPackedTrackIdBytes;
    }
  }
  return packed;
}

engine::Status UnpackLandmarks(std::span<const NodeLayout> layout,
                               std::span<const uint8_t> landmarks,
                               std::span<const uint8_t> track_ids,
                               engine::LtMapSnapshot* out) {
  out->nodes.clear();
  out->nodes.reserve(layout.size());
  std::size_t l = 0;
  std::size_t t = 0;
  for (std::size_t i = 0; i < layout.size(); ++i) {
    const NodeLayout& n = layout[i];
    const auto count = static_cast<std::size_t>(n.landmark_count);
    if (n.landmark_count < 0 ||
        count > (landmarks.size() - l) / kPackedLandmarkBytes ||
        (n.has_track_ids &&
         count > (track_ids.size() - t) / kPackedTrackIdBytes)) {
      return engine::Internal("node " + std::to_string(i) + " needs " +
                              std::to_string(n.landmark_count) +
                              " landmarks past the end of the stored blob");
    }
    engine::LtMapSnapshot::NodeData node;
    node.parent = n.parent;
    node.landmarks.resize(count);
    for (engine::Landmark& landmark : node.landmarks) {
      const uint8_t* p = landmarks.data() + l;
      std::copy(p, p + 64, landmark.descriptor.bytes.begin());
      landmark.azimuth_rad = std::bit_cast<float>(GetU32(p + 64));
      landmark.elevation_rad = std::bit_cast<float>(GetU32(p + 68));
      l += kPackedLandmarkBytes;
    }
    if (n.has_track_ids) {
      node.track_ids.resize(count);
      for (uint64_t& id : node.track_ids) {
        id = GetU64(track_ids.data() + t);
        t += kPackedTrackIdBytes;
      }
    }
    out->nodes.push_back(std::move(node));
  }
  if (l != landmarks.size() || t != track_ids.size()) {
    return engine::Internal(
        "the stored blobs hold " + std::to_string(landmarks.size() - l) +
        " landmark bytes and " + std::to_string(track_ids.size() - t) +
        " track-id bytes more than the nodes name");
  }
  return engine::OkStatus();
}

}  // namespace ltnav::db::internal
