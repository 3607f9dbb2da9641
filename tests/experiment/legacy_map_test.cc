// A map taught and exported by an earlier Teacher still loads and repeats.
// tests/data/maps/indoor-lab-seed1-chained.ltroute was written by the
// DISABLED_ test below from the code of the time (see tests/data/maps/
// README.md): the Teacher then chained its route frame from viewframe to
// viewframe and had no odometry input. The file is the route export format
// (db/route_file.h), as a user's backup would be.

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <iterator>
#include <string>
#include <utility>
#include <vector>

#include "db/route_file.h"
#include "drivers/sim/experiment.h"
#include "drivers/sim/world.h"
#include "engine/ltmap/lt_map.h"
#include "tests/support/source_dir.h"

namespace ltnav {
namespace {

namespace sim = drivers::sim;

std::string LegacyMapPath() {
  return ltnav::test::SourceDir() +
         "/tests/data/maps/indoor-lab-seed1-chained.ltroute";
}

sim::World IndoorLab() {
  const std::string dir = ltnav::test::SourceDir() + "/drivers/sim/worlds";
  return sim::LoadWorldFile(sim::FindWorldFile("indoor-lab", {dir}).value())
      .value();
}

// Writes the file the test below reads: run with
// --gtest_also_run_disabled_tests and LTNAV_WRITE_LEGACY_MAP=PATH.
TEST(LegacyMap, DISABLED_WriteIndoorLabSeed1) {
  const char* out = std::getenv("LTNAV_WRITE_LEGACY_MAP");
  if (out == nullptr) GTEST_SKIP() << "LTNAV_WRITE_LEGACY_MAP is not set";
  engine::Result<sim::TeachRun> taught = sim::Teach(IndoorLab(), 1, {});
  ASSERT_TRUE(taught.has_value()) << taught.error().message;
  db::RouteFile file;
  file.name = "indoor-lab seed 1";
  file.created_unix_ms = 0;
  file.map = taught->map.Snapshot();
  const std::vector<uint8_t> bytes = db::EncodeRouteFile(file);
  std::ofstream(out, std::ios::binary)
      .write(reinterpret_cast<const char*>(bytes.data()),
             static_cast<std::streamsize>(bytes.size()));
}

TEST(LegacyMap, ChainedIndoorLabMapLoadsAndRepeats) {
  std::ifstream in(LegacyMapPath(), std::ios::binary);
  ASSERT_TRUE(in) << LegacyMapPath() << " is missing";
  const std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                                   std::istreambuf_iterator<char>());
  engine::Result<db::RouteFile> file = db::DecodeRouteFile(bytes);
  ASSERT_TRUE(file.has_value()) << file.error().message;
  engine::Result<engine::LtMap> map = engine::LtMap::FromSnapshot(file->map);
  ASSERT_TRUE(map.has_value()) << map.error().message;
  ASSERT_TRUE(map->complete());

  const sim::World world = IndoorLab();
  // The teach started at the world's start pose, which is the route frame;
  // the viewframes carry where they were taken (simulator truth).
  sim::TeachRun taught{std::move(map).value(), {}, {}, {}, {}, 1, 0, 0.0, 0.0};
  taught.route.world_from_route = world.world_from_start;
  taught.world_from_start = world.world_from_start;
  for (int k = 0; k < taught.map.viewframe_count(); ++k) {
    taught.taught_path_in_world.push_back(
        taught.route.WorldFromRoute(taught.map.viewframe(k).position_in_route));
  }
  taught.sim_time_s = 60.0;  // the 10.5 m path at 0.3 m/s took about 40 s

  engine::Result<sim::RepeatRun> run = sim::Repeat(
      world, taught, 0, engine::RepeatDirection::kForward, 1001, {});
  ASSERT_TRUE(run.has_value()) << run.error().message;
  EXPECT_TRUE(run->goal_reached) << "goal error " << run->goal_error_m << " m";
  EXPECT_LT(run->path_error_m, 0.1);
}

}  // namespace
}  // namespace ltnav
