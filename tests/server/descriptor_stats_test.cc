// The rendered camera's match distances (`ltnav bench descriptors
// --render`) on the first seconds of indoor-lab's route: the geometric
// truth labels nearly every feature, nearly every match after the ratio
// test is true, and the true ones sit where the whole-route measurement
// (drivers/sim/README.md) puts them.

#include "server/cli/descriptor_stats.h"

#include <gtest/gtest.h>

#include "drivers/sim/descriptor_model.h"

namespace ltnav::server {
namespace {

namespace sim = drivers::sim;

sim::World LabWorld() {
  const std::string dir = std::string(LTNAV_SOURCE_DIR) + "/drivers/sim/worlds";
  return sim::LoadWorldFile(sim::FindWorldFile("indoor-lab", {dir}).value()).value();
}

TEST(RenderedMatchDistances, TheGeometricTruthSeparatesTrueFromFalseMatches) {
  // 15 frames: 3 s of the route, consecutive frames and 1 s apart.
  engine::Result<std::vector<RenderedMatchDistances>> r =
      MeasureRenderedMatches(LabWorld(), /*seed=*/1, {1, 5}, /*max_frames=*/15);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  ASSERT_EQ(r->size(), 2u);
  const RenderedMatchDistances& next = (*r)[0];
  EXPECT_EQ(next.frames, 15);
  EXPECT_EQ(next.frame_pairs, 14);
  EXPECT_EQ((*r)[1].frame_pairs, 2);  // frames 0-5, 5-10 (10-15 is past the end)
  EXPECT_GT(next.labelled_features, 0.9 * next.features);
  // Wrong geometry (a pose or bearing convention off) makes most matches
  // false; here the false ones are a few per cent.
  ASSERT_GT(next.true_bits.size(), 1000u);
  EXPECT_LT(next.false_bits.size(), next.true_bits.size() / 10);
  // Whole route at 0.2 s: 39/61/85 bits. The first seconds start from a
  // standstill, so a little lower.
  const int p50 = sim::Percentile(next.true_bits, 0.5);
  EXPECT_GE(p50, 30);
  EXPECT_LE(p50, 75);
}

TEST(RenderedMatchDistances, AGapBelowOneIsRefused) {
  engine::Result<std::vector<RenderedMatchDistances>> r =
      MeasureRenderedMatches(LabWorld(), 1, {0}, 2);
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, engine::ErrorCode::kInvalidArgument);
}

}  // namespace
}  // namespace ltnav::server
