#pragma once

// The Landmark-Tree map (paper §III, §IV last paragraphs, §V-A, Fig. 2–3;
// engine/README.md). A tree of nodes holding landmarks; viewframes in travel
// order, each the branch from the root to its end node. Upper nodes hold the
// persistent, far landmarks; lower nodes the local, short-lived ones, so
// pruning the lowest level removes local detail first.

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "engine/common/result.h"
#include "engine/ltmap/lt_map_types.h"

namespace ltnav::engine {

struct LtMapSnapshot;
struct MapByteCost;

// A value type: copying copies every landmark. Thread-compatible (robot-loop
// only while teaching). Node indices and LandmarkRefs are valid until the
// next mutating call; parents always have smaller indices than children and
// node 0 is the root.
class LtMap {
 public:
  struct Options {
    // The alive rule of insertion (engine/README.md). A node of the previous
    // branch is alive when at least max(1, ⌈alive_fraction · size⌉) of its
    // landmarks are still tracked (and, with alive_needs_alive_parent, its
    // parent is alive). The new viewframe's branch is cut below the deepest
    // alive node (the root always is). 0 gives "alive while any landmark is
    // tracked". Measured choice: see ALIVE RULE in lt_map.cc.
    double alive_fraction = 0.75;
    bool alive_needs_alive_parent = true;
    // Still-tracked landmarks of the cut (dead) nodes are stored again in the
    // new node, so the new viewframe keeps them. Without this they are lost
    // to every later viewframe (recall drops, see lt_map.cc).
    bool rehome_tracked = true;
    // Paper §V-A and Fig. 6: a viewframe needs this many landmarks for
    // reliable homing; after pruning, shorter ones are merged away.
    int min_homing_landmarks = 50;
    // 0: no online pruning. Otherwise AddViewframe prunes whole levels
    // (the last branch included, §V-A) whenever the map exceeds it.
    int64_t budget_bytes = 0;

    // Names the field, value and rule of the first violation.
    Status Validate() const;
    friend bool operator==(const Options&, const Options&) = default;
  };

  enum class PruneMode {
    kWholeLevels,  // whole lowest levels until the map fits
    kExact,        // then single lowest-level nodes, least valuable first
  };

  // One row per trim level of PreviewPrune (Tables I–II of the paper).
  struct PrunePreviewRow {
    int trim = 0;  // levels removed
    int height = 0;
    int64_t viewframe_count = 0;
    int64_t landmark_count = 0;
    int64_t bytes = 0;
    double memory_percent = 0.0;  // of the untrimmed map
    // The smallest landmark count of any viewframe (homing criterion).
    int64_t min_viewframe_landmarks = 0;
  };

  // Identifies one stored landmark; valid until the next mutating call.
  struct LandmarkRef {
    int32_t node = 0;
    int32_t index = 0;
  };

  struct GapFillOptions {
    int top_levels = 2;  // search nodes of depth <= top_levels (root: 0)
    int max_hamming_bits = 40;
    double max_angle_rad = 0.01;  // between stored bearings
  };

  static Result<LtMap> Create(const Options& options);
  // Restores a map exactly; rejects a snapshot whose structure is broken.
  static Result<LtMap> FromSnapshot(const LtMapSnapshot& snapshot);

  // --- Teaching -----------------------------------------------------------
  // Adds viewframe k from the landmarks tracked now (engine/README.md):
  // landmarks still tracked keep their nodes, the branch is cut below the
  // deepest alive node and the other landmarks form a new node there. With a
  // budget, prunes afterwards. Fails with kInvalidArgument on a zero or
  // repeated track id or a non-unit bearing, kFailedPrecondition after
  // FinishTeach or when the budget cannot hold even the smallest map; the
  // map is unchanged on failure.
  Status AddViewframe(
      std::span<const TrackedLandmark> tracked,
      const std::optional<Eigen::Vector3d>& position_in_route = std::nullopt);
  // Ends teaching: from now on the last viewframe's landmarks are kept by
  // pruning like the first's, and the tracking state is released.
  void FinishTeach();
  bool complete() const { return complete_; }

