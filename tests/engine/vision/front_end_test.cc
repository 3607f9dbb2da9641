#include "engine/vision/front_end.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <utility>
#include <vector>

#include "engine/common/angles.h"
#include "engine/vision/matcher.h"
#include "engine/vision/ring_estimator.h"
#include "tests/support/shared_data.h"

namespace ltnav::engine {
namespace {

// Real images (a): a ring image rotated about its centre by a known
// angle must give that yaw within 0.5°. Here the yaw is the circular median
// of the matched landmarks' azimuth differences (the front-end's part); the
// Z∞ version of the same check waits for engine/zinf.
constexpr double kYawTolRad = 0.5 * kPi / 180.0;
constexpr size_t kMinMatches = 100;

cv::Mat ReadSample(const char* folder, const char* name) {
  return cv::imread((test::CatadioptricSamplesDir() / folder / name).string(),
                    cv::IMREAD_GRAYSCALE);
}

double MedianYaw(const Observation& reference, const Observation& current,
                 size_t* match_count) {
  const std::vector<DescriptorMatch> matches =
      MatchLandmarks(reference.landmarks, current.landmarks, MatchOptions{});
  std::vector<double> yaws;
  for (const DescriptorMatch& m : matches) {
    yaws.push_back(AngleDiff(
        AzElFromBearing(current.landmarks[m.current_index].bearing_in_body)
            .azimuth_rad,
        AzElFromBearing(reference.landmarks[m.reference_index].bearing_in_body)
            .azimuth_rad));
  }
  *match_count = matches.size();
  return yaws.empty() ? 0.0 : CircularMedian(yaws);
}

VisionFrontEnd FrontEndFor(const cv::Mat& image) {
  Result<RingCalibration> ring = EstimateRingCalibration(image);
  EXPECT_TRUE(ring.has_value()) << ring.error().message;
  FrontEndOptions options;
  options.ring = *ring;
  Result<VisionFrontEnd> f = VisionFrontEnd::Create(options);
  EXPECT_TRUE(f.has_value()) << f.error().message;
  return std::move(f).value();
}

TEST(VisionFrontEnd, RejectsImageThatDoesNotFitTheCalibration) {
  FrontEndOptions options;
  options.ring = RingCalibration{};
  VisionFrontEnd f = std::move(VisionFrontEnd::Create(options)).value();

  const Result<Observation> o =
      f.Process(cv::Mat(100, 100, CV_8UC1, cv::Scalar(0)), Timestamp{});

  ASSERT_FALSE(o.has_value());
  EXPECT_EQ(o.error().code, ErrorCode::kInvalidArgument);
}

TEST(VisionFrontEnd, RealRingRotatedAboutItsCentreGivesThatYaw) {
  if (!test::HaveCatadioptricSamples()) GTEST_SKIP() << test::kNoSamplesMessage;
  // Mei's parabolic mirror: the whole disc stays in view when rotated.
  const cv::Mat image = ReadSample("mei_parabolic", "imgMei_001.jpg");
  ASSERT_FALSE(image.empty());
  VisionFrontEnd front_end = FrontEndFor(image);
  const RingCalibration ring = *EstimateRingCalibration(image);
  const Observation reference = *front_end.Process(image, Timestamp{});

  for (double angle_deg = 7.5; angle_deg < 360.0; angle_deg += 30.0) {
    // Counter-clockwise as displayed, about the ring centre (OpenCV
    // coordinates: pixel centres at integers).
    const cv::Mat rotation = cv::getRotationMatrix2D(
        cv::Point2f(static_cast<float>(ring.centre_x_px - 0.5),
                    static_cast<float>(ring.centre_y_px - 0.5)),
        angle_deg, 1.0);
    cv::Mat rotated;
    cv::warpAffine(image, rotated, rotation, image.size(), cv::INTER_LINEAR);
    const Observation current = *front_end.Process(rotated, Timestamp{});
    size_t matches = 0;

    const double yaw = MedianYaw(reference, current, &matches);

    // The calibration is counter-clockwise: image rotation = azimuth shift.
    EXPECT_NEAR(AngleDiff(yaw, DegToRad(angle_deg)), 0.0, kYawTolRad)
        << "angle " << angle_deg << "°, " << matches << " matches";
    EXPECT_GE(matches, kMinMatches) << "angle " << angle_deg;
  }
}

TEST(VisionFrontEnd, RealStaticCameraWithMovedBoardGivesZeroYaw) {
  if (!test::HaveCatadioptricSamples()) GTEST_SKIP() << test::kNoSamplesMessage;
  const cv::Mat first = ReadSample("mei_parabolic", "imgMei_001.jpg");
  const cv::Mat second = ReadSample("mei_parabolic", "imgMei_005.jpg");
  ASSERT_FALSE(first.empty());
  ASSERT_FALSE(second.empty());
  VisionFrontEnd front_end = FrontEndFor(first);
  const Observation a = *front_end.Process(first, Timestamp{});
  const Observation b = *front_end.Process(second, Timestamp{});
  size_t matches = 0;

  const double yaw = MedianYaw(a, b, &matches);

  EXPECT_NEAR(yaw, 0.0, kYawTolRad) << matches << " matches";
  EXPECT_GE(matches, kMinMatches);
}

}  // namespace
}  // namespace ltnav::engine
