#include "drivers/camera/image_source.h"

#include <gtest/gtest.h>

#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>
#include <string>

#include "tests/support/temp_dir.h"

namespace ltnav::drivers {
namespace {

using engine::Duration;
using engine::ErrorCode;
using std::chrono::milliseconds;

constexpr int kVideoFrames = 5;

// Image i has every pixel at 10·i, so the order can be read back.
void WriteImages(const std::string& dir, int count) {
  for (int i = 0; i < count; ++i) {
    cv::imwrite(dir + "/frame_" + std::to_string(i) + ".png",
                cv::Mat(20, 30, CV_8UC1, cv::Scalar(10 * i)));
  }
  std::ofstream(dir + "/notes.txt") << "not an image";
}

// A short MJPEG video (OpenCV's built-in writer: no codec needed).
std::string WriteVideo(const std::string& dir) {
  const std::string path = dir + "/clip.avi";
  cv::VideoWriter writer(path, cv::CAP_OPENCV_MJPEG,
                         cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 10.0,
                         cv::Size(64, 48), /*isColor=*/true);
  EXPECT_TRUE(writer.isOpened());
  for (int i = 0; i < kVideoFrames; ++i) {
    writer.write(cv::Mat(48, 64, CV_8UC3, cv::Scalar(40 * i, 0, 0)));
  }
  return path;
}

TEST(ReplaySource, ReplaysFolderInNameOrderStampedAtTheRate) {
  test::TempDir dir;
  WriteImages(dir.path(), 3);
  ManualClock clock;
  auto source =
      std::move(
          ReplaySource::Open(
              {.path = dir.path(), .rate_hz = 10.0, .paced = false}, clock))
          .value();

  for (int i = 0; i < 3; ++i) {
    const engine::Result<CameraImage> image = source->Grab(milliseconds(0));
    ASSERT_TRUE(image.has_value()) << image.error().message;
    EXPECT_EQ(image->image.at<uint8_t>(0, 0), 10 * i);
    EXPECT_EQ(image->stamp.time_since_epoch(), milliseconds(100 * i));
  }
  const engine::Result<CameraImage> end = source->Grab(milliseconds(0));
  ASSERT_FALSE(end.has_value());
  EXPECT_EQ(end.error().code, ErrorCode::kUnavailable);
}

TEST(ReplaySource, LoopsBackToTheFirstImage) {
  test::TempDir dir;
  WriteImages(dir.path(), 2);
  ManualClock clock;
  auto source =
      std::move(ReplaySource::Open(
                    {.path = dir.path(), .loop = true, .paced = false}, clock))
          .value();

  for (int i = 0; i < 2; ++i)
    ASSERT_TRUE(source->Grab(milliseconds(0)).has_value());
  const engine::Result<CameraImage> again = source->Grab(milliseconds(0));

  ASSERT_TRUE(again.has_value());
  EXPECT_EQ(again->image.at<uint8_t>(0, 0), 0);
}

TEST(ReplaySource, PacedReplayWaitsForTheClock) {
  test::TempDir dir;
  WriteImages(dir.path(), 2);
  ManualClock clock;
  auto source = std::move(ReplaySource::Open(
                              {.path = dir.path(), .rate_hz = 10.0}, clock))
                    .value();
  ASSERT_TRUE(source->Grab(milliseconds(0)).has_value());

  const engine::Result<CameraImage> early = source->Grab(milliseconds(0));
  clock.Advance(milliseconds(100));
  const engine::Result<CameraImage> due = source->Grab(milliseconds(0));

  ASSERT_FALSE(early.has_value());
  EXPECT_EQ(early.error().code, ErrorCode::kDeadlineExceeded);
  ASSERT_TRUE(due.has_value());
  EXPECT_EQ(due->stamp.time_since_epoch(), milliseconds(100));
}

TEST(ReplaySource, RejectsMissingPathEmptyFolderAndBadRate) {
  test::TempDir dir;
  ManualClock clock;

  const auto missing =
      ReplaySource::Open({.path = dir.path() + "/none"}, clock);
  const auto empty = ReplaySource::Open({.path = dir.path()}, clock);
  const auto rate =
      ReplaySource::Open({.path = dir.path(), .rate_hz = 0.0}, clock);

  ASSERT_FALSE(missing.has_value());
  EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
  ASSERT_FALSE(empty.has_value());
  EXPECT_EQ(empty.error().code, ErrorCode::kInvalidArgument);
  ASSERT_FALSE(rate.has_value());
  EXPECT_EQ(rate.error().pointer, "/rate_hz");
}

TEST(ReplaySource, ReplaysAVideoFileToItsEnd) {
  test::TempDir dir;
  const std::string video = WriteVideo(dir.path());
  ManualClock clock;
  auto source =
      std::move(ReplaySource::Open({.path = video, .paced = false}, clock))
          .value();

  int frames = 0;
  while (source->Grab(milliseconds(0)).has_value()) ++frames;

  EXPECT_EQ(frames, kVideoFrames);
}

TEST(CaptureSource, ReconnectsWhenTheStreamEnds) {
  test::TempDir dir;
  // A file opened as a capture "URL": it ends like a dropped stream.
  const std::string video = WriteVideo(dir.path());
  ManualClock clock;
  auto source =
      std::move(CaptureSource::Create({.device = video}, clock)).value();

  int frames = 0;
  for (int i = 0; i < kVideoFrames + 2; ++i) {
    frames += source->Grab(milliseconds(0)).has_value();
  }

  EXPECT_EQ(frames, kVideoFrames + 2);
  EXPECT_EQ(source->connections(), 2);
}

TEST(CaptureSource, RetriesAMissingDeviceOncePerPeriod) {
  test::TempDir dir;
  ManualClock clock;
  auto source = std::move(CaptureSource::Create(
                              {.device = dir.path() + "/no-camera.avi",
                               .reconnect_period = std::chrono::seconds(1)},
                              clock))
                    .value();

  const engine::Result<CameraImage> first = source->Grab(milliseconds(0));
  const engine::Result<CameraImage> soon = source->Grab(milliseconds(0));
  WriteVideo(dir.path());  // not this path: still missing
  clock.Advance(std::chrono::seconds(1));
  const engine::Result<CameraImage> later = source->Grab(milliseconds(0));

  ASSERT_FALSE(first.has_value());
  EXPECT_EQ(first.error().code, ErrorCode::kUnavailable);
  ASSERT_FALSE(soon.has_value());
  EXPECT_NE(soon.error().message.find("waiting to reconnect"),
            std::string::npos);
  ASSERT_FALSE(later.has_value());
  EXPECT_NE(later.error().message.find("cannot open"), std::string::npos);
  EXPECT_EQ(source->connections(), 0);
}

}  // namespace
}  // namespace ltnav::drivers