  // --- Pruning (§V-A, Fig. 3) ----------------------------------------------
  // Removes the lowest level `levels` times. Fails with kInvalidArgument,
  // map unchanged, when levels < 0 or levels >= height().
  Status PruneLevels(int levels);
  // Prunes until Memory().total_bytes() <= budget_bytes. Fails with
  // kInvalidArgument, map unchanged, when budget_bytes < MinimumBytes().
  Status PruneToBudget(int64_t budget_bytes,
                       PruneMode mode = PruneMode::kWholeLevels);
  // The same with the map's bytes counted by `cost` (a serializer's
  // accounting, say) instead of Memory(): until cost.Of(*this) <=
  // budget_bytes. kInvalidArgument, map unchanged, for an invalid cost or
  // when budget_bytes < cost.Of(MinimumUsage()).
  Status PruneToBudget(int64_t budget_bytes, const MapByteCost& cost,
                       PruneMode mode = PruneMode::kWholeLevels);
  // The size of the smallest map pruning can reach: the root holding the
  // landmarks of the first (and, once complete, the last) viewframe.
  int64_t MinimumBytes() const;
  // Its counts (one node), for any byte measure.
  MemoryUsage MinimumUsage() const;
  // For every trim level 0..height()-1, what PruneLevels(trim) would leave.
  std::vector<PrunePreviewRow> PreviewPrune() const;
  // Keeps in node n the landmarks i with keep[n][i] set and deletes the
  // others; nodes and viewframes stay (a node may end up empty). The tool of
  // value pruning (lt_map_value.h). kInvalidArgument, map unchanged, when
  // `keep` does not have one flag per stored landmark.
  Status KeepLandmarks(const std::vector<std::vector<bool>>& keep);

  // --- Gap filling (§IV) ---------------------------------------------------
  // Matches the landmarks of the upper levels against all others
  // (descriptor and bearing); each group of matches found in different nodes
  // is one far landmark stored repeatedly: one copy moves to the nodes'
  // common ancestor, the others, and any identical copy below that
  // ancestor, are deleted. Returns the number deleted.
  Result<int> FillGaps(const GapFillOptions& options);
  // The same for one known pair: `keep` moves to the common ancestor of both
  // nodes, `duplicate` is deleted. Fails with kInvalidArgument on a bad ref.
  Status MergeLandmarks(LandmarkRef keep, LandmarkRef duplicate);

  // --- Read access (no landmark is copied) ----------------------------------
  int height() const;  // levels, the root's included; 0 for an empty map
  int node_count() const { return static_cast<int>(nodes_.size()); }
  int viewframe_count() const { return static_cast<int>(viewframes_.size()); }
  const Viewframe& viewframe(int k) const;
  int node_parent(int node) const;  // -1 for the root
  int node_depth(int node) const;
  std::span<const Landmark> node_landmarks(int node) const;
  const Options& options() const { return options_; }

  // The nodes of viewframe k's branch, root first, into `out` (cleared).
  void BranchNodes(int k, std::vector<int32_t>* out) const;
  // Viewframe k's landmarks as one span per branch node, root first.
  void ViewframeLandmarks(int k,
                          std::vector<std::span<const Landmark>>* out) const;
  // The part of them in nodes of depth < levels: the far candidates Z∞
  // samples first (§IV).
  void UpperLevelLandmarks(int k, int levels,
                           std::vector<std::span<const Landmark>>* out) const;
  int64_t ViewframeLandmarkCount(int k) const;

  // The one byte accounting (engine/README.md): payload, node and viewframe
  // overhead. Teach-time tracking state is not map content and not counted.
  MemoryUsage Memory() const;
  static int64_t NodeBytes(int64_t landmark_count);
  static int64_t ViewframeBytes();

