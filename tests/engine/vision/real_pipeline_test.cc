// Two real-image tests of the whole pipeline: ring image ->
// unwarp -> U-BRISK -> matching -> Z∞ (engine/zinf).

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <utility>
#include <vector>

#include "engine/common/angles.h"
#include "engine/geometry/bearing.h"
#include "engine/geometry/rotation.h"
#include "engine/vision/front_end.h"
#include "engine/vision/matcher.h"
#include "engine/vision/ring_estimator.h"
#include "engine/zinf/zinf_estimator.h"
#include "tests/support/shared_data.h"

namespace ltnav::engine {
namespace {

constexpr double kYawTolRad = 0.5 * kPi / 180.0;
constexpr double kStaticRotationTolRad = 0.5 * kPi / 180.0;
// A match whose bearings differ by more than this moved (or is wrong): in a
// static scene it can only be the board.
constexpr double kMovedRad = 2.0 * kPi / 180.0;

cv::Mat ReadSample(const char* folder, const char* name) {
  return cv::imread((test::CatadioptricSamplesDir() / folder / name).string(),
                    cv::IMREAD_GRAYSCALE);
}

struct Pipeline {
  RingCalibration ring;
  VisionFrontEnd front_end;
};

Pipeline PipelineFor(const cv::Mat& image) {
  const Result<RingCalibration> ring = EstimateRingCalibration(image);
  EXPECT_TRUE(ring.has_value()) << ring.error().message;
  FrontEndOptions options;
  options.ring = *ring;
  return Pipeline{*ring, std::move(VisionFrontEnd::Create(options)).value()};
}

std::vector<BearingMatch> Matched(const Observation& reference,
                                  const Observation& current) {
  std::vector<BearingMatch> out;
  for (const DescriptorMatch& m :
       MatchLandmarks(reference.landmarks, current.landmarks, MatchOptions{})) {
    BearingMatch b;
    b.bearing_in_reference =
        reference.landmarks[m.reference_index].bearing_in_body;
    b.bearing_in_current = current.landmarks[m.current_index].bearing_in_body;
    out.push_back(b);
  }
  return out;
}

double Yaw(const Eigen::Matrix3d& r) { return std::atan2(r(1, 0), r(0, 0)); }

TEST(RealPipeline, RingRotatedAboutItsCentreGivesThatYawFromZinf) {
  if (!test::HaveCatadioptricSamples()) GTEST_SKIP() << test::kNoSamplesMessage;
  const cv::Mat image = ReadSample("mei_parabolic", "imgMei_001.jpg");
  ASSERT_FALSE(image.empty());
  Pipeline p = PipelineFor(image);
  const Observation reference = *p.front_end.Process(image, Timestamp{});
  ZinfEstimator zinf(ZinfEstimator::Options{}, /*seed=*/1);

  for (double angle_deg = 7.5; angle_deg < 360.0; angle_deg += 30.0) {
    const cv::Mat rotation = cv::getRotationMatrix2D(
        cv::Point2f(static_cast<float>(p.ring.centre_x_px - 0.5),
                    static_cast<float>(p.ring.centre_y_px - 0.5)),
        angle_deg, 1.0);
    cv::Mat rotated;
    cv::warpAffine(image, rotated, rotation, image.size(), cv::INTER_LINEAR);
    const Observation current = *p.front_end.Process(rotated, Timestamp{});
    const std::vector<BearingMatch> matches = Matched(reference, current);

    const Result<ZinfEstimate> e = zinf.Estimate(matches);

    ASSERT_TRUE(e.has_value()) << e.error().message;
    ASSERT_TRUE(e->has_rotation())
        << "angle " << angle_deg << ": " << ZinfStatusName(e->status);
    // Counter-clockwise image rotation by θ turns current azimuths by +θ, so
    // reference_from_current turns them back by −θ.
    EXPECT_NEAR(AngleDiff(Yaw(e->reference_from_current), -DegToRad(angle_deg)),
                0.0, kYawTolRad)
        << "angle " << angle_deg << "°, " << matches.size() << " matches, "
        << e->far_inliers.size() << " far";
  }
}

TEST(RealPipeline, StaticCameraWithMovedBoardGivesNoMotionAndBoardOutliers) {
  if (!test::HaveCatadioptricSamples()) GTEST_SKIP() << test::kNoSamplesMessage;
  const cv::Mat first = ReadSample("mei_parabolic", "imgMei_001.jpg");
  const cv::Mat second = ReadSample("mei_parabolic", "imgMei_005.jpg");
  ASSERT_FALSE(first.empty());
  ASSERT_FALSE(second.empty());
  Pipeline p = PipelineFor(first);
  const Observation a = *p.front_end.Process(first, Timestamp{});
  const Observation b = *p.front_end.Process(second, Timestamp{});
  const std::vector<BearingMatch> matches = Matched(a, b);
  ZinfEstimator zinf(ZinfEstimator::Options{}, /*seed=*/1);

  const Result<ZinfEstimate> e = zinf.Estimate(matches);

  ASSERT_TRUE(e.has_value()) << e.error().message;
  EXPECT_EQ(e->status, ZinfStatus::kNoTranslation)
      << ZinfStatusName(e->status) << ", " << matches.size() << " matches, "
      << e->near_inliers.size() << " near";
  EXPECT_LT(RotationAngle(e->reference_from_current), kStaticRotationTolRad);
  std::vector<char> far(matches.size(), 0);
  for (int i : e->far_inliers) far[i] = 1;
  int moved = 0;
  for (size_t i = 0; i < matches.size(); ++i) {
    if (AngleBetween(matches[i].bearing_in_reference,
                     matches[i].bearing_in_current) < kMovedRad) {
      continue;
    }
    ++moved;
    EXPECT_FALSE(far[i]) << "moved match " << i << " taken as far";
  }
  EXPECT_GT(moved, 0) << "the board did not show up as moved matches";
}

}  // namespace
}  // namespace ltnav::engine
