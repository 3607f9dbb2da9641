#include "engine/vision/unwarper.h"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/imgproc.hpp>

#include "engine/common/angles.h"

namespace ltnav::engine {
namespace {

constexpr double kPixelTol = 1.0;

Panorama DefaultPanorama() { return *Panorama::Create(Panorama::Options{}); }

// A dark ring image with one bright dot where `calibration` sees the
// bearing (azimuth, elevation).
cv::Mat RingWithDot(const RingCalibration& c, double azimuth_rad,
                    double elevation_rad, double dot_radius_px = 3.0) {
  cv::Mat image(c.image_height_px, c.image_width_px, CV_8UC1, cv::Scalar(0));
  const double radius = c.RadiusAtElevation(elevation_rad);
  const double phi = c.forward_image_angle_rad +
                     (c.azimuth_counter_clockwise ? 1.0 : -1.0) * azimuth_rad;
  const cv::Point2d centre(c.centre_x_px + radius * std::cos(phi) - 0.5,
                           c.centre_y_px - radius * std::sin(phi) - 0.5);
  cv::circle(image,
             cv::Point(static_cast<int>(std::lround(centre.x * 16)),
                       static_cast<int>(std::lround(centre.y * 16))),
             static_cast<int>(std::lround(dot_radius_px * 16)), cv::Scalar(255),
             cv::FILLED, cv::LINE_AA, /*shift=*/4);
  return image;
}

cv::Point2d BrightCentroid(const cv::Mat& image, cv::Rect region) {
  const cv::Moments m = cv::moments(image(region), /*binaryImage=*/false);
  return {region.x + m.m10 / m.m00 + 0.5, region.y + m.m01 / m.m00 + 0.5};
}

TEST(Unwarper, DotAppearsAtItsBearingInThePanorama) {
  const Panorama p = DefaultPanorama();
  for (const bool ccw : {true, false}) {
    RingCalibration c;
    c.azimuth_counter_clockwise = ccw;
    c.forward_image_angle_rad = 0.3;
    const Result<Unwarper> u = Unwarper::ForRing(c, p);
    ASSERT_TRUE(u.has_value()) << u.error().message;
    const double azimuth = 1.1, elevation = 0.2;
    cv::Mat out;

    ASSERT_TRUE(u->Unwarp(RingWithDot(c, azimuth, elevation), out).has_value());

    const PanoramaPixel want =
        *p.PixelFromBearing(BearingFromAzEl(azimuth, elevation));
    const cv::Point2d got =
        BrightCentroid(out, cv::Rect(static_cast<int>(want.column) - 20,
                                     static_cast<int>(want.row) - 20, 40, 40));
    EXPECT_NEAR(got.x, want.column, kPixelTol) << "ccw " << ccw;
    EXPECT_NEAR(got.y, want.row, kPixelTol) << "ccw " << ccw;
    EXPECT_EQ(out.cols, p.width_px());
    EXPECT_EQ(out.rows, p.height_px());
  }
}

TEST(Unwarper, DotAtTheSeamAppearsInTheOverlapToo) {
  const Panorama p = DefaultPanorama();
  const RingCalibration c;
  const Unwarper u = *Unwarper::ForRing(c, p);
  // Just left of the seam (azimuth just below +π): core column ~4.
  const double azimuth = kPi - DegToRad(2.0);
  cv::Mat out;

  ASSERT_TRUE(u.Unwarp(RingWithDot(c, azimuth, 0.0), out).has_value());

  const PanoramaPixel core = *p.PixelFromBearing(BearingFromAzEl(azimuth, 0.0));
  const double twin = *p.SeamTwinColumn(core.column);
  const int row = static_cast<int>(core.row);
  EXPECT_GT(out.at<uint8_t>(row, static_cast<int>(core.column)), 100);
  EXPECT_GT(out.at<uint8_t>(row, static_cast<int>(twin)), 100);
}

// The default ring, `scale` times larger in pixels.
RingCalibration ScaledRing(double scale) {
  RingCalibration c;
  c.image_width_px = static_cast<int>(std::lround(c.image_width_px * scale));
  c.image_height_px = static_cast<int>(std::lround(c.image_height_px * scale));
  c.centre_x_px *= scale;
  c.centre_y_px *= scale;
  c.inner_radius_px *= scale;
  c.outer_radius_px *= scale;
  return c;
}

TEST(Unwarper, PaperSizeRingIsSampledAsItIs) {
  EXPECT_EQ(
      Unwarper::ForRing(RingCalibration{}, DefaultPanorama())->working_factor(),
      1);
}

TEST(Unwarper, LargeRingsGetAWorkingResolutionAndKeepTheirBearings) {
  const Panorama p = DefaultPanorama();
  for (const double scale : {2.0, 4.0, 10.8}) {
    const RingCalibration c = ScaledRing(scale);
    const Result<Unwarper> u = Unwarper::ForRing(c, p);
    ASSERT_TRUE(u.has_value()) << u.error().message;
    // The median sample spacing of the default ring is about 1.1 px.
    EXPECT_GE(u->working_factor(), static_cast<int>(std::floor(scale)))
        << scale;
    EXPECT_LE(u->working_factor(), 1.2 * scale) << scale;
    for (const double azimuth : {-2.0, 0.4, 2.9}) {
      const double elevation = 0.3;
      cv::Mat out;
      ASSERT_TRUE(
          u->Unwarp(RingWithDot(c, azimuth, elevation, 3.0 * scale), out)
              .has_value());
      const PanoramaPixel want =
          *p.PixelFromBearing(BearingFromAzEl(azimuth, elevation));
      const cv::Point2d got = BrightCentroid(
          out, cv::Rect(static_cast<int>(want.column) - 20,
                        static_cast<int>(want.row) - 20, 40, 40));
      EXPECT_NEAR(got.x, want.column, 0.5) << "scale " << scale;
      EXPECT_NEAR(got.y, want.row, 0.5) << "scale " << scale;
    }
  }
}

// A pattern finer than the panorama's samples must come out as its mean, not
// as an alias of it (what sparse bilinear samples of the ring make).
TEST(Unwarper, FinePatternOnALargeRingAveragesInsteadOfAliasing) {
  const RingCalibration c = ScaledRing(4.0);
  cv::Mat checker(c.image_height_px, c.image_width_px, CV_8UC1);
  for (int v = 0; v < checker.rows; ++v) {
    for (int x = 0; x < checker.cols; ++x) {
      checker.at<uint8_t>(v, x) = ((x + v) % 2) ? 255 : 0;
    }
  }
  cv::Mat out;
  ASSERT_TRUE(Unwarper::ForRing(c, DefaultPanorama())
                  ->Unwarp(checker, out)
                  .has_value());
  cv::Scalar mean, stddev;
  // Rows the ring sees (the default ring sees the whole panorama).
  cv::meanStdDev(out, mean, stddev);
  EXPECT_NEAR(mean[0], 127.5, 4.0);
  EXPECT_LT(stddev[0], 10.0);
}

TEST(Unwarper, PanoramaOfAnotherSizeIsResampledToTheCore) {
  const Panorama p = DefaultPanorama();
  const Unwarper u = *Unwarper::ForPanorama(p);
  // Twice the core: a bright column band at azimuth 0 (the core's middle).
  cv::Mat big(2 * p.height_px(), 2 * p.core_width_px(), CV_8UC1, cv::Scalar(0));
  big.colRange(p.core_width_px() - 4, p.core_width_px() + 4).setTo(255);
  cv::Mat out;
  ASSERT_TRUE(u.Unwarp(big, out).has_value());
  ASSERT_EQ(out.size(), cv::Size(p.width_px(), p.height_px()));
  const cv::Point2d got =
      BrightCentroid(out, cv::Rect(0, 0, out.cols, out.rows));
  EXPECT_NEAR(got.x, p.options().overlap_px + p.core_width_px() / 2.0, 0.5);
}

TEST(Unwarper, RejectsImageOfTheWrongSize) {
  const Unwarper u = *Unwarper::ForRing(RingCalibration{}, DefaultPanorama());
  cv::Mat out;

  const Status s = u.Unwarp(cv::Mat(480, 640, CV_8UC1, cv::Scalar(0)), out);

  ASSERT_FALSE(s.has_value());
  EXPECT_EQ(s.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(s.error().message.find("474x474"), std::string::npos);
}

TEST(Unwarper, CorePanoramaGetsTheSeamOverlapAdded) {
  const Panorama p = DefaultPanorama();
  const Unwarper u = *Unwarper::ForPanorama(p);
  cv::Mat core(p.height_px(), p.core_width_px(), CV_8UC1);
  cv::RNG(/*state=*/5).fill(core, cv::RNG::UNIFORM, 0, 256);
  cv::Mat out;

  ASSERT_TRUE(u.Unwarp(core, out).has_value());

  ASSERT_EQ(out.cols, p.width_px());
  for (const int column : {0, 5, 15, p.width_px() - 16, p.width_px() - 1}) {
    const int twin = static_cast<int>(*p.SeamTwinColumn(column + 0.5));
    EXPECT_EQ(cv::norm(out.col(column), out.col(twin), cv::NORM_INF), 0.0)
        << "column " << column;
  }
  EXPECT_EQ(cv::norm(out(cv::Rect(16, 0, p.core_width_px(), p.height_px())),
                     core, cv::NORM_INF),
            0.0);
}

}  // namespace
}  // namespace ltnav::engine
