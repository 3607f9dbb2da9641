// Pruning of the LT-map (paper §V-A, Fig. 3; engine/README.md): remove the
// lowest level, shift the endpoints' landmarks up, merge viewframes that meet,
// merge away viewframes too short for homing, compress single-child chains.

#include <algorithm>
#include <cstddef>
#include <cstring>
#include <numeric>
#include <string>
#include <utility>

#include "engine/ltmap/internal/fold_viewframe.h"
#include "engine/ltmap/lt_map.h"

namespace ltnav::engine {
namespace {

uint64_t DescriptorKey(const Descriptor& d) {
  uint64_t key = 0;
  std::memcpy(&key, d.bytes.data(), sizeof(key));
  return key;
}

}  // namespace

bool LtMap::IsProtectedViewframe(int k) const {
  return k == 0 || (complete_ && k == viewframe_count() - 1);
}

std::vector<bool> LtMap::ProtectedEndNodes() const {
  std::vector<bool> out(nodes_.size(), false);
  for (int k = 0; k < viewframe_count(); ++k) {
    if (IsProtectedViewframe(k)) out[viewframes_[k].end_node] = true;
  }
  return out;
}

int64_t MapByteCost::Of(const MemoryUsage& usage) const {
  return fixed_bytes + landmark_bytes * usage.landmark_count +
         node_bytes * usage.node_count +
         viewframe_bytes * usage.viewframe_count;
}

Status MapByteCost::Validate() const {
  if (!(fixed_bytes >= 0 && node_bytes >= 0 && viewframe_bytes >= 0)) {
    return InvalidArgument(
        "fixed_bytes, node_bytes and viewframe_bytes must be >= 0, got " +
            std::to_string(fixed_bytes) + ", " + std::to_string(node_bytes) +
            ", " + std::to_string(viewframe_bytes),
        "/cost");
  }
  if (!(landmark_bytes > 0)) {
    return InvalidArgument(
        "landmark_bytes must be > 0, got " + std::to_string(landmark_bytes),
        "/cost/landmark_bytes");
  }
  return OkStatus();
}

int64_t LtMap::MinimumBytes() const { return MapByteCost{}.Of(MinimumUsage()); }

MemoryUsage LtMap::MinimumUsage() const {
  // The fixpoint of pruning: every level but the root removed, the root
  // holding its own landmarks and those shifted up from the protected
  // branches; all viewframes merged into the protected ones.
  MemoryUsage usage;
  usage.node_count = 1;
  if (viewframes_.empty()) {
    usage.landmark_count = static_cast<int64_t>(nodes_[0].landmarks.size());
    usage.landmark_bytes = NodeBytes(usage.landmark_count) - NodeBytes(0);
    usage.node_bytes = NodeBytes(0);
    return usage;
  }
  std::vector<bool> kept(nodes_.size(), false);
  kept[0] = true;
  for (int k = 0; k < viewframe_count(); ++k) {
    if (!IsProtectedViewframe(k)) continue;
    for (int32_t n = viewframes_[k].end_node; n >= 0; n = nodes_[n].parent) {
      kept[n] = true;
    }
  }
  // Copies of one landmark on both branches end up as one (AppendAll).
  std::vector<const Descriptor*> descriptors;
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    if (!kept[i]) continue;
    for (const Landmark& l : nodes_[i].landmarks) {
      descriptors.push_back(&l.descriptor);
    }
  }
  std::sort(descriptors.begin(), descriptors.end(),
            [](const Descriptor* a, const Descriptor* b) {
              return a->bytes < b->bytes;
            });
  const auto landmarks = static_cast<int64_t>(
      std::unique(descriptors.begin(), descriptors.end(),
                  [](const Descriptor* a, const Descriptor* b) {
                    return a->bytes == b->bytes;
                  }) -
      descriptors.begin());
  usage.landmark_count = landmarks;
  usage.landmark_bytes = NodeBytes(landmarks) - NodeBytes(0);
  usage.node_bytes = NodeBytes(0);
  usage.viewframe_count = complete_ && viewframe_count() >= 2 ? 2 : 1;
  usage.viewframe_bytes = usage.viewframe_count * ViewframeBytes();
  return usage;
}

