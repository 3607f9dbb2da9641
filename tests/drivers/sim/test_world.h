#pragma once

// A small world for simulator tests: a 6 x 4 m room with textured walls, a
// table that occludes, a horizon, a walking person and an L-shaped path.

#include <string>

#include "drivers/sim/world.h"

namespace ltnav::drivers::sim {

// The world file's text, for tests that need a file (the CLI).
inline const char* TestWorldJson() {
  return R"({
    "version": 1, "name": "test-room", "seed": 11,
    "start_pose": {"x_m": 1, "y_m": 1, "yaw_deg": 0},
    "landmarks": [
      {"type": "wall", "from_m": [0, 0], "to_m": [6, 0], "z_max_m": 2.5, "density_per_m2": 6},
      {"type": "wall", "from_m": [6, 0], "to_m": [6, 4], "z_max_m": 2.5, "density_per_m2": 6},
      {"type": "wall", "from_m": [6, 4], "to_m": [0, 4], "z_max_m": 2.5, "density_per_m2": 6},
      {"type": "wall", "from_m": [0, 4], "to_m": [0, 0], "z_max_m": 2.5, "density_per_m2": 6},
      {"type": "cluster", "center_m": [3, 2.5, 0.4], "half_x_m": 0.5, "half_y_m": 0.3,
       "half_z_m": 0.4, "count": 40, "occludes": true},
      {"type": "horizon", "count": 50}
    ],
    "moving_objects": [{"path_m": [[1, 3.5], [5, 3.5]], "speed_mps": 0.8, "count": 10}],
    "teach_paths": [{"name": "ell", "waypoints_m": [[1, 1], [4.5, 1], [4.5, 3]],
                     "speed_mps": 0.4}]
  })";
}

inline World TestWorld() { return ParseWorld(TestWorldJson()).value(); }

}  // namespace ltnav::drivers::sim
