#include "engine/vision/features.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>
#include <utility>
#include <vector>

#include "engine/common/angles.h"
#include "engine/vision/matcher.h"
#include "engine/vision/unwarper.h"

namespace ltnav::engine {
namespace {

constexpr double kYawTolRad = 0.1 * kPi / 180.0;
constexpr double kAzimuthAgreeRad = 0.01;  // a bit over one pixel
constexpr double kMinAgreeingFraction = 0.8;
constexpr int kAdaptFrames = 15;
constexpr int kSettledThreshold = 120;  // settles at ~130 for 300

Panorama DefaultPanorama() { return *Panorama::Create(Panorama::Options{}); }

// Near where the threshold settles on TexturedCore: the first frame then
// does not describe thousands of keypoints (the tests not about adaptation).
FeatureOptions SettledOptions() {
  FeatureOptions o;
  o.initial_threshold = kSettledThreshold;
  return o;
}

// A 360° core of random blobs, fixed seed.
cv::Mat TexturedCore(const Panorama& p, int blobs, uint64_t seed) {
  cv::Mat core(p.height_px(), p.core_width_px(), CV_8UC1, cv::Scalar(128));
  cv::RNG rng(seed);
  for (int i = 0; i < blobs; ++i) {
    const cv::Point centre(rng.uniform(0, core.cols),
                           rng.uniform(0, core.rows));
    cv::circle(core, centre, rng.uniform(2, 7), cv::Scalar(rng.uniform(0, 256)),
               cv::FILLED, cv::LINE_AA);
  }
  return core;
}

// Rotating the robot by yaw shifts the core circularly.
cv::Mat ShiftColumns(const cv::Mat& core, int columns) {
  cv::Mat out(core.size(), core.type());
  for (int c = 0; c < core.cols; ++c) {
    core.col(c).copyTo(out.col((c + columns + core.cols) % core.cols));
  }
  return out;
}

cv::Mat WithOverlap(const Panorama& p, const cv::Mat& core) {
  cv::Mat out;
  EXPECT_TRUE(Unwarper::ForPanorama(p)->Unwarp(core, out).has_value());
  return out;
}

std::vector<LandmarkObservation> Landmarks(FeatureExtractor& f,
                                           const cv::Mat& image) {
  std::vector<PanoramaFeature> features = f.Detect(image);
  f.Describe(image, features);
  return f.ToLandmarks(features);
}

TEST(FeatureExtractor, AdaptsThresholdTowardsTargetCount) {
  const Panorama p = DefaultPanorama();
  const cv::Mat image = WithOverlap(p, TexturedCore(p, 1500, 1));
  FeatureOptions o;
  o.target_count = 300;
  FeatureExtractor f = std::move(FeatureExtractor::Create(o, p)).value();
  const size_t first = f.Detect(image).size();
  size_t last = 0;

  for (int i = 0; i < kAdaptFrames; ++i) last = f.Detect(image).size();

  EXPECT_NE(f.threshold(), o.initial_threshold);
  EXPECT_GE(last, 0.7 * o.target_count) << "first frame " << first;
  EXPECT_LE(last, o.max_count_factor * o.target_count);
}

TEST(FeatureExtractor, KeepsOnlyCoreKeypoints) {
  const Panorama p = DefaultPanorama();
  const cv::Mat image = WithOverlap(p, TexturedCore(p, 1500, 2));
  FeatureExtractor f =
      std::move(FeatureExtractor::Create(SettledOptions(), p)).value();

  const std::vector<PanoramaFeature> features = f.Detect(image);

  ASSERT_FALSE(features.empty());
  const double overlap = p.options().overlap_px;
  for (const PanoramaFeature& x : features) {
    EXPECT_GE(x.pixel.column, overlap);
    EXPECT_LT(x.pixel.column, overlap + p.core_width_px());
  }
}

double MedianYaw(const std::vector<LandmarkObservation>& reference,
                 const std::vector<LandmarkObservation>& current,
                 const std::vector<DescriptorMatch>& matches,
                 double expected_rad, double* agreeing_fraction) {
  std::vector<double> yaws;
  int agree = 0;
  for (const DescriptorMatch& m : matches) {
    const double yaw = AngleDiff(
        AzElFromBearing(current[m.current_index].bearing_in_body).azimuth_rad,
        AzElFromBearing(reference[m.reference_index].bearing_in_body)
            .azimuth_rad);
    yaws.push_back(yaw);
    agree += std::abs(AngleDiff(yaw, expected_rad)) < kAzimuthAgreeRad;
  }
  *agreeing_fraction = matches.empty() ? 0.0 : double(agree) / matches.size();
  return CircularMedian(yaws);
}

TEST(FeatureExtractor, PanoramaYawShiftsMatchedBearingsByTheYaw) {
  const Panorama p = DefaultPanorama();
  const cv::Mat core = TexturedCore(p, 1500, 3);
  for (const bool upright : {true, false}) {
    FeatureOptions o = SettledOptions();
    o.upright = upright;
    FeatureExtractor f = std::move(FeatureExtractor::Create(o, p)).value();
    const int shift = 37;  // columns; azimuth falls to the right
    const double yaw = -shift * p.options().resolution_rad;

    const auto reference = Landmarks(f, WithOverlap(p, core));
    const auto current =
        Landmarks(f, WithOverlap(p, ShiftColumns(core, shift)));
    const auto matches = MatchLandmarks(reference, current, MatchOptions{});

    ASSERT_GT(matches.size(), 100u) << "upright " << upright;
    double agreeing = 0.0;
    EXPECT_NEAR(MedianYaw(reference, current, matches, yaw, &agreeing), yaw,
                kYawTolRad);
    EXPECT_GE(agreeing, kMinAgreeingFraction) << "upright " << upright;
  }
}

TEST(FeatureExtractor, SeamCrossingYawKeepsFeaturesAtTheSeam) {
  const Panorama p = DefaultPanorama();
  const cv::Mat core = TexturedCore(p, 1500, 4);
  FeatureExtractor f =
      std::move(FeatureExtractor::Create(SettledOptions(), p)).value();
  // Half a turn: what was at the image centre is now at the seam.
  const int shift = p.core_width_px() / 2;

  const auto reference = Landmarks(f, WithOverlap(p, core));
  const auto current = Landmarks(f, WithOverlap(p, ShiftColumns(core, shift)));
  const auto matches = MatchLandmarks(reference, current, MatchOptions{});

  int at_seam = 0;
  for (const DescriptorMatch& m : matches) {
    const double a =
        AzElFromBearing(current[m.current_index].bearing_in_body).azimuth_rad;
    at_seam += std::abs(AngleDiff(a, kPi)) < DegToRad(3.0);
  }
  int detected_at_seam = 0;
  for (const LandmarkObservation& l : current) {
    detected_at_seam +=
        std::abs(AngleDiff(AzElFromBearing(l.bearing_in_body).azimuth_rad,
                           kPi)) < DegToRad(3.0);
  }
  EXPECT_GT(at_seam, 0) << detected_at_seam << " of " << current.size();
}

TEST(FeatureOptions, RejectsInitialThresholdOutsideLimits) {
  FeatureOptions o;
  o.initial_threshold = 500;

  const Status s = o.Validate();

  ASSERT_FALSE(s.has_value());
  EXPECT_EQ(s.error().pointer, "/initial_threshold");
}

}  // namespace
}  // namespace ltnav::engine
