#include "engine/ltmap/lt_map.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <utility>

#include "engine/common/validate.h"
#include "engine/ltmap/internal/fold_viewframe.h"

namespace ltnav::engine {
namespace {

constexpr double kUnitNormTol = 1e-6;

}  // namespace

void LtMap::MergeViewframeInto(const Viewframe& from, Viewframe& into) {
  internal::FoldViewframe(from, into);
}

Landmark MakeLandmark(const Descriptor& descriptor,
                      const Bearing& bearing_in_route) {
  const AzEl az_el = AzElFromBearing(bearing_in_route);
  return Landmark{descriptor, static_cast<float>(az_el.azimuth_rad),
                  static_cast<float>(az_el.elevation_rad)};
}

Status LtMap::Options::Validate() const {
  return FirstError({
      RequireInRange("alive_fraction", alive_fraction, Closed(0.0, 1.0)),
      RequireAtLeast("min_homing_landmarks", min_homing_landmarks, 0),
      Require(budget_bytes >= 0, "budget_bytes", ">= 0 (0: no budget)",
              budget_bytes),
  });
}

LtMap::LtMap(const Options& options) : options_(options) {
  nodes_.emplace_back();  // the root: the anchor every branch starts from
}

Result<LtMap> LtMap::Create(const Options& options) {
  if (Status valid = options.Validate(); !valid) return valid.error();
  return LtMap(options);
}

// ALIVE RULE (engine/README.md). When viewframe k is triggered, a node of the
// previous branch is alive when at least max(1, ⌈alive_fraction·|n|⌉) of its
// landmarks are still tracked and its parent is alive; the root always is.
// The new branch keeps every node down to the deepest alive one; the
// still-tracked landmarks of the cut nodes below it are stored again in the
// new node (rehome_tracked), with every landmark new since viewframe k−1.
//
// Why: measured on the synthetic route (`ltnav bench ltmap --quick`, 96
// viewframes, 3,000 world landmarks, medians over viewframes):
//   rule                                recall precision stored height
//   deepest alive, parent ignored, 0.75  1.000   0.616    2778    97
//   alive prefix, any tracked (0)        1.000   0.616    2778    97
//   alive prefix, 0.5                    1.000   0.709    6090    20
//   alive prefix, 0.67                   1.000   0.833    6989    16
//   alive prefix, 0.75 (default)         1.000   0.882    8414    15
//   alive prefix, 0.9                    1.000   0.950   16206     9
// A rule that ignores dead parents, or keeps a node alive on one tracked
// landmark, never cuts: the newest node is always alive, the tree is one
// chain and every branch drags all lost landmarks along (precision 0.62).
// Requiring a living parent makes cuts happen; the fraction then trades
// precision for copies of rehomed landmarks. 0.75 is the loosest rule that
// keeps median precision above 0.8 with margin, at 3.0 stored landmarks per
// world landmark (0.9 would need 5.8). Without rehoming (0.75: mean recall
// 0.931, 10878 stored) a cut landmark misses viewframe k and is stored anew
// at k+1, which costs recall and, at 0.75, does not even save memory.
Status LtMap::AddViewframe(std::span<const TrackedLandmark> tracked,
                           const std::optional<Eigen::Vector3d>& position) {
  if (complete_) {
    return FailedPrecondition(
        "teaching is finished; a complete map takes no more viewframes");
  }
  // (track id, index into `tracked`), sorted by id for look-ups.
  std::vector<std::pair<uint64_t, int32_t>> by_id;
  by_id.reserve(tracked.size());
  for (std::size_t i = 0; i < tracked.size(); ++i) {
    const std::string where = "/tracked/" + std::to_string(i);
    if (tracked[i].track_id == 0) {
      return InvalidArgument(
          "tracked[" + std::to_string(i) +
              "].track_id must be > 0 (0 means not tracked), got 0",
          where + "/track_id");
    }
    const double norm = tracked[i].bearing_in_route.norm();
    if (!(std::abs(norm - 1.0) <= kUnitNormTol)) {
      return InvalidArgument("tracked[" + std::to_string(i) +
                                 "].bearing_in_route must be a unit vector, "
                                 "got norm " +
                                 std::to_string(norm),
                             where + "/bearing_in_route");
    }
    by_id.emplace_back(tracked[i].track_id, static_cast<int32_t>(i));
  }
  std::sort(by_id.begin(), by_id.end());
  for (std::size_t i = 1; i < by_id.size(); ++i) {
    if (by_id[i].first == by_id[i - 1].first) {
      return InvalidArgument("track_id " + std::to_string(by_id[i].first) +
                             " appears twice; track ids must be unique");
    }
  }
  const auto find = [&by_id](uint64_t id) -> int32_t {
    const auto it = std::lower_bound(by_id.begin(), by_id.end(),
                                     std::make_pair(id, int32_t{-1}));
    return it != by_id.end() && it->first == id ? it->second : -1;
  };

  if (options_.budget_bytes > 0) {
    // Adding a later viewframe never changes the teach-time minimum (root
    // plus the first branch); the first one adds its landmarks to it.
    const int64_t minimum_after =
        viewframes_.empty()
            ? NodeBytes(static_cast<int64_t>(nodes_[0].landmarks.size() +
                                             tracked.size())) +
                  ViewframeBytes()
            : MinimumBytes();
    if (minimum_after > options_.budget_bytes) {
      return FailedPrecondition(
          "budget_bytes " + std::to_string(options_.budget_bytes) +
          " is below the minimum map size " + std::to_string(minimum_after) +
          " (the first viewframe's landmarks are always kept)");
    }
  }

  enum : char { kNew = 0, kKept = 1, kDropped = 2 };
  std::vector<char> fate(tracked.size(), kNew);
  int32_t parent = 0;
  if (!viewframes_.empty()) {
    std::vector<int32_t> branch;
    BranchNodes(viewframe_count() - 1, &branch);
    std::size_t deepest_alive = 0;  // the root is always alive
    for (std::size_t d = 1; d < branch.size(); ++d) {
      const Node& node = nodes_[branch[d]];
      int64_t still_tracked = 0;
      for (uint64_t id : node.track_ids) {
        if (id != 0 && find(id) >= 0) ++still_tracked;
      }
      const int64_t needed = std::max<int64_t>(
          1, static_cast<int64_t>(
                 std::ceil(options_.alive_fraction *
                           static_cast<double>(node.landmarks.size()))));
      if (still_tracked >= needed) {
        deepest_alive = d;
      } else if (options_.alive_needs_alive_parent) {
        break;  // a branch continues only through living nodes
      }
    }
    // The first branch keeps its ids: online pruning shifts its landmarks
    // up (Fig. 3), possibly onto the teach branch, where they must still be
    // recognised as tracked.
    std::vector<bool> on_first(nodes_.size(), false);
    for (int32_t n = viewframes_[0].end_node; n >= 0; n = nodes_[n].parent) {
      on_first[n] = true;
    }
    for (std::size_t d = 0; d < branch.size(); ++d) {
      Node& node = nodes_[branch[d]];
      const bool kept = d <= deepest_alive;
      for (uint64_t id : node.track_ids) {
        const int32_t i = id != 0 ? find(id) : -1;
        if (i < 0) continue;
        if (kept) {
          fate[i] = kKept;
        } else if (!options_.rehome_tracked) {
          fate[i] = kDropped;
        }
      }
      // A cut node leaves the teach branch for good: release its ids.
      if (!kept && !on_first[branch[d]]) {
        std::vector<uint64_t>().swap(node.track_ids);
      }
    }
    parent = branch[deepest_alive];
  }

  const auto new_count = static_cast<std::size_t>(
      std::count(fate.begin(), fate.end(), static_cast<char>(kNew)));
  Viewframe viewframe;
  viewframe.has_position = position.has_value();
  if (position) viewframe.position_in_route = *position;
  if (new_count == 0) {
    // Nothing new: the viewframe ends at the deepest alive node. If that is
    // the previous viewframe's end, both are one place (they merge).
    viewframe.end_node = parent;
    if (!viewframes_.empty() && viewframes_.back().end_node == parent) {
      MergeViewframeInto(viewframe, viewframes_.back());
    } else {
      viewframes_.push_back(viewframe);
    }
  } else {
    Node node;
    node.parent = parent;
    node.depth = nodes_[parent].depth + 1;
    node.landmarks.reserve(new_count);
    node.track_ids.reserve(new_count);
    for (std::size_t i = 0; i < tracked.size(); ++i) {
      if (fate[i] != kNew) continue;
      node.landmarks.push_back(
          MakeLandmark(tracked[i].descriptor, tracked[i].bearing_in_route));
      node.track_ids.push_back(tracked[i].track_id);
    }
    nodes_.push_back(std::move(node));
    viewframe.end_node = node_count() - 1;
    viewframes_.push_back(viewframe);
  }

  if (options_.budget_bytes > 0 &&
      Memory().total_bytes() > options_.budget_bytes) {
    // Checked above: the minimum fits, so this cannot fail.
    const Status pruned = PruneToBudgetUnchecked(
        options_.budget_bytes, PruneMode::kWholeLevels, MapByteCost{});
    LTNAV_CHECK(pruned.has_value()) << pruned.error().message;
  }
  return OkStatus();
}

void LtMap::FinishTeach() {
  complete_ = true;
  for (Node& node : nodes_) std::vector<uint64_t>().swap(node.track_ids);
}

int LtMap::height() const {
  if (viewframes_.empty() && nodes_[0].landmarks.empty()) return 0;
  int32_t max_depth = 0;
  for (const Node& node : nodes_) max_depth = std::max(max_depth, node.depth);
  return max_depth + 1;
}

const Viewframe& LtMap::viewframe(int k) const {
  LTNAV_CHECK(k >= 0 && k < viewframe_count()) << "viewframe " << k;
  return viewframes_[k];
}

int LtMap::node_parent(int node) const {
  LTNAV_CHECK(node >= 0 && node < node_count()) << "node " << node;
  return nodes_[node].parent;
}

int LtMap::node_depth(int node) const {
  LTNAV_CHECK(node >= 0 && node < node_count()) << "node " << node;
  return nodes_[node].depth;
}

std::span<const Landmark> LtMap::node_landmarks(int node) const {
  LTNAV_CHECK(node >= 0 && node < node_count()) << "node " << node;
  return nodes_[node].landmarks;
}

void LtMap::BranchNodes(int k, std::vector<int32_t>* out) const {
  out->clear();
  for (int32_t n = viewframe(k).end_node; n >= 0; n = nodes_[n].parent) {
    out->push_back(n);
  }
  std::reverse(out->begin(), out->end());
}

void LtMap::ViewframeLandmarks(
    int k, std::vector<std::span<const Landmark>>* out) const {
  UpperLevelLandmarks(k, height(), out);
}

void LtMap::UpperLevelLandmarks(
    int k, int levels, std::vector<std::span<const Landmark>>* out) const {
  out->clear();
  for (int32_t n = viewframe(k).end_node; n >= 0; n = nodes_[n].parent) {
    if (nodes_[n].depth < levels) out->emplace_back(nodes_[n].landmarks);
  }
  std::reverse(out->begin(), out->end());
}

int64_t LtMap::ViewframeLandmarkCount(int k) const {
  int64_t count = 0;
  for (int32_t n = viewframe(k).end_node; n >= 0; n = nodes_[n].parent) {
    count += static_cast<int64_t>(nodes_[n].landmarks.size());
  }
  return count;
}

int64_t LtMap::NodeBytes(int64_t landmark_count) {
  return static_cast<int64_t>(sizeof(Node)) +
         landmark_count * static_cast<int64_t>(sizeof(Landmark));
}

int64_t LtMap::ViewframeBytes() {
  return static_cast<int64_t>(sizeof(Viewframe));
}

MemoryUsage LtMap::Memory() const {
  MemoryUsage usage;
  for (const Node& node : nodes_) {
    const auto count = static_cast<int64_t>(node.landmarks.size());
    usage.landmark_count += count;
    usage.landmark_bytes += NodeBytes(count) - NodeBytes(0);
    usage.node_bytes += NodeBytes(0);
  }
  usage.node_count = node_count();
  usage.viewframe_count = viewframe_count();
  usage.viewframe_bytes = usage.viewframe_count * ViewframeBytes();
  return usage;
}

void LtMap::AppendAll(Node& from, Node& to, bool skip_duplicates) {
  if (from.landmarks.empty()) return;
  std::vector<bool> skip(from.landmarks.size(), false);
  std::size_t skipped = 0;
  if (skip_duplicates && !to.landmarks.empty()) {
    std::vector<const Descriptor*> held;
    held.reserve(to.landmarks.size());
    for (const Landmark& l : to.landmarks) held.push_back(&l.descriptor);
    const auto less = [](const Descriptor* a, const Descriptor* b) {
      return a->bytes < b->bytes;
    };
    std::sort(held.begin(), held.end(), less);
    for (std::size_t i = 0; i < from.landmarks.size(); ++i) {
      skip[i] = std::binary_search(held.begin(), held.end(),
                                   &from.landmarks[i].descriptor, less);
      skipped += skip[i];
    }
  }
  const bool ids = !from.track_ids.empty() || !to.track_ids.empty();
  if (ids) {
    from.track_ids.resize(from.landmarks.size(), 0);
    to.track_ids.resize(to.landmarks.size(), 0);
    to.track_ids.reserve(to.landmarks.size() + from.landmarks.size() - skipped);
    for (std::size_t i = 0; i < from.landmarks.size(); ++i) {
      if (!skip[i]) to.track_ids.push_back(from.track_ids[i]);
    }
  }
  std::vector<Landmark> merged;
  merged.reserve(to.landmarks.size() + from.landmarks.size() - skipped);
  merged.assign(to.landmarks.begin(), to.landmarks.end());
  for (std::size_t i = 0; i < from.landmarks.size(); ++i) {
    if (!skip[i]) merged.push_back(from.landmarks[i]);
  }
  to.landmarks.swap(merged);
  std::vector<Landmark>().swap(from.landmarks);
  std::vector<uint64_t>().swap(from.track_ids);
}

void LtMap::RecomputeDepths() {
  nodes_[0].depth = 0;
  for (std::size_t i = 1; i < nodes_.size(); ++i) {
    nodes_[i].depth = nodes_[nodes_[i].parent].depth + 1;
  }
}

std::vector<int64_t> LtMap::BranchCounts() const {
  std::vector<int64_t> counts(nodes_.size(), 0);
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    const int32_t p = nodes_[i].parent;
    counts[i] = static_cast<int64_t>(nodes_[i].landmarks.size()) +
                (p >= 0 ? counts[p] : 0);
  }
  return counts;
}

