#include "engine/vision/ring_estimator.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>
#include <vector>

#include "tests/support/shared_data.h"

namespace ltnav::engine {
namespace {

// A hand-measured rim (see RimTruth) is known to about a pixel; the
// estimate must land within these fractions of the radius.
constexpr double kCentreTolFraction = 0.02;
constexpr double kRadiusTolFraction = 0.015;
constexpr double kSyntheticTolPx = 1.5;

RingEstimateOptions NoMargin() {
  RingEstimateOptions o;
  o.margin_fraction = 0.0;
  return o;
}

// A bright textured disc with a dark centre on a dark background.
cv::Mat SyntheticRing(cv::Size size, cv::Point2d centre, double outer,
                      double inner) {
  cv::Mat image(size, CV_8UC1, cv::Scalar(20));
  cv::RNG rng(/*state=*/3);
  for (int v = 0; v < size.height; ++v) {
    for (int u = 0; u < size.width; ++u) {
      const double r = std::hypot(u + 0.5 - centre.x, v + 0.5 - centre.y);
      if (r < outer && r >= inner) {
        image.at<uint8_t>(v, u) =
            static_cast<uint8_t>(150 + rng.uniform(0, 80));
      }
    }
  }
  return image;
}

TEST(RingEstimator, FindsSyntheticRingCentreAndRadii) {
  const cv::Point2d centre(250.3, 229.8);
  const cv::Mat image = SyntheticRing({474, 474}, centre, 200.0, 50.0);

  const Result<RingCalibration> c = EstimateRingCalibration(image, NoMargin());

  ASSERT_TRUE(c.has_value()) << c.error().message;
  EXPECT_NEAR(c->centre_x_px, centre.x, kSyntheticTolPx);
  EXPECT_NEAR(c->centre_y_px, centre.y, kSyntheticTolPx);
  EXPECT_NEAR(c->outer_radius_px, 200.0, kSyntheticTolPx);
  EXPECT_NEAR(c->inner_radius_px, 50.0, kSyntheticTolPx);
}

TEST(RingEstimator, FailsOnImageWithoutDisc) {
  cv::Mat flat(300, 400, CV_8UC1, cv::Scalar(90));
  cv::Mat empty;

  const Result<RingCalibration> a = EstimateRingCalibration(flat);
  const Result<RingCalibration> b = EstimateRingCalibration(empty);

  ASSERT_FALSE(a.has_value());
  EXPECT_EQ(a.error().code, ErrorCode::kFailedPrecondition);
  ASSERT_FALSE(b.has_value());
  EXPECT_EQ(b.error().code, ErrorCode::kInvalidArgument);
}

// Rims read by hand from intensity profiles through the centre of the first
// image of each set (the half-way crossing between disc and background):
//   VMRImage1   row 385: rim at x = 65 and 969   -> centre x 517, r 452
//               (the image clips the disc at top and bottom: no y truth)
//   imgMei_001  row 522: x = 289.5, 995; column 643: y = 169, 875
//               -> centre (642, 522), r 353
//   KaidanOmni2 column 325: y = 23.5, 470; row 246: x = 548.6 (the left
//               rim there borders dark scene content)
//               -> centre (325.4, 246.7), r 223.2
// Camera and mirror are one rigid rig within a set (VMR's rig also turns
// about its axis between shots), so every image of a set has this rim. The
// checkerboard sometimes covers the rim (VMRImage2, 8, 9): the estimate from
// one image may then be off, so the test asks for most images of a set and
// for the set's median. Kaidan's mirror sits in a dark ring inside a bright
// housing: two circular edges, of which the estimate must take the inner
// one (the bright-to-dark step on the grey image decides). mini_omni (no
// dark surround) and copies of every set are in ring_rims_test.cc, against
// tests/data/rims.
struct RimTruth {
  const char* folder;
  const char* prefix;
  int first, last;
  double centre_x_px, centre_y_px;  // y < 0: not measured
  double radius_px;
};

constexpr double kMinFractionOnTruth = 0.7;

double Median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

class RingEstimatorReal : public ::testing::TestWithParam<RimTruth> {};

TEST_P(RingEstimatorReal, MatchesHandMeasuredRimOnMostImagesOfTheSet) {
  if (!test::HaveCatadioptricSamples()) GTEST_SKIP() << test::kNoSamplesMessage;
  const RimTruth& truth = GetParam();
  const double centre_tol = kCentreTolFraction * truth.radius_px;
  const double radius_tol = kRadiusTolFraction * truth.radius_px;
  std::vector<double> xs, ys, rs;
  int on_truth = 0;
  int refused = 0;

  for (int i = truth.first; i <= truth.last; ++i) {
    const std::string name =
        std::string(truth.prefix) + std::to_string(i) + ".jpg";
    const cv::Mat image = cv::imread(
        (test::CatadioptricSamplesDir() / truth.folder / name).string(),
        cv::IMREAD_GRAYSCALE);
    ASSERT_FALSE(image.empty()) << name;
    const Result<RingCalibration> c =
        EstimateRingCalibration(image, NoMargin());
    // A rim the estimate cannot trust is refused, never guessed: it counts
    // as off the truth.
    if (!c) {
      EXPECT_EQ(c.error().code, ErrorCode::kFailedPrecondition) << name;
      ++refused;
      continue;
    }
    xs.push_back(c->centre_x_px);
    ys.push_back(c->centre_y_px);
    rs.push_back(c->outer_radius_px);
    const bool y_ok = truth.centre_y_px < 0.0 ||
                      std::abs(c->centre_y_px - truth.centre_y_px) < centre_tol;
    on_truth += std::abs(c->centre_x_px - truth.centre_x_px) < centre_tol &&
                y_ok &&
                std::abs(c->outer_radius_px - truth.radius_px) < radius_tol;
  }

  EXPECT_GE(on_truth, kMinFractionOnTruth * (xs.size() + refused));
  EXPECT_EQ(on_truth, static_cast<int>(xs.size()))
      << "every accepted rim is right";
  EXPECT_NEAR(Median(xs), truth.centre_x_px, centre_tol);
  if (truth.centre_y_px >= 0.0) {
    EXPECT_NEAR(Median(ys), truth.centre_y_px, centre_tol);
  }
  EXPECT_NEAR(Median(rs), truth.radius_px, radius_tol);
}

INSTANTIATE_TEST_SUITE_P(
    Mirrors, RingEstimatorReal,
    ::testing::Values(
        RimTruth{"vmr", "VMRImage", 0, 9, 517.0, -1.0, 452.0},
        RimTruth{"mei_parabolic", "imgMei_00", 1, 9, 642.0, 522.0, 353.0},
        RimTruth{"kaidan_omni", "KaidanOmni", 1, 17, 325.4, 246.7, 223.2}));

}  // namespace
}  // namespace ltnav::engine