Status LtMap::PruneLevels(int levels) {
  if (levels < 0 || (levels > 0 && levels >= height())) {
    return InvalidArgument(
        "levels must be in [0, " + std::to_string(std::max(0, height() - 1)) +
            "] for a map of height " + std::to_string(height()) + ", got " +
            std::to_string(levels),
        "/levels");
  }
  for (int i = 0; i < levels; ++i) PruneLowestLevel();
  return OkStatus();
}

Status LtMap::PruneToBudget(int64_t budget_bytes, PruneMode mode) {
  return PruneToBudget(budget_bytes, MapByteCost{}, mode);
}

Status LtMap::PruneToBudget(int64_t budget_bytes, const MapByteCost& cost,
                            PruneMode mode) {
  if (Status s = cost.Validate(); !s) return s;
  const int64_t minimum = cost.Of(MinimumUsage());
  if (budget_bytes < minimum) {
    return InvalidArgument(
        "budget_bytes " + std::to_string(budget_bytes) +
            " is below the minimum map size " + std::to_string(minimum) +
            " (the first and last viewframes keep their landmarks)",
        "/budget_bytes");
  }
  return PruneToBudgetUnchecked(budget_bytes, mode, cost);
}

Status LtMap::PruneToBudgetUnchecked(int64_t budget_bytes, PruneMode mode,
                                     const MapByteCost& cost) {
  // Every coefficient of `cost` is >= 0 and pruning only lowers the counts,
  // so a budget above cost.Of(MinimumUsage()) is reached above height 1.
  while (cost.Of(*this) > budget_bytes) {
    LTNAV_CHECK(height() > 1)
        << "map of " << cost.Of(*this) << " bytes at height 1 over budget "
        << budget_bytes << " above its minimum " << cost.Of(MinimumUsage());
    if (mode == PruneMode::kExact) {
      // Single nodes of the lowest level, least valuable (fewest landmarks:
      // least local detail lost) first, when the level holds more than the
      // excess; otherwise the whole level goes and the next one is tried.
      const int lowest = height() - 1;
      const std::vector<bool> protected_end = ProtectedEndNodes();
      std::vector<int32_t> candidates;
      for (int i = 1; i < node_count(); ++i) {
        if (nodes_[i].depth == lowest && !protected_end[i]) {
          candidates.push_back(i);
        }
      }
      std::stable_sort(
          candidates.begin(), candidates.end(), [this](int32_t a, int32_t b) {
            return nodes_[a].landmarks.size() < nodes_[b].landmarks.size();
          });
      const int64_t excess = cost.Of(*this) - budget_bytes;
      int64_t freed = 0;
      std::vector<bool> remove(nodes_.size(), false);
      for (int32_t n : candidates) {
        if (freed >= excess) break;
        freed += cost.node_bytes +
                 cost.landmark_bytes *
                     static_cast<int64_t>(nodes_[n].landmarks.size());
        remove[n] = true;
      }
      if (freed >= excess) {
        RemoveNodes(remove);
        PostPrune();
        continue;
      }
    }
    PruneLowestLevel();
  }
  return OkStatus();
}

void LtMap::PruneLowestLevel() {
  const int h = height();
  if (h <= 1) return;
  std::vector<bool> remove(nodes_.size(), false);
  for (std::size_t i = 1; i < nodes_.size(); ++i) {
    remove[i] = nodes_[i].depth == h - 1;
  }
  RemoveNodes(remove);
  PostPrune();
}

void LtMap::PostPrune() {
  EnforceHomingMinimum();
  CompressChains();
  MergeAdjacentViewframes();
}

