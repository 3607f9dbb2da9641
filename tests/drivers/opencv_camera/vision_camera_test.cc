#include "drivers/opencv_camera/vision_camera.h"

#include <gtest/gtest.h>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <cmath>
#include <string>

#include "tests/support/temp_dir.h"

namespace ltnav::drivers {
namespace {

using std::chrono::milliseconds;

constexpr size_t kMinLandmarks = 50;

// A 474×474 ring: textured bright disc, dark centre, dark surround.
cv::Mat SyntheticRing(uint64_t seed) {
  cv::Mat image(474, 474, CV_8UC1, cv::Scalar(15));
  cv::circle(image, {237, 237}, 220, cv::Scalar(170), cv::FILLED);
  cv::RNG rng(seed);
  for (int i = 0; i < 3000; ++i) {
    const double r = rng.uniform(70.0, 210.0), a = rng.uniform(0.0, 6.283);
    cv::circle(image,
               cv::Point(static_cast<int>(237 + r * std::cos(a)),
                         static_cast<int>(237 + r * std::sin(a))),
               rng.uniform(2, 5), cv::Scalar(rng.uniform(60, 256)), cv::FILLED);
  }
  cv::circle(image, {237, 237}, 55, cv::Scalar(10), cv::FILLED);
  return image;
}

TEST(VisionCamera, TurnsReplayedRingImagesIntoStampedObservations) {
  test::TempDir dir;
  cv::imwrite(dir.File("a.png"), SyntheticRing(1));
  cv::imwrite(dir.File("b.png"), SyntheticRing(2));
  ManualClock clock;
  auto camera = std::move(OpenVisionCamera(
      {.input = dir.path(), .rate_hz = 5.0, .paced = false}, clock)).value();

  const auto first = camera->Next(milliseconds(0));
  const auto second = camera->Next(milliseconds(0));
  const auto end = camera->Next(milliseconds(0));

  ASSERT_TRUE(first.has_value()) << first.error().message;
  ASSERT_TRUE(second.has_value()) << second.error().message;
  EXPECT_GE(first->landmarks.size(), kMinLandmarks);
  EXPECT_EQ(second->stamp - first->stamp, milliseconds(200));
  for (const auto& l : first->landmarks) {
    EXPECT_NEAR(l.bearing_in_body.norm(), 1.0, 1e-12);
  }
  ASSERT_FALSE(end.has_value());
  EXPECT_EQ(end.error().code, engine::ErrorCode::kUnavailable);
  EXPECT_DOUBLE_EQ(camera->rate_hz(), 5.0);
}

TEST(VisionCamera, RejectsABadCalibrationWhenOpened) {
  test::TempDir dir;
  cv::imwrite(dir.File("a.png"), SyntheticRing(1));
  ManualClock clock;

  const auto camera = OpenVisionCamera(
      {.input = dir.path(), .calibration_json = "{\"format\": \"other\"}"}, clock);

  ASSERT_FALSE(camera.has_value());
  EXPECT_EQ(camera.error().pointer, "/format");
}

}  // namespace
}  // namespace ltnav::drivers
