// Plain-data snapshot of an LtMap and its debug text.

#include <cstddef>
#include <sstream>
#include <string>

#include "engine/ltmap/lt_map.h"

namespace ltnav::engine {

LtMapSnapshot LtMap::Snapshot() const {
  LtMapSnapshot snapshot;
  snapshot.options = options_;
  snapshot.complete = complete_;
  snapshot.nodes.reserve(nodes_.size());
  for (const Node& node : nodes_) {
    snapshot.nodes.push_back({node.parent, node.landmarks, node.track_ids});
  }
  snapshot.viewframes = viewframes_;
  return snapshot;
}

Result<LtMap> LtMap::FromSnapshot(const LtMapSnapshot& snapshot) {
  if (Status valid = snapshot.options.Validate(); !valid) {
    Error error = valid.error();
    error.pointer = "/options" + error.pointer;
    return error;
  }
  if (snapshot.nodes.empty() || snapshot.nodes[0].parent != -1) {
    return InvalidArgument("nodes[0] must be the root (parent -1)", "/nodes/0");
  }
  LtMap map(snapshot.options);
  map.complete_ = snapshot.complete;
  map.nodes_.clear();
  map.nodes_.reserve(snapshot.nodes.size());
  for (std::size_t i = 0; i < snapshot.nodes.size(); ++i) {
    const LtMapSnapshot::NodeData& data = snapshot.nodes[i];
    const std::string where = "/nodes/" + std::to_string(i);
    if (i > 0 && (data.parent < 0 || data.parent >= static_cast<int32_t>(i))) {
      return InvalidArgument(
          "nodes[" + std::to_string(i) + "].parent must be in [0, " +
              std::to_string(i) + "), got " + std::to_string(data.parent),
          where + "/parent");
    }
    if (!data.track_ids.empty() &&
        data.track_ids.size() != data.landmarks.size()) {
      return InvalidArgument("nodes[" + std::to_string(i) + "].track_ids has " +
                                 std::to_string(data.track_ids.size()) +
                                 " entries for " +
                                 std::to_string(data.landmarks.size()) +
                                 " landmarks; it must be empty or parallel",
                             where + "/track_ids");
    }
    Node node;
    node.parent = i == 0 ? -1 : data.parent;
    node.landmarks.assign(data.landmarks.begin(), data.landmarks.end());
    node.track_ids.assign(data.track_ids.begin(), data.track_ids.end());
    map.nodes_.push_back(std::move(node));
  }
  for (std::size_t k = 0; k < snapshot.viewframes.size(); ++k) {
    const int32_t end = snapshot.viewframes[k].end_node;
    if (end < 0 || end >= map.node_count()) {
      return InvalidArgument("viewframes[" + std::to_string(k) +
                                 "].end_node must name a node, got " +
                                 std::to_string(end),
                             "/viewframes/" + std::to_string(k) + "/end_node");
    }
  }
  map.viewframes_ = snapshot.viewframes;
  map.RecomputeDepths();
  if (Status ok = map.CheckInvariants(); !ok) {
    return InvalidArgument("snapshot is not a valid LT-map: " +
                           ok.error().message);
  }
  return map;
}

std::string LtMap::DebugString() const {
  std::ostringstream out;
  const MemoryUsage usage = Memory();
  out << "LtMap height " << height() << ", " << usage.node_count << " nodes, "
      << usage.viewframe_count << " viewframes, " << usage.landmark_count
      << " landmarks, " << usage.total_bytes() << " bytes"
      << (complete_ ? ", complete" : ", teaching") << "\n";
  std::vector<std::vector<int32_t>> children(nodes_.size());
  for (std::size_t i = 1; i < nodes_.size(); ++i) {
    children[nodes_[i].parent].push_back(static_cast<int32_t>(i));
  }
  std::vector<std::vector<int>> ending(nodes_.size());
  for (int k = 0; k < viewframe_count(); ++k) {
    ending[viewframes_[k].end_node].push_back(k);
  }
  std::vector<int32_t> stack = {0};
  while (!stack.empty()) {
    const int32_t n = stack.back();
    stack.pop_back();
    out << std::string(2 * static_cast<std::size_t>(nodes_[n].depth), ' ')
        << "N" << n << ": " << nodes_[n].landmarks.size() << " landmarks";
    for (int k : ending[n]) out << " V" << k;
    out << "\n";
    for (auto it = children[n].rbegin(); it != children[n].rend(); ++it) {
      stack.push_back(*it);
    }
  }
  for (int k = 0; k < viewframe_count(); ++k) {
    const Viewframe& v = viewframes_[k];
    out << "V" << k << ": end N" << v.end_node << ", "
        << ViewframeLandmarkCount(k) << " landmarks, merged " << v.merged_count;
    if (v.has_position) {
      out << ", at (" << v.position_in_route.x() << ", "
          << v.position_in_route.y() << ", " << v.position_in_route.z()
          << ") m";
    }
    out << "\n";
  }
  return out.str();
}

}  // namespace ltnav::engine