void LtMap::RemoveNodes(const std::vector<bool>& remove) {
  const std::vector<bool> protected_end = ProtectedEndNodes();
  for (std::size_t i = nodes_.size(); i-- > 1;) {
    if (!remove[i]) continue;
    const int32_t parent = nodes_[i].parent;
    LTNAV_CHECK(!remove[parent]) << "node " << i << " removed with its parent";
    // Fig. 3: the endpoints keep their landmarks, N'₃ = N₃ ∪ N₄.
    if (!protected_end[i]) continue;
    std::vector<uint64_t> keys;
    keys.reserve(nodes_[i].landmarks.size());
    for (const Landmark& l : nodes_[i].landmarks) {
      keys.push_back(DescriptorKey(l.descriptor));
    }
    AppendAll(nodes_[i], nodes_[parent], /*skip_duplicates=*/true);
    (void)DropCopiesBelow(parent, std::move(keys), &remove);
  }
  for (Viewframe& v : viewframes_) {
    while (remove[v.end_node]) v.end_node = nodes_[v.end_node].parent;
  }
  Renumber(remove);
  MergeAdjacentViewframes();
}

int LtMap::DropCopiesBelow(int32_t node, std::vector<uint64_t> keys,
                           const std::vector<bool>* skip) {
  if (keys.empty()) return 0;
  int dropped = 0;
  std::sort(keys.begin(), keys.end());
  std::vector<const Descriptor*> held;
  held.reserve(nodes_[node].landmarks.size());
  for (const Landmark& l : nodes_[node].landmarks)
    held.push_back(&l.descriptor);
  const auto less = [](const Descriptor* a, const Descriptor* b) {
    return a->bytes < b->bytes;
  };
  std::sort(held.begin(), held.end(), less);
  const auto held_by_node = [&](const Descriptor& d) {
    return std::binary_search(held.begin(), held.end(), &d, less);
  };
  std::vector<bool> below(nodes_.size(), false);
  below[node] = true;
  for (std::size_t i = node + 1; i < nodes_.size(); ++i) {
    below[i] = below[nodes_[i].parent];
  }
  const auto drop = [&dropped](Node& n, const std::vector<bool>& copy) {
    const auto copies =
        static_cast<std::size_t>(std::count(copy.begin(), copy.end(), true));
    if (copies == 0) return;
    dropped += static_cast<int>(copies);
    std::vector<Landmark> landmarks;
    std::vector<uint64_t> ids;
    landmarks.reserve(n.landmarks.size() - copies);
    if (!n.track_ids.empty()) ids.reserve(n.landmarks.size() - copies);
    for (std::size_t j = 0; j < n.landmarks.size(); ++j) {
      if (copy[j]) continue;
      landmarks.push_back(n.landmarks[j]);
      if (!n.track_ids.empty()) ids.push_back(n.track_ids[j]);
    }
    n.landmarks.swap(landmarks);
    n.track_ids.swap(ids);
  };
  for (std::size_t i = node + 1; i < nodes_.size(); ++i) {
    if (!below[i] || (skip != nullptr && (*skip)[i])) continue;
    Node& n = nodes_[i];
    std::vector<bool> copy(n.landmarks.size(), false);
    for (std::size_t j = 0; j < n.landmarks.size(); ++j) {
      const Descriptor& d = n.landmarks[j].descriptor;
      copy[j] =
          std::binary_search(keys.begin(), keys.end(), DescriptorKey(d)) &&
          held_by_node(d);
    }
    drop(n, copy);
  }
  // In the node itself (last: `held` points into it): of two copies moved
  // in, the first one stays. Equal descriptors have equal keys, so only
  // the landmarks with a key in `keys` need comparing.
  Node& self = nodes_[node];
  std::vector<std::size_t> candidates;
  for (std::size_t j = 0; j < self.landmarks.size(); ++j) {
    if (std::binary_search(keys.begin(), keys.end(),
                           DescriptorKey(self.landmarks[j].descriptor))) {
      candidates.push_back(j);
    }
  }
  std::stable_sort(candidates.begin(), candidates.end(),
                   [&self](std::size_t a, std::size_t b) {
                     return self.landmarks[a].descriptor.bytes <
                            self.landmarks[b].descriptor.bytes;
                   });
  std::vector<bool> copy(self.landmarks.size(), false);
  for (std::size_t c = 1; c < candidates.size(); ++c) {
    copy[candidates[c]] = self.landmarks[candidates[c]].descriptor ==
                          self.landmarks[candidates[c - 1]].descriptor;
  }
  drop(self, copy);
  return dropped;
}

