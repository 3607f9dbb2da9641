#include <gtest/gtest.h>

#include <string>

#include "engine/ltmap/lt_map.h"
#include "engine/ltmap/synthetic_route.h"
#include "tests/support/lt_map_builders.h"

namespace ltnav::engine {
namespace {

using test::ExpectValid;

SyntheticRouteOptions ShortRoute() {
  SyntheticRouteOptions o;
  o.length_m = 20.0;
  o.landmark_count = 2000;
  return o;
}

TEST(LtMapSnapshot, RoundTripIsExact) {
  const SyntheticRoute route = MakeSyntheticRoute(ShortRoute());
  LtMap map = *TeachSyntheticRoute(route, {});
  ASSERT_TRUE(map.PruneLevels(1));

  const LtMapSnapshot snapshot = map.Snapshot();
  const Result<LtMap> restored = LtMap::FromSnapshot(snapshot);

  ASSERT_TRUE(restored.has_value()) << restored.error().message;
  ExpectValid(*restored);
  EXPECT_TRUE(restored->Snapshot() == snapshot);
  EXPECT_EQ(restored->DebugString(), map.DebugString());
  EXPECT_EQ(restored->Memory().total_bytes(), map.Memory().total_bytes());
}

TEST(LtMapSnapshot, TeachingResumesFromASnapshotAsIfUninterrupted) {
  const SyntheticRoute route = MakeSyntheticRoute(ShortRoute());
  const std::size_t half = route.viewframes.size() / 2;
  LtMap straight = *LtMap::Create({});
  LtMap first_half = *LtMap::Create({});
  for (std::size_t k = 0; k < half; ++k) {
    ASSERT_TRUE(straight.AddViewframe(route.viewframes[k].tracked));
    ASSERT_TRUE(first_half.AddViewframe(route.viewframes[k].tracked));
  }

  LtMap resumed = *LtMap::FromSnapshot(first_half.Snapshot());
  for (std::size_t k = half; k < route.viewframes.size(); ++k) {
    ASSERT_TRUE(straight.AddViewframe(route.viewframes[k].tracked));
    ASSERT_TRUE(resumed.AddViewframe(route.viewframes[k].tracked));
  }

  EXPECT_TRUE(resumed.Snapshot() == straight.Snapshot());
}

TEST(LtMapSnapshot, RejectsBrokenStructureNamingTheField) {
  const LtMapSnapshot good =
      test::BuildMap({{-1, 0, 0}, {0, 1, 10}, {0, 11, 10}}, {1, 2}).Snapshot();
  LtMapSnapshot forward_parent = good;
  forward_parent.nodes[1].parent = 2;
  LtMapSnapshot bad_end = good;
  bad_end.viewframes[1].end_node = 7;
  LtMapSnapshot orphan_leaf = good;
  orphan_leaf.viewframes.pop_back();
  LtMapSnapshot ragged_ids = good;
  ragged_ids.nodes[1].track_ids = {1, 2};
  LtMapSnapshot bad_options = good;
  bad_options.options.alive_fraction = -0.1;
  LtMapSnapshot no_root;

  EXPECT_EQ(LtMap::FromSnapshot(forward_parent).error().pointer,
            "/nodes/1/parent");
  EXPECT_EQ(LtMap::FromSnapshot(bad_end).error().pointer,
            "/viewframes/1/end_node");
  EXPECT_NE(LtMap::FromSnapshot(orphan_leaf).error().message.find("leaf"),
            std::string::npos);
  EXPECT_EQ(LtMap::FromSnapshot(ragged_ids).error().pointer,
            "/nodes/1/track_ids");
  EXPECT_EQ(LtMap::FromSnapshot(bad_options).error().pointer,
            "/options/alive_fraction");
  EXPECT_EQ(LtMap::FromSnapshot(no_root).error().code,
            ErrorCode::kInvalidArgument);
}

TEST(LtMapSnapshot, DebugStringShowsTreeAndViewframes) {
  const LtMap map =
      test::BuildMap({{-1, 0, 0}, {0, 1, 10}, {1, 11, 5}, {1, 16, 5}}, {2, 3});

  const std::string text = map.DebugString();

  EXPECT_NE(text.find("height 3, 4 nodes, 2 viewframes, 20 landmarks"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("  N1: 10 landmarks\n    N2: 5 landmarks V0"),
            std::string::npos)
      << text;
  EXPECT_NE(text.find("V1: end N3, 15 landmarks"), std::string::npos) << text;
}

}  // namespace
}  // namespace ltnav::engine
