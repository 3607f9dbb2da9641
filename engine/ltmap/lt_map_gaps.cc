// Gap filling (paper §IV, engine/README.md): a far landmark stored in several
// nodes (a loop closure, a track lost for a while, or a copy made when its
// node was cut) is one landmark; it moves to the common ancestor of those
// nodes, so every viewframe in between holds it, and the copies go.

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <numeric>
#include <string>

#include "engine/common/angles.h"
#include "engine/common/validate.h"
#include "engine/ltmap/lt_map.h"

namespace ltnav::engine {
namespace {

struct Candidate {
  int32_t node;
  int32_t index;
  double azimuth_rad;  // may be shifted by 2π to cover the seam
  int32_t slot;        // union-find slot: the original, for a seam copy
};

int Find(std::vector<int>& parent, int i) {
  while (parent[i] != i) {
    parent[i] = parent[parent[i]];
    i = parent[i];
  }
  return i;
}

}  // namespace

Result<int> LtMap::FillGaps(const GapFillOptions& options) {
  if (Status s = FirstError({
          RequireAtLeast("top_levels", options.top_levels, 0),
          RequireInRange("max_hamming_bits", options.max_hamming_bits, 0, 512),
          RequireInRange("max_angle_rad", options.max_angle_rad,
                         ClosedOpen(0.0, kPi).Shown("0", "π")),
      });
      !s) {
    return s.error();
  }
  // Every stored landmark takes part, so the copies a far landmark left in
  // lower nodes go too; but a group needs a member in the upper levels.
  std::vector<Candidate> candidates;
  for (int n = 0; n < node_count(); ++n) {
    for (std::size_t i = 0; i < nodes_[n].landmarks.size(); ++i) {
      candidates.push_back({n, static_cast<int32_t>(i),
                            nodes_[n].landmarks[i].azimuth_rad,
                            static_cast<int32_t>(candidates.size())});
    }
  }
  const std::size_t unique = candidates.size();
  // Azimuth wraps at ±π: repeat the ones just above −π beyond +π.
  for (std::size_t i = 0; i < unique; ++i) {
    if (candidates[i].azimuth_rad < -kPi + options.max_angle_rad) {
      Candidate c = candidates[i];
      c.azimuth_rad += 2.0 * kPi;
      candidates.push_back(c);
    }
  }
  std::vector<std::size_t> order(candidates.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return candidates[a].azimuth_rad < candidates[b].azimuth_rad;
  });
  std::vector<int> parent(unique);
  std::iota(parent.begin(), parent.end(), 0);
  const double min_dot = std::cos(options.max_angle_rad);
  std::vector<Bearing> bearings(unique);
  std::vector<bool> upper(unique);
  for (std::size_t i = 0; i < unique; ++i) {
    const Candidate& c = candidates[i];
    bearings[i] = nodes_[c.node].landmarks[c.index].bearing_in_route();
    upper[i] = nodes_[c.node].depth <= options.top_levels;
  }
  for (std::size_t a = 0; a < order.size(); ++a) {
    const Candidate& ca = candidates[order[a]];
    const Landmark& la = nodes_[ca.node].landmarks[ca.index];
    for (std::size_t b = a + 1; b < order.size(); ++b) {
      const Candidate& cb = candidates[order[b]];
      if (cb.azimuth_rad - ca.azimuth_rad > options.max_angle_rad) break;
      if (cb.node == ca.node || !(upper[ca.slot] || upper[cb.slot])) continue;
      const Landmark& lb = nodes_[cb.node].landmarks[cb.index];
      if (bearings[ca.slot].dot(bearings[cb.slot]) < min_dot) continue;
      if (HammingDistance(la.descriptor, lb.descriptor) >
          options.max_hamming_bits) {
        continue;
      }
      parent[Find(parent, ca.slot)] = Find(parent, cb.slot);
    }
  }
  // Per group: the copy in the shallowest node moves to the common
  // ancestor of all the group's nodes; the others are deleted.
  std::vector<int> keeper(unique, -1), target(unique, -1), size(unique, 0);
  for (std::size_t i = 0; i < unique; ++i) {
    const int r = Find(parent, static_cast<int>(i));
    ++size[r];
    const int32_t node = candidates[i].node;
    target[r] = target[r] < 0 ? node : LowestCommonAncestor(target[r], node);
    if (keeper[r] < 0 ||
        nodes_[node].depth < nodes_[candidates[keeper[r]].node].depth) {
      keeper[r] = static_cast<int>(i);
    }
  }
  std::vector<LandmarkEdit> edits;
  int deleted = 0;
  for (std::size_t i = 0; i < unique; ++i) {
    const int r = Find(parent, static_cast<int>(i));
    if (size[r] < 2) continue;
    const Candidate& c = candidates[i];
    if (keeper[r] == static_cast<int>(i)) {
      if (c.node != target[r]) edits.push_back({c.node, c.index, target[r]});
      continue;
    }
    edits.push_back({c.node, c.index, -1});
    ++deleted;
  }
  int dropped = ApplyEditsAndDropCopies(edits);
  return deleted + dropped;
}