void LtMap::Renumber(const std::vector<bool>& removed) {
  LTNAV_CHECK(!removed[0]) << "the root is never removed";
  std::vector<int32_t> new_index(nodes_.size(), -1);
  std::vector<Node> kept;
  kept.reserve(nodes_.size());
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    if (removed[i]) continue;
    new_index[i] = static_cast<int32_t>(kept.size());
    kept.push_back(std::move(nodes_[i]));
  }
  for (std::size_t i = 1; i < kept.size(); ++i) {
    kept[i].parent = new_index[kept[i].parent];
    LTNAV_CHECK(kept[i].parent >= 0) << "a kept node lost its parent";
  }
  nodes_.swap(kept);
  for (Viewframe& v : viewframes_) {
    v.end_node = new_index[v.end_node];
    LTNAV_CHECK(v.end_node >= 0) << "a viewframe ends in a removed node";
  }
  RecomputeDepths();
}

// The start, the goal and the centroid of the rest as value pruning's
// merging on a snapshot treats them (internal/fold_viewframe.h).
void LtMap::MergeAdjacentViewframes() {
  internal::MergeViewframesSharingEndNode(viewframes_, complete_);
}

void LtMap::EnforceHomingMinimum() {
  const int64_t minimum = options_.min_homing_landmarks;
  if (minimum == 0) return;
  const auto is_below = [this](int32_t node, int32_t ancestor) {
    while (nodes_[node].depth > nodes_[ancestor].depth) {
      node = nodes_[node].parent;
    }
    return node == ancestor;
  };
  for (bool changed = true; changed;) {
    changed = false;
    const std::vector<int64_t> counts = BranchCounts();
    const std::vector<bool> protected_end = ProtectedEndNodes();
    std::vector<int> children(nodes_.size(), 0);
    for (std::size_t i = 1; i < nodes_.size(); ++i)
      ++children[nodes_[i].parent];
    std::vector<bool> remove(nodes_.size(), false);
    std::vector<bool> moving(viewframes_.size(), false);
    for (int k = 0; k < viewframe_count(); ++k) {
      const int32_t e = viewframes_[k].end_node;
      if (IsProtectedViewframe(k) || counts[e] >= minimum) continue;
      if (children[e] == 0) {
        // A short leaf branch: drop the leaf, the viewframe moves up.
        if (e != 0 && !protected_end[e]) {
          remove[e] = true;
          changed = true;
        }
        continue;
      }
      // It ends inside the tree: fold it into the neighbour below it.
      for (int neighbour : {k + 1, k - 1}) {
        if (neighbour < 0 || neighbour >= viewframe_count() ||
            moving[neighbour] || moving[k]) {
          continue;
        }
        const int32_t ne = viewframes_[neighbour].end_node;
        if (ne != e && is_below(ne, e)) {
          viewframes_[k].end_node = ne;
          moving[k] = true;
          changed = true;
        }
      }
    }
    if (!changed) break;
    RemoveNodes(remove);
  }
}

