// The front-end at any image size: each shared image set at 0.5×, 1×, 2× and
// 4× its native size, estimated against a re-encoded, slightly noised copy
// of itself (the identity) and against rotated copies (that yaw), within
// 0.2°. Slow (images up to 5120 × 4096): its own binary, label `vision`.

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <iterator>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "engine/common/angles.h"
#include "engine/geometry/rotation.h"
#include "engine/vision/front_end.h"
#include "engine/vision/matcher.h"
#include "engine/vision/ring_calibration.h"
#include "engine/vision/ring_estimator.h"
#include "engine/zinf/zinf_estimator.h"
#include "tests/support/shared_data.h"
#include "tests/support/source_dir.h"

namespace ltnav::engine {
namespace {

constexpr double kTolRad = 0.2 * kPi / 180.0;
constexpr double kNoiseGrey = 2.0;
constexpr int kJpegQuality = 90;

struct SampleSet {
  const char* folder;
  const char* file;
  // A calibration measured by hand (tests/engine/vision/data), or nullptr:
  // estimated from the image.
  const char* calibration;
};

// One image of each shared set.
const SampleSet kSets[] = {
    {"kaidan_omni", "KaidanOmni1.jpg", nullptr},
    {"vmr", "VMRImage0.jpg", nullptr},
    {"mei_parabolic", "imgMei_001.jpg", nullptr},
    {"mini_omni", "MiniOmni1.jpg", "mini_omni_ring.json"},
};

Result<RingCalibration> CalibrationFor(const SampleSet& set,
                                       const cv::Mat& image) {
  if (set.calibration == nullptr) return EstimateRingCalibration(image);
  std::ifstream in(ltnav::test::SourceDir() + "/tests/engine/vision/data/" +
                   set.calibration);
  const std::string text((std::istreambuf_iterator<char>(in)), {});
  return ParseRingCalibration(text);
}

RingCalibration Scaled(RingCalibration c, double scale, cv::Size size) {
  c.image_width_px = size.width;
  c.image_height_px = size.height;
  c.centre_x_px *= scale;
  c.centre_y_px *= scale;
  c.inner_radius_px *= scale;
  c.outer_radius_px *= scale;
  return c;
}

// Re-encoded as a JPEG, with Gaussian noise first (a second exposure).
cv::Mat NoisyCopy(const cv::Mat& image, int seed) {
  cv::Mat noise(image.size(), CV_16SC1);
  cv::RNG rng(seed);
  rng.fill(noise, cv::RNG::NORMAL, 0.0, kNoiseGrey);
  cv::Mat noisy;
  cv::add(image, noise, noisy, cv::noArray(), CV_8U);
  std::vector<uint8_t> jpeg;
  cv::imencode(".jpg", noisy, jpeg, {cv::IMWRITE_JPEG_QUALITY, kJpegQuality});
  return cv::imdecode(jpeg, cv::IMREAD_GRAYSCALE);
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

TEST(VisionAnySize, IdentityAndRotationAtHalfToFourTimesNativeSize) {
  if (!test::HaveCatadioptricSamples()) GTEST_SKIP() << test::kNoSamplesMessage;
  for (const SampleSet& set : kSets) {
    const cv::Mat native = cv::imread(
        (test::CatadioptricSamplesDir() / set.folder / set.file).string(),
        cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(native.empty()) << set.file;
    const Result<RingCalibration> ring = CalibrationFor(set, native);
    ASSERT_TRUE(ring.has_value()) << set.file << ": " << ring.error().message;
    for (const double scale : {0.5, 1.0, 2.0, 4.0}) {
      const std::string where =
          std::string(set.file) + " at " + std::to_string(scale) + "x";
      cv::Mat image;
      if (scale == 1.0) {
        image = native;
      } else {
        cv::resize(native, image, cv::Size(), scale, scale,
                   scale < 1.0 ? cv::INTER_AREA : cv::INTER_CUBIC);
      }
      FrontEndOptions options;
      options.ring = Scaled(*ring, scale, image.size());
      Result<VisionFrontEnd> front_end = VisionFrontEnd::Create(options);
      ASSERT_TRUE(front_end.has_value())
          << where << ": " << front_end.error().message;
      const Observation reference = *front_end->Process(image, Timestamp{});
      ZinfEstimator zinf(ZinfEstimator::Options{}, /*seed=*/1);

      const std::vector<BearingMatch> same = Matched(
          reference, *front_end->Process(NoisyCopy(image, 1), Timestamp{}));
      const ZinfEstimate e = *zinf.Estimate(same);
      ASSERT_TRUE(e.has_rotation()) << where << ": " << ZinfStatusName(e.status)
                                    << ", " << same.size() << " matches";
      EXPECT_GE(e.far_inliers.size(), same.size() / 2) << where;
      EXPECT_LT(RotationAngle(e.reference_from_current), kTolRad) << where;

      for (const double angle_deg : {23.0, -140.0}) {
        const cv::Mat turn = cv::getRotationMatrix2D(
            cv::Point2f(static_cast<float>(options.ring->centre_x_px - 0.5),
                        static_cast<float>(options.ring->centre_y_px - 0.5)),
            angle_deg, 1.0);
        cv::Mat rotated;
        cv::warpAffine(image, rotated, turn, image.size(), cv::INTER_LINEAR);
        const std::vector<BearingMatch> matches = Matched(
            reference, *front_end->Process(NoisyCopy(rotated, 2), Timestamp{}));
        const ZinfEstimate r = *zinf.Estimate(matches);
        ASSERT_TRUE(r.has_rotation())
            << where << ", " << angle_deg << "°: " << ZinfStatusName(r.status);
        // Counter-clockwise image rotation by θ: reference_from_current
        // turns current azimuths back by −θ.
        EXPECT_NEAR(
            AngleDiff(Yaw(r.reference_from_current), -DegToRad(angle_deg)), 0.0,
            kTolRad)
            << where << ", " << angle_deg << "°, " << matches.size()
            << " matches, " << r.far_inliers.size() << " far";
      }
    }
  }
}

}  // namespace
}  // namespace ltnav::engine