int LtMap::LowestCommonAncestor(int a, int b) const {
  while (nodes_[a].depth > nodes_[b].depth) a = nodes_[a].parent;
  while (nodes_[b].depth > nodes_[a].depth) b = nodes_[b].parent;
  while (a != b) {
    a = nodes_[a].parent;
    b = nodes_[b].parent;
  }
  return a;
}

Status LtMap::CheckInvariants() const {
  const auto fail = [](const std::string& what) { return Internal(what); };
  if (nodes_.empty() || nodes_[0].parent != -1 || nodes_[0].depth != 0) {
    return fail("node 0 must be the root (parent -1, depth 0)");
  }
  std::vector<int> children(nodes_.size(), 0);
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    const Node& node = nodes_[i];
    const std::string name = "node " + std::to_string(i);
    if (i > 0) {
      if (node.parent < 0 || node.parent >= static_cast<int32_t>(i)) {
        return fail(name + " has parent " + std::to_string(node.parent) +
                    "; a parent must come before its children");
      }
      if (node.depth != nodes_[node.parent].depth + 1) {
        return fail(name + " has depth " + std::to_string(node.depth) +
                    " under a parent of depth " +
                    std::to_string(nodes_[node.parent].depth));
      }
      ++children[node.parent];
    }
    if (node.landmarks.capacity() != node.landmarks.size()) {
      return fail(name + " holds capacity " +
                  std::to_string(node.landmarks.capacity()) + " for " +
                  std::to_string(node.landmarks.size()) + " landmarks");
    }
    if (!node.track_ids.empty() &&
        (complete_ || node.track_ids.size() != node.landmarks.size())) {
      return fail(name + " has stale tracking state");
    }
  }
  std::vector<int> ending(nodes_.size(), 0);
  for (std::size_t k = 0; k < viewframes_.size(); ++k) {
    const Viewframe& v = viewframes_[k];
    if (v.end_node < 0 || v.end_node >= node_count() || v.merged_count < 1) {
      return fail("viewframe " + std::to_string(k) + " has end node " +
                  std::to_string(v.end_node) + " and merged count " +
                  std::to_string(v.merged_count));
    }
    ++ending[v.end_node];
    const bool endpoints_pair = complete_ && k == 1 && viewframes_.size() == 2;
    if (k > 0 && viewframes_[k - 1].end_node == v.end_node && !endpoints_pair) {
      return fail("viewframes " + std::to_string(k - 1) + " and " +
                  std::to_string(k) + " share end node " +
                  std::to_string(v.end_node) + " but were not merged");
    }
  }
  for (std::size_t i = 1; i < nodes_.size(); ++i) {
    if (children[i] == 0 && ending[i] == 0) {
      return fail("leaf node " + std::to_string(i) + " ends no viewframe");
    }
    if (children[i] == 1 && ending[i] == 0) {
      return fail("node " + std::to_string(i) +
                  " is a single-child chain link ending no viewframe");
    }
  }
  // Travel order: the viewframes through any node are consecutive (each
  // subtree is one stretch of the route).
  std::vector<int> first(nodes_.size(), -1), last(nodes_.size(), -1),
      through(nodes_.size(), 0);
  for (int k = 0; k < viewframe_count(); ++k) {
    for (int32_t n = viewframes_[k].end_node; n >= 0; n = nodes_[n].parent) {
      if (first[n] < 0) first[n] = k;
      last[n] = k;
      ++through[n];
    }
  }
  for (std::size_t i = 0; i < nodes_.size(); ++i) {
    if (through[i] > 0 && last[i] - first[i] + 1 != through[i]) {
      return fail("the viewframes through node " + std::to_string(i) +
                  " are not consecutive in travel order");
    }
  }
  return OkStatus();
}

}  // namespace ltnav::engine