void LtMap::CompressChains() {
  const std::size_t n = nodes_.size();
  std::vector<int> children(n, 0), ending(n, 0);
  for (std::size_t i = 1; i < n; ++i) ++children[nodes_[i].parent];
  for (const Viewframe& v : viewframes_) ++ending[v.end_node];
  std::vector<bool> removed(n, false);
  std::vector<int32_t> absorbed_into(n, -1);
  // Children first: a chain p → c → g folds g into c, then c into p. The
  // root stays the anchor and never absorbs.
  for (std::size_t c = n; c-- > 1;) {
    const int32_t p = nodes_[c].parent;
    if (p == 0 || children[p] != 1 || ending[p] != 0) continue;
    AppendAll(nodes_[c], nodes_[p]);
    children[p] = children[c];
    ending[p] = ending[c];
    removed[c] = true;
    absorbed_into[c] = p;
  }
  const auto resolve = [&](int32_t node) {
    while (removed[node]) node = absorbed_into[node];
    return node;
  };
  for (std::size_t i = 1; i < n; ++i) {
    if (!removed[i]) nodes_[i].parent = resolve(nodes_[i].parent);
  }
  for (Viewframe& v : viewframes_) v.end_node = resolve(v.end_node);
  Renumber(removed);
}

Status LtMap::KeepLandmarks(const std::vector<std::vector<bool>>& keep) {
  if (keep.size() != nodes_.size()) {
    return InvalidArgument("keep has " + std::to_string(keep.size()) +
                               " nodes, the map " +
                               std::to_string(nodes_.size()),
                           "/keep");
  }
  for (std::size_t n = 0; n < nodes_.size(); ++n) {
    if (keep[n].size() != nodes_[n].landmarks.size()) {
      return InvalidArgument(
          "keep[" + std::to_string(n) + "] has " +
              std::to_string(keep[n].size()) + " flags, node " +
              std::to_string(n) + " holds " +
              std::to_string(nodes_[n].landmarks.size()) + " landmarks",
          "/keep/" + std::to_string(n));
    }
  }
  for (std::size_t n = 0; n < nodes_.size(); ++n) {
    Node& node = nodes_[n];
    const auto kept = static_cast<std::size_t>(
        std::count(keep[n].begin(), keep[n].end(), true));
    if (kept == node.landmarks.size()) continue;
    std::vector<Landmark> landmarks;
    std::vector<uint64_t> ids;
    landmarks.reserve(kept);  // capacity == size: exact accounting
    if (!node.track_ids.empty()) ids.reserve(kept);
    for (std::size_t i = 0; i < node.landmarks.size(); ++i) {
      if (!keep[n][i]) continue;
      landmarks.push_back(node.landmarks[i]);
      if (!node.track_ids.empty()) ids.push_back(node.track_ids[i]);
    }
    node.landmarks.swap(landmarks);
    node.track_ids.swap(ids);
  }
  return OkStatus();
}

std::vector<LtMap::PrunePreviewRow> LtMap::PreviewPrune() const {
  std::vector<PrunePreviewRow> rows;
  LtMap trimmed = *this;
  const int64_t full_bytes = Memory().total_bytes();
  for (int trim = 0;; ++trim) {
    PrunePreviewRow row;
    row.trim = trim;
    row.height = trimmed.height();
    const MemoryUsage usage = trimmed.Memory();
    row.viewframe_count = usage.viewframe_count;
    row.landmark_count = usage.landmark_count;
    row.bytes = usage.total_bytes();
    row.memory_percent = full_bytes > 0
                             ? 100.0 * static_cast<double>(row.bytes) /
                                   static_cast<double>(full_bytes)
                             : 0.0;
    row.min_viewframe_landmarks = 0;
    for (int k = 0; k < trimmed.viewframe_count(); ++k) {
      const int64_t c = trimmed.ViewframeLandmarkCount(k);
      row.min_viewframe_landmarks =
          k == 0 ? c : std::min(row.min_viewframe_landmarks, c);
    }
    rows.push_back(row);
    if (trimmed.height() <= 1) break;
    trimmed.PruneLowestLevel();
  }
  return rows;
}

}  // namespace ltnav::engine
