#pragma once

// Private to engine/ltmap: one viewframe folded into another, shared by the
// map's own viewframe merging (LtMap) and value pruning's merging on a
// snapshot (lt_map_value.cc).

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

}  // namespace ltnav::engine::internal