int LtMap::ApplyEditsAndDropCopies(const std::vector<LandmarkEdit>& edits) {
  // Copies stored below a moved landmark's new node (same descriptor, seen
  // from elsewhere) would share a branch with it: they go too.
  std::vector<std::vector<uint64_t>> moved_keys(nodes_.size());
  for (const LandmarkEdit& e : edits) {
    if (e.move_to < 0) continue;
    uint64_t key = 0;
    std::memcpy(&key, nodes_[e.node].landmarks[e.index].descriptor.bytes.data(),
                sizeof(key));
    moved_keys[e.move_to].push_back(key);
  }
  ApplyLandmarkEdits(edits);
  int dropped = 0;
  for (std::size_t n = 0; n < nodes_.size(); ++n) {
    if (moved_keys[n].empty()) continue;
    dropped +=
        DropCopiesBelow(static_cast<int32_t>(n), std::move(moved_keys[n]));
  }
  return dropped;
}

Status LtMap::MergeLandmarks(LandmarkRef keep, LandmarkRef duplicate) {
  for (const LandmarkRef& ref : {keep, duplicate}) {
    if (ref.node < 0 || ref.node >= node_count() || ref.index < 0 ||
        ref.index >= static_cast<int32_t>(nodes_[ref.node].landmarks.size())) {
      return InvalidArgument("landmark ref (node " + std::to_string(ref.node) +
                             ", index " + std::to_string(ref.index) +
                             ") names no stored landmark");
    }
  }
  if (keep.node == duplicate.node && keep.index == duplicate.index) {
    return InvalidArgument("keep and duplicate name the same landmark");
  }
  const int32_t target = LowestCommonAncestor(keep.node, duplicate.node);
  std::vector<LandmarkEdit> edits = {{duplicate.node, duplicate.index, -1}};
  if (keep.node != target) edits.push_back({keep.node, keep.index, target});
  (void)ApplyEditsAndDropCopies(edits);
  return OkStatus();
}

void LtMap::ApplyLandmarkEdits(const std::vector<LandmarkEdit>& edits) {
  if (edits.empty()) return;
  std::vector<std::vector<bool>> gone(nodes_.size());
  std::vector<Node> incoming(nodes_.size());  // landmarks (and ids) moving in
  for (const LandmarkEdit& e : edits) {
    std::vector<bool>& flags = gone[e.node];
    if (flags.empty()) flags.assign(nodes_[e.node].landmarks.size(), false);
    LTNAV_CHECK(!flags[e.index]) << "landmark edited twice";
    flags[e.index] = true;
    if (e.move_to < 0) continue;
    const Node& from = nodes_[e.node];
    Node& to = incoming[e.move_to];
    to.landmarks.push_back(from.landmarks[e.index]);
    to.track_ids.push_back(from.track_ids.empty() ? 0
                                                  : from.track_ids[e.index]);
  }
  for (std::size_t n = 0; n < nodes_.size(); ++n) {
    if (gone[n].empty() && incoming[n].landmarks.empty()) continue;
    Node& node = nodes_[n];
    const Node& in = incoming[n];
    const std::size_t removed = static_cast<std::size_t>(
        std::count(gone[n].begin(), gone[n].end(), true));
    const std::size_t size =
        node.landmarks.size() - removed + in.landmarks.size();
    const bool ids = !node.track_ids.empty() ||
                     std::any_of(in.track_ids.begin(), in.track_ids.end(),
                                 [](uint64_t id) { return id != 0; });
    std::vector<Landmark> landmarks;
    std::vector<uint64_t> track_ids;
    landmarks.reserve(size);
    if (ids) track_ids.reserve(size);
    for (std::size_t i = 0; i < node.landmarks.size(); ++i) {
      if (!gone[n].empty() && gone[n][i]) continue;
      landmarks.push_back(node.landmarks[i]);
      if (ids)
        track_ids.push_back(node.track_ids.empty() ? 0 : node.track_ids[i]);
    }
    landmarks.insert(landmarks.end(), in.landmarks.begin(), in.landmarks.end());
    if (ids) {
      track_ids.insert(track_ids.end(), in.track_ids.begin(),
                       in.track_ids.end());
    }
    node.landmarks.swap(landmarks);
    node.track_ids.swap(track_ids);
  }
}

}  // namespace ltnav::engine