  // Every structural invariant; kInternal naming the first violation.
  Status CheckInvariants() const;

  LtMapSnapshot Snapshot() const;
  // Human-readable tree and viewframes, for debugging.
  std::string DebugString() const;

 private:
  struct Node {
    int32_t parent = -1;
    int32_t depth = 0;
    std::vector<Landmark> landmarks;  // capacity == size (exact accounting)
    // Parallel to `landmarks` while the node is on the teach branch (0: not
    // tracked); empty otherwise and after FinishTeach.
    std::vector<uint64_t> track_ids;
  };

  // One stored-landmark edit of gap filling: delete it (move_to < 0) or
  // move it to node move_to.
  struct LandmarkEdit {
    int32_t node = 0;
    int32_t index = 0;
    int32_t move_to = -1;
  };

  explicit LtMap(const Options& options);
  // Folds `from` into `into` at the centroid of the viewframes both stand for.
  static void MergeViewframeInto(const Viewframe& from, Viewframe& into);
  // lt_map_gaps.cc
  void ApplyLandmarkEdits(const std::vector<LandmarkEdit>& edits);
  // ApplyLandmarkEdits, then DropCopiesBelow each node landmarks moved to;
  // returns the copies dropped.
  int ApplyEditsAndDropCopies(const std::vector<LandmarkEdit>& edits);

  // lt_map_prune.cc
  Status PruneToBudgetUnchecked(int64_t budget_bytes, PruneMode mode,
                                const MapByteCost& cost);
  void PruneLowestLevel();
  // Removes the marked nodes (never the root, never a node whose children
  // stay). Endpoint end nodes give their landmarks to the parent; every
  // viewframe of a removed node moves to the parent.
  void RemoveNodes(const std::vector<bool>& remove);
  // Deletes, below `node`, the stored copies of landmarks `node` now holds
  // (rehoming can store one landmark in sibling branches; an endpoint shift
  // would put both on one branch).
  // Returns how many it deleted. Nodes marked in `skip` (about to be
  // removed) are left alone.
  int DropCopiesBelow(int32_t node, std::vector<uint64_t> keys,
                      const std::vector<bool>* skip = nullptr);
  void MergeAdjacentViewframes();
  void EnforceHomingMinimum();
  void CompressChains();
  void Renumber(const std::vector<bool>& removed);
  bool IsProtectedViewframe(int k) const;
  std::vector<bool> ProtectedEndNodes() const;
  void PostPrune();

  // lt_map.cc
  // Moves every landmark of `from` to `to`. With skip_duplicates, one whose
  // descriptor `to` already holds is the same landmark and is dropped (the
  // first and last branches can hold copies of one landmark, and meet in a
  // common node when pruned).
  static void AppendAll(Node& from, Node& to, bool skip_duplicates = false);
  void RecomputeDepths();
  std::vector<int64_t> BranchCounts() const;
  int LowestCommonAncestor(int a, int b) const;

  friend struct LtMapSnapshotAccess;

  Options options_;
  bool complete_ = false;
  std::vector<Node> nodes_;            // nodes_[0] is the root
  std::vector<Viewframe> viewframes_;  // travel order
};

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

// Plain data of a whole map (nodes, landmarks, viewframes, parameters), for
// the database and the export format. FromSnapshot(Snapshot()) is exact.
struct LtMapSnapshot {
  struct NodeData {
    int32_t parent = -1;  // < own index; -1 only for node 0
    std::vector<Landmark> landmarks;
    std::vector<uint64_t> track_ids;  // empty or parallel (teach state)
    friend bool operator==(const NodeData&, const NodeData&) = default;
  };
  LtMap::Options options;
  bool complete = false;
  std::vector<NodeData> nodes;
  std::vector<Viewframe> viewframes;
  friend bool operator==(const LtMapSnapshot&, const LtMapSnapshot&) = default;
};

}  // namespace ltnav::engine
