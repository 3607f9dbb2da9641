#include "drivers/vision_tools/image_pair_estimate.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "drivers/vision_tools/vision_bench.h"
#include "engine/common/angles.h"
#include "tests/support/temp_dir.h"

namespace ltnav::drivers {
namespace {

constexpr double kYawTolRad = 0.5 * engine::kPi / 180.0;

// A 474×474 ring: textured bright disc, dark centre, dark surround.
cv::Mat SyntheticRing() {
  cv::Mat image(474, 474, CV_8UC1, cv::Scalar(15));
  cv::circle(image, {237, 237}, 220, cv::Scalar(170), cv::FILLED);
  cv::RNG rng(/*state=*/9);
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

TEST(EstimateImagePair, RotatedRingGivesTheYaw) {
  test::TempDir dir;
  const cv::Mat ring = SyntheticRing();
  cv::Mat rotated;
  cv::warpAffine(ring, rotated,
                 cv::getRotationMatrix2D({236.5f, 236.5f}, 40.0, 1.0),
                 ring.size());
  cv::imwrite(dir.File("a.png"), ring);
  cv::imwrite(dir.File("b.png"), rotated);

  const auto e = EstimateImagePair(
      {.reference_path = dir.File("a.png"), .current_path = dir.File("b.png")});

  ASSERT_TRUE(e.has_value()) << e.error().message;
  ASSERT_TRUE(e->estimate.has_rotation());
  const Eigen::Matrix3d& r = e->estimate.reference_from_current;
  EXPECT_NEAR(std::atan2(r(1, 0), r(0, 0)), -engine::DegToRad(40.0),
              kYawTolRad);
  EXPECT_GT(e->matches, 0);
}

TEST(CalibrateRingImage, FindsTheRimAndWritesAPreview) {
  test::TempDir dir;
  cv::imwrite(dir.File("ring.png"), SyntheticRing());

  const auto ring =
      CalibrateRingImage(dir.File("ring.png"), dir.File("preview.png"));

  ASSERT_TRUE(ring.has_value()) << ring.error().message;
  // The disc of radius 220 around pixel (237, 237): continuous centre 237.5.
  EXPECT_NEAR(ring->centre_x_px, 237.5, 2.0);
  EXPECT_NEAR(ring->centre_y_px, 237.5, 2.0);
  EXPECT_NEAR(ring->outer_radius_px, 220.0, 0.05 * 220.0);
  const cv::Mat preview = cv::imread(dir.File("preview.png"));
  ASSERT_FALSE(preview.empty());
  // The image, and below it the 720 x 172 panorama core scaled to its width.
  EXPECT_EQ(preview.cols, 474);
  EXPECT_EQ(preview.rows,
            474 + static_cast<int>(std::lround(172.0 * 474 / 720)));
}

TEST(CalibrateRingImage, AnImageWithoutAMirrorIsExplainedNotGuessed) {
  test::TempDir dir;
  cv::imwrite(dir.File("grey.png"),
              cv::Mat(300, 400, CV_8UC1, cv::Scalar(128)));

  const auto ring = CalibrateRingImage(dir.File("grey.png"));

  ASSERT_FALSE(ring.has_value());
  EXPECT_EQ(ring.error().code, engine::ErrorCode::kFailedPrecondition);
  EXPECT_FALSE(ring.error().message.empty());
}

TEST(EstimateImagePair, MissingImageIsNotFound) {
  test::TempDir dir;

  const auto e = EstimateImagePair({.reference_path = dir.File("none.png"),
                                    .current_path = dir.File("none.png")});

  ASSERT_FALSE(e.has_value());
  EXPECT_EQ(e.error().code, engine::ErrorCode::kNotFound);
}

TEST(RunVisionBench, ReportsEveryStageOnSyntheticRings) {
  test::TempDir dir;
  cv::imwrite(dir.File("a.png"), SyntheticRing());
  SteadyClock clock;

  const auto report = RunVisionBench(
      {.input_dir = dir.path(), .frames = 3, .warmup_frames = 1}, clock);

  ASSERT_TRUE(report.has_value()) << report.error().message;
  EXPECT_EQ(report->frames, 3);
  EXPECT_EQ(report->image_width_px, 474);
  EXPECT_EQ(report->panorama_width_px, 752);
  EXPECT_GT(report->median_features, 0.0);
  // The same image each frame: every landmark matches itself.
  EXPECT_GT(report->median_matches, 0.5 * report->median_features);
  EXPECT_GT(report->fps, 0.0);
}

}  // namespace
}  // namespace ltnav::drivers
