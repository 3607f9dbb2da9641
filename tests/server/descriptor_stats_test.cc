// The rendered camera's match distances (`ltnav bench descriptors
// --render`) on the first seconds of a route driven diagonally (yaw 45°, so
// a pose convention off in either axis shows): the geometric truth labels
// nearly every feature, nearly every match after the ratio test is true,
// and the true ones sit near where indoor-lab's whole-route measurement
// (drivers/sim/README.md) puts them.

#include "server/cli/descriptor_stats.h"

#include <gtest/gtest.h>

#include "drivers/sim/descriptor_model.h"

namespace ltnav::server {
namespace {

namespace sim = drivers::sim;

// A textured 6 × 6 m room with a cabinet, driven from corner to corner.
sim::World DiagonalRoom() {
  return sim::ParseWorld(R"({
    "version": 1, "name": "diagonal-room", "seed": 3,
    "start_pose": {"x_m": 1, "y_m": 1, "yaw_deg": 45},
    "landmarks": [
      {"type": "wall", "from_m": [0, 0], "to_m": [6, 0], "z_max_m": 3, "density_per_m2": 9},
      {"type": "wall", "from_m": [6, 0], "to_m": [6, 6], "z_max_m": 3, "density_per_m2": 9},
      {"type": "wall", "from_m": [6, 6], "to_m": [0, 6], "z_max_m": 3, "density_per_m2": 9},
      {"type": "wall", "from_m": [0, 6], "to_m": [0, 0], "z_max_m": 3, "density_per_m2": 9},
      {"type": "cluster", "center_m": [4.5, 1.5, 0.6], "half_x_m": 0.4, "half_y_m": 0.3,
       "half_z_m": 0.6, "count": 60, "occludes": true}
    ],
    "teach_paths": [{"name": "diagonal", "waypoints_m": [[1, 1], [5, 5]], "speed_mps": 0.3}]
  })")
      .value();
}

TEST(RenderedMatchDistances, TheGeometricTruthSeparatesTrueFromFalseMatches) {
  // 15 frames: 3 s of the route, consecutive frames and 1 s apart.
  engine::Result<std::vector<RenderedMatchDistances>> r =
      MeasureRenderedMatches(DiagonalRoom(), /*seed=*/1, {1, 5},
                             /*max_frames=*/15);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  ASSERT_EQ(r->size(), 2u);
  const RenderedMatchDistances& next = (*r)[0];
  EXPECT_EQ(next.frames, 15);
  EXPECT_EQ(next.frame_pairs, 14);
  EXPECT_EQ((*r)[1].frame_pairs,
            2);  // frames 0-5, 5-10 (10-15 is past the end)
  EXPECT_GT(next.labelled_features, 0.9 * next.features);
  // Wrong geometry (a pose or bearing convention off) makes most matches
  // false; here the false ones are a few per cent.
  ASSERT_GT(next.true_bits.size(), 1000u);
  EXPECT_LT(next.false_bits.size(), next.true_bits.size() / 10);
  // indoor-lab's whole route at 0.2 s: 39/61/85 bits.
  const int p50 = sim::Percentile(next.true_bits, 0.5);
  EXPECT_GE(p50, 30);
  EXPECT_LE(p50, 75);
}

TEST(RenderedMatchDistances, AGapBelowOneIsRefused) {
  engine::Result<std::vector<RenderedMatchDistances>> r =
      MeasureRenderedMatches(DiagonalRoom(), 1, {0}, 2);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, engine::ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace ltnav::server
