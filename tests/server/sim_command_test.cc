#include "server/cli/sim_command.h"

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "drivers/sim/recording.h"
#include "tests/support/temp_dir.h"

namespace ltnav::server {
namespace {

constexpr double kGoalTolM = 0.15;

TEST(SimCommand, DrivesTheIndoorTeachPathAndWritesAReplayableRecord) {
  test::TempDir dir;
  const std::string record = dir.File("indoor.ltobs");

  const int code =
      RunSim({"--world", "indoor-lab", "--seed", "1", "--record", record});

  ASSERT_EQ(code, 0);
  drivers::sim::RecordingReader reader =
      drivers::sim::RecordingReader::Open(record).value();
  EXPECT_EQ(reader.header().world, "indoor-lab");
  EXPECT_EQ(reader.header().teach_path, "lab-u");
  drivers::sim::RecordedFrame frame;
  int frames = 0;
  while (reader.Next(frame).value()) ++frames;
  EXPECT_GT(frames, 100);
  EXPECT_NEAR(frame.truth.world_from_body.x_m, 3.5,
              kGoalTolM);  // the path's last waypoint
  EXPECT_NEAR(frame.truth.world_from_body.y_m, 4.0, kGoalTolM);
}

TEST(SimCommand, UnknownWorldOrFlagIsBadUsage) {
  EXPECT_EQ(RunSim({"--world", "no-such-world"}), 2);
  EXPECT_EQ(RunSim({"--seed", "-3"}), 2);
  EXPECT_EQ(RunSim({"--frobnicate", "1"}), 2);
  EXPECT_EQ(RunSim({"--help"}), 0);
}

}  // namespace
}  // namespace ltnav::server
