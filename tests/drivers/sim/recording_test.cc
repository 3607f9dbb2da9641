#include "drivers/sim/recording.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <vector>

#include "drivers/sim/sim_drivers.h"
#include "tests/drivers/sim/test_world.h"
#include "tests/support/temp_dir.h"

namespace ltnav::drivers::sim {
namespace {

constexpr engine::Duration kFrameTimeout = std::chrono::seconds(1);
constexpr int kFrames = 12;

// Writes `kFrames` frames of a turning robot in the test room to `path`.
std::vector<RecordedFrame> RecordRun(const std::string& path) {
  const World world = TestWorld();
  Simulator sim(world, SimulatorOptions{}, /*seed=*/9);
  SimCamera camera(sim);
  SimBase base(sim);
  RecordingWriter writer =
      RecordingWriter::Create(path, {world.name, 9, "", camera.rate_hz()})
          .value();
  std::vector<RecordedFrame> frames;
  for (int i = 0; i < kFrames; ++i) {
    EXPECT_TRUE(base.Send({0.3, 0.4}).has_value());
    RecordedFrame f{camera.Next(kFrameTimeout).value(), camera.last_truth()};
    EXPECT_TRUE(writer.Write(f.observation, f.truth).has_value());
    frames.push_back(std::move(f));
  }
  EXPECT_TRUE(writer.Close().has_value());
  return frames;
}

TEST(Recording, RoundTripsEveryFrameBitForBit) {
  test::TempDir dir;
  const std::vector<RecordedFrame> written = RecordRun(dir.File("run.ltobs"));

  RecordingReader reader = RecordingReader::Open(dir.File("run.ltobs")).value();
  std::vector<RecordedFrame> read;
  RecordedFrame f;
  while (reader.Next(f).value()) read.push_back(f);

  EXPECT_EQ(reader.header().world, "test-room");
  EXPECT_EQ(reader.header().seed, 9u);
  EXPECT_EQ(reader.header().rate_hz, 5.0);
  ASSERT_EQ(read.size(), written.size());
  for (size_t i = 0; i < read.size(); ++i) {
    const RecordedFrame& a = written[i];
    const RecordedFrame& b = read[i];
    EXPECT_EQ(a.observation.stamp, b.observation.stamp);
    EXPECT_EQ(a.truth.world_from_body.x_m, b.truth.world_from_body.x_m);
    EXPECT_EQ(a.truth.world_from_body.yaw_rad, b.truth.world_from_body.yaw_rad);
    EXPECT_EQ(a.truth.odom_from_body.y_m, b.truth.odom_from_body.y_m);
    ASSERT_EQ(a.observation.landmarks.size(), b.observation.landmarks.size());
    for (size_t j = 0; j < a.observation.landmarks.size(); ++j) {
      EXPECT_EQ(a.observation.landmarks[j].bearing_in_body,
                b.observation.landmarks[j].bearing_in_body);
      EXPECT_EQ(a.observation.landmarks[j].descriptor,
                b.observation.landmarks[j].descriptor);
      EXPECT_EQ(a.truth.landmarks[j].landmark_id,
                b.truth.landmarks[j].landmark_id);
      EXPECT_EQ(a.truth.landmarks[j].descriptor_id,
                b.truth.landmarks[j].descriptor_id);
      EXPECT_EQ(a.truth.landmarks[j].range_m, b.truth.landmarks[j].range_m);
    }
  }
  EXPECT_GT(read.back().observation.landmarks.size(), 0u);
}

TEST(Recording, TruncatedFileIsAnErrorNamingTheFrame) {
  test::TempDir dir;
  const std::string path = dir.File("run.ltobs");
  RecordRun(path);
  std::filesystem::resize_file(path, std::filesystem::file_size(path) - 10);

  RecordingReader reader = RecordingReader::Open(path).value();
  RecordedFrame f;
  engine::Result<bool> more = true;
  int frames = 0;
  while (more.has_value() && *more) {
    more = reader.Next(f);
    if (more.has_value() && *more) ++frames;
  }

  ASSERT_FALSE(more.has_value());
  EXPECT_EQ(frames, kFrames - 1);
  EXPECT_NE(more.error().message.find("frame 11 is truncated"),
            std::string::npos)
      << more.error().message;
}

TEST(Recording, OtherFilesAreNotRecords) {
  test::TempDir dir;
  std::ofstream(dir.File("notes.txt")) << "hello, this is not a record";

  const engine::Result<RecordingReader> reader =
      RecordingReader::Open(dir.File("notes.txt"));
  const engine::Result<RecordingReader> missing =
      RecordingReader::Open(dir.File("none"));

  ASSERT_FALSE(reader.has_value());
  EXPECT_EQ(reader.error().code, engine::ErrorCode::kInvalidArgument);
  ASSERT_FALSE(missing.has_value());
  EXPECT_EQ(missing.error().code, engine::ErrorCode::kNotFound);
}

}  // namespace
}  // namespace ltnav::drivers::sim
