#pragma once

// Taught LT-maps for route-library tests: a teach along a straight line where
// each viewframe tracks `window` landmarks and `step` of them are new, so
// the tree has real depth. Deterministic for a seed; different seeds use
// different landmark ids.

#include <gtest/gtest.h>

#include <cstdint>
#include <vector>

#include "engine/ltmap/lt_map.h"
#include "tests/support/lt_map_builders.h"

namespace ltnav::test {

struct TeachSpec {
  int32_t seed = 1;
  int viewframes = 20;
  int window = 60;
  int step = 10;
  bool finish = true;
};

inline engine::LtMap TaughtMap(const TeachSpec& spec) {
  engine::Result<engine::LtMap> created =
      engine::LtMap::Create(engine::LtMap::Options{});
  EXPECT_TRUE(created.has_value());
  engine::LtMap map = std::move(created).value();
  // A few landmarks stay tracked the whole way: the far ones of the root.
  // Landmark ids are int32: wrap the seed so the ids never overflow (the
  // crash test's seeds reach the tens of thousands; UBSan caught it).
  const int32_t base = (spec.seed % 21000) * 100000;
  const std::vector<engine::TrackedLandmark> far = Tracked(base + 90000, 8);
  for (int k = 0; k < spec.viewframes; ++k) {
    std::vector<engine::TrackedLandmark> tracked =
        Concat({far, Tracked(base + k * spec.step, spec.window)});
    const engine::Status added = map.AddViewframe(
        tracked, Eigen::Vector3d(0.5 * k, 0.01 * spec.seed, 0.0));
    EXPECT_TRUE(added.has_value()) << added.error().message;
  }
  if (spec.finish) map.FinishTeach();
  return map;
}

}  // namespace ltnav::test
