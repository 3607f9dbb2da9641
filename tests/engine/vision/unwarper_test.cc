#include "engine/vision/unwarper.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <cmath>

#include "engine/common/angles.h"

namespace ltnav::engine {
namespace {

constexpr double kPixelTol = 1.0;

Panorama DefaultPanorama() { return *Panorama::Create(Panorama::Options{}); }

// A dark ring image with one bright dot where `calibration` sees the
// bearing (azimuth, elevation).
cv::Mat RingWithDot(const RingCalibration& c, double azimuth_rad,
                    double elevation_rad) {
  cv::Mat image(c.image_height_px, c.image_width_px, CV_8UC1, cv::Scalar(0));
  const double radius = c.RadiusAtElevation(elevation_rad);
  const double phi = c.forward_image_angle_rad +
                     (c.azimuth_counter_clockwise ? 1.0 : -1.0) * azimuth_rad;
  const cv::Point2d centre(c.centre_x_px + radius * std::cos(phi) - 0.5,
                           c.centre_y_px - radius * std::sin(phi) - 0.5);
  cv::circle(image, cv::Point(static_cast<int>(std::lround(centre.x * 16)),
                              static_cast<int>(std::lround(centre.y * 16))),
             3 * 16, cv::Scalar(255), cv::FILLED, cv::LINE_AA, /*shift=*/4);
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

    const PanoramaPixel want = *p.PixelFromBearing(BearingFromAzEl(azimuth, elevation));
    const cv::Point2d got = BrightCentroid(
        out, cv::Rect(static_cast<int>(want.column) - 20,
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
  EXPECT_EQ(cv::norm(out(cv::Rect(16, 0, p.core_width_px(), p.height_px())), core,
                     cv::NORM_INF),
            0.0);
}

}  // namespace
}  // namespace ltnav::engine
