#pragma once

// Small LT-maps by hand for tests: landmarks named by an integer id (kept in
// the descriptor's first four bytes, with a distinct bearing per id), trees
// written as node lists, and the checks every LT-map test runs after every
// operation.

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <set>
#include <vector>

#include "engine/common/angles.h"
#include "engine/ltmap/lt_map.h"

namespace ltnav::test {

using engine::Bearing;
using engine::Descriptor;
using engine::Landmark;
using engine::LtMap;
using engine::LtMapSnapshot;
using engine::TrackedLandmark;

inline Descriptor DescriptorFor(int32_t id) {
  Descriptor d;
  std::memcpy(d.bytes.data(), &id, sizeof(id));
  // Spread the rest so unrelated ids are far apart in Hamming distance.
  uint32_t x = static_cast<uint32_t>(id) * 2654435761u + 12345u;
  for (std::size_t i = sizeof(id); i < d.bytes.size(); ++i) {
    x ^= x << 13;
    x ^= x >> 17;
    x ^= x << 5;
    d.bytes[i] = static_cast<uint8_t>(x);
  }
  return d;
}

inline int32_t IdOf(const Landmark& l) {
  int32_t id = 0;
  std::memcpy(&id, l.descriptor.bytes.data(), sizeof(id));
  return id;
}

// A distinct direction per id (golden-angle spiral, away from the poles).
inline Bearing BearingFor(int32_t id) {
  const double azimuth = engine::WrapToPi(2.399963 * id);
  const double elevation = 0.6 * std::sin(0.37 * id);
  return engine::BearingFromAzEl(azimuth, elevation);
}

inline Landmark LandmarkFor(int32_t id) {
  return engine::MakeLandmark(DescriptorFor(id), BearingFor(id));
}

// Tracked landmarks with ids [first, first + count); track id = id.
inline std::vector<TrackedLandmark> Tracked(int32_t first, int32_t count) {
  std::vector<TrackedLandmark> out;
  for (int32_t id = first; id < first + count; ++id) {
    out.push_back(
        {static_cast<uint64_t>(id), DescriptorFor(id), BearingFor(id)});
  }
  return out;
}

inline std::vector<TrackedLandmark> Concat(
    std::initializer_list<std::vector<TrackedLandmark>> parts) {
  std::vector<TrackedLandmark> out;
  for (const auto& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

struct NodeSpec {
  int32_t parent;
  int32_t first_id;  // landmarks first_id .. first_id + count - 1
  int32_t count;
};

// A map from a node list (node 0 is the root) and viewframe end nodes; the
// viewframe k sits at (k, 0, 0) m.
inline LtMap BuildMap(const std::vector<NodeSpec>& nodes,
                      const std::vector<int32_t>& viewframe_ends,
                      bool complete = true, LtMap::Options options = {}) {
  LtMapSnapshot s;
  s.options = options;
  s.complete = complete;
  for (const NodeSpec& n : nodes) {
    LtMapSnapshot::NodeData data;
    data.parent = n.parent;
    for (int32_t id = n.first_id; id < n.first_id + n.count; ++id) {
      data.landmarks.push_back(LandmarkFor(id));
    }
    s.nodes.push_back(data);
  }
  for (std::size_t k = 0; k < viewframe_ends.size(); ++k) {
    engine::Viewframe v;
    v.end_node = viewframe_ends[k];
    v.has_position = true;
    v.position_in_route = {static_cast<double>(k), 0.0, 0.0};
    s.viewframes.push_back(v);
  }
  engine::Result<LtMap> map = LtMap::FromSnapshot(s);
  EXPECT_TRUE(map.has_value()) << map.error().message;
  return std::move(map).value();
}

// The landmark ids of viewframe k's branch.
inline std::multiset<int32_t> ViewframeIds(const LtMap& map, int k) {
  std::vector<std::span<const Landmark>> spans;
  map.ViewframeLandmarks(k, &spans);
  std::multiset<int32_t> ids;
  for (const auto& span : spans) {
    for (const Landmark& l : span) ids.insert(IdOf(l));
  }
  return ids;
}

inline std::multiset<int32_t> IdRange(int32_t first, int32_t count) {
  std::multiset<int32_t> out;
  for (int32_t id = first; id < first + count; ++id) out.insert(id);
  return out;
}

inline std::multiset<int32_t> Union(
    std::initializer_list<std::multiset<int32_t>> parts) {
  std::multiset<int32_t> out;
  for (const auto& p : parts) out.insert(p.begin(), p.end());
  return out;
}

// Entries of all branches that repeat a landmark already on their branch
// (lost tracks store a landmark again until gap filling merges them).
inline int64_t BranchRepeats(const LtMap& map) {
  int64_t repeats = 0;
  for (int k = 0; k < map.viewframe_count(); ++k) {
    std::vector<std::span<const Landmark>> spans;
    map.ViewframeLandmarks(k, &spans);
    std::vector<int32_t> ids;
    for (const auto& span : spans) {
      for (const Landmark& l : span) ids.push_back(IdOf(l));
    }
    std::sort(ids.begin(), ids.end());
    repeats += static_cast<int64_t>(ids.size()) -
               (std::unique(ids.begin(), ids.end()) - ids.begin());
  }
  return repeats;
}

// The invariants of engine/README.md plus an independent recount of the bytes.
// `allow_repeats` for maps taught with lost tracks.
inline void ExpectValid(const LtMap& map, bool allow_repeats = false) {
  const engine::Status ok = map.CheckInvariants();
  ASSERT_TRUE(ok.has_value()) << ok.error().message << "\n"
                              << map.DebugString();
  int64_t landmarks = 0;
  int64_t bytes = 0;
  for (int n = 0; n < map.node_count(); ++n) {
    landmarks += static_cast<int64_t>(map.node_landmarks(n).size());
    bytes +=
        LtMap::NodeBytes(static_cast<int64_t>(map.node_landmarks(n).size()));
  }
  bytes += map.viewframe_count() * LtMap::ViewframeBytes();
  const engine::MemoryUsage usage = map.Memory();
  EXPECT_EQ(usage.landmark_count, landmarks);
  EXPECT_EQ(usage.landmark_bytes, landmarks * 72);
  EXPECT_EQ(usage.total_bytes(), bytes);
  EXPECT_EQ(usage.total_bytes(),
            usage.landmark_bytes + usage.node_bytes + usage.viewframe_bytes);
  // A viewframe's landmarks are exactly its branch's, each stored once.
  std::vector<int32_t> branch;
  for (int k = 0; k < map.viewframe_count(); ++k) {
    map.BranchNodes(k, &branch);
    ASSERT_FALSE(branch.empty());
    EXPECT_EQ(branch.front(), 0);
    EXPECT_EQ(branch.back(), map.viewframe(k).end_node);
    int64_t count = 0;
    for (std::size_t i = 0; i < branch.size(); ++i) {
      EXPECT_EQ(map.node_depth(branch[i]), static_cast<int>(i));
      count += static_cast<int64_t>(map.node_landmarks(branch[i]).size());
    }
    EXPECT_EQ(map.ViewframeLandmarkCount(k), count);
    std::vector<std::span<const Landmark>> spans;
    map.ViewframeLandmarks(k, &spans);
    std::vector<int32_t> ids;
    for (const auto& span : spans) {
      for (const Landmark& l : span) ids.push_back(IdOf(l));
    }
    EXPECT_EQ(static_cast<int64_t>(ids.size()), count);
    if (allow_repeats) continue;
    std::sort(ids.begin(), ids.end());
    EXPECT_TRUE(std::adjacent_find(ids.begin(), ids.end()) == ids.end())
        << "viewframe " << k << " holds a landmark twice";
  }
}

}  // namespace ltnav::test
