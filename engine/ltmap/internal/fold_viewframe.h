#pragma once

// Private to engine/ltmap: folding viewframes together, shared by the
// map's own viewframe merging (LtMap) and value pruning's merging on a
// snapshot (lt_map_value.cc), so that both place a merged viewframe, and
// treat the route's start and goal, the same way.

#include <cstddef>
#include <utility>
#include <vector>

#include "engine/ltmap/lt_map_types.h"

namespace ltnav::engine::internal {

// `from` folded into `into`: it stands for both, at the centroid of the
// places they were taught, weighted by how many viewframes each stands for.
inline void FoldViewframe(const Viewframe& from, Viewframe& into) {
  if (from.has_position && into.has_position) {
    const double a = into.merged_count;
    const double b = from.merged_count;
    into.position_in_route =
        (a * into.position_in_route + b * from.position_in_route) / (a + b);
  } else if (from.has_position) {
    into.has_position = true;
    into.position_in_route = from.position_in_route;
  }
  into.merged_count += from.merged_count;
}

// `from` folded into the route's start or goal: the endpoint keeps the place
// it was taught (it kept all its landmarks); only what it stands for grows.
inline void FoldIntoEndpoint(const Viewframe& from, Viewframe& endpoint) {
  endpoint.merged_count += from.merged_count;
}

// Neighbouring viewframes that end at the same node become one (after
// pruning cut or emptied the nodes between them). The first viewframe keeps
// its place (it kept all its landmarks: the start, and the goal in
// reverse); once the route is `complete` the last keeps its place too (the
// goal), and a first and last that share a node stay two viewframes, the
// start and the goal (FoldIntoEndpoint). Other runs fold into their centroid
// (FoldViewframe).
inline void MergeViewframesSharingEndNode(std::vector<Viewframe>& viewframes,
                                          bool complete) {
  std::vector<Viewframe> merged;
  merged.reserve(viewframes.size());
  const std::size_t count = viewframes.size();
  for (std::size_t k = 0; k < count; ++k) {
    const Viewframe& v = viewframes[k];
    if (merged.empty() || merged.back().end_node != v.end_node) {
      merged.push_back(v);
      continue;
    }
    const bool back_is_first = merged.size() == 1;
    const bool is_last = complete && k + 1 == count;
    if (back_is_first && is_last) {
      merged.push_back(v);  // start and goal stay two viewframes
    } else if (back_is_first) {
      FoldIntoEndpoint(v, merged.back());
    } else if (is_last) {
      Viewframe goal = v;
      FoldIntoEndpoint(merged.back(), goal);
      merged.back() = goal;
    } else {
      FoldViewframe(v, merged.back());
    }
  }
  viewframes = std::move(merged);
}

}  // namespace ltnav::engine::internal
