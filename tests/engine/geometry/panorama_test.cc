#include "engine/geometry/panorama.h"

#include <gtest/gtest.h>

#include <cmath>

#include "engine/common/angles.h"

namespace ltnav::engine {
namespace {

constexpr double kPixelTol = 1e-9;
constexpr double kBearingTolRad = 1e-12;

Panorama DefaultPanorama() {
  Result<Panorama> p = Panorama::Create(Panorama::Options{});
  EXPECT_TRUE(p.has_value()) << p.error().message;
  return *p;
}

TEST(Panorama, DefaultIsThePapersImageWithOverlap) {
  const Panorama p = DefaultPanorama();

  EXPECT_EQ(p.core_width_px(), 720);
  EXPECT_EQ(p.height_px(), 172);
  EXPECT_EQ(p.width_px(), 720 + 2 * 16);
}

TEST(Panorama, CentreColumnLooksForwardAndLeftIsLeft) {
  const Panorama p = DefaultPanorama();
  const double row = p.height_px() / 2.0;

  const Bearing forward = p.BearingFromPixel({16 + 360.0, row});
  const Bearing left = p.BearingFromPixel({16 + 180.0, row});

  EXPECT_NEAR(AzElFromBearing(forward).azimuth_rad, 0.0, kBearingTolRad);
  EXPECT_NEAR(AzElFromBearing(left).azimuth_rad, kPi / 2, kBearingTolRad);
}

TEST(Panorama, PixelBearingRoundTripOverTheImage) {
  const Panorama p = DefaultPanorama();

  for (double c = 16.0; c < 16.0 + 720.0; c += 13.7) {
    for (double r = 0.0; r < p.height_px(); r += 7.3) {
      const std::optional<PanoramaPixel> back =
          p.PixelFromBearing(p.BearingFromPixel({c, r}));
      ASSERT_TRUE(back.has_value()) << c << ", " << r;
      EXPECT_NEAR(back->column, c, kPixelTol);
      EXPECT_NEAR(back->row, r, kPixelTol);
    }
  }
}

TEST(Panorama, BearingPixelRoundTripOverTheBand) {
  const Panorama p = DefaultPanorama();

  for (double a = -kPi; a < kPi; a += 0.173) {
    for (double e = DegToRad(-29.9); e < DegToRad(55.9); e += 0.11) {
      const Bearing l = BearingFromAzEl(a, e);
      const std::optional<PanoramaPixel> px = p.PixelFromBearing(l);
      ASSERT_TRUE(px.has_value()) << a << ", " << e;
      EXPECT_GE(px->column, 16.0);
      EXPECT_LT(px->column, 16.0 + 720.0);
      EXPECT_NEAR(AngleBetween(p.BearingFromPixel(*px), l), 0.0, 1e-12);
    }
  }
}

TEST(Panorama, OverlapColumnsRepeatTheColumnsAcrossTheSeam) {
  const Panorama p = DefaultPanorama();

  for (double c = 0.0; c < 2 * 16.0; c += 0.25) {
    const std::optional<double> twin = p.SeamTwinColumn(c);
    ASSERT_TRUE(twin.has_value()) << c;
    EXPECT_NEAR(std::abs(*twin - c), 720.0, kPixelTol);
    EXPECT_NEAR(AngleBetween(p.BearingFromPixel({c, 50.0}),
                             p.BearingFromPixel({*twin, 50.0})),
                0.0, kBearingTolRad);
    EXPECT_EQ(p.SeamTwinColumn(*twin), c);
  }
  EXPECT_FALSE(p.SeamTwinColumn(400.0).has_value());
}

TEST(Panorama, SeamMapsIntoTheCoreFromBothSides) {
  const Panorama p = DefaultPanorama();

  const std::optional<PanoramaPixel> just_left =
      p.PixelFromBearing(BearingFromAzEl(kPi - 1e-9, 0.0));
  const std::optional<PanoramaPixel> just_right =
      p.PixelFromBearing(BearingFromAzEl(-kPi + 1e-9, 0.0));

  ASSERT_TRUE(just_left && just_right);
  EXPECT_NEAR(just_left->column, 16.0, 1e-6);
  EXPECT_NEAR(just_right->column, 16.0 + 720.0, 1e-6);
  EXPECT_LT(just_right->column, 16.0 + 720.0);
}

TEST(Panorama, ElevationOutsideTheImageHasNoPixel) {
  const Panorama p = DefaultPanorama();

  EXPECT_FALSE(p.PixelFromBearing(Eigen::Vector3d::UnitZ()).has_value());
  EXPECT_FALSE(p.PixelFromBearing(-Eigen::Vector3d::UnitZ()).has_value());
  EXPECT_FALSE(
      p.PixelFromBearing(BearingFromAzEl(0.0, DegToRad(-31))).has_value());
}

TEST(Panorama, FullSphereIncludesThePoles) {
  Panorama::Options o;
  o.elevation_min_rad = -kPi / 2;
  o.elevation_max_rad = kPi / 2;
  const Result<Panorama> p = Panorama::Create(o);
  ASSERT_TRUE(p.has_value()) << p.error().message;

  const std::optional<PanoramaPixel> top =
      p->PixelFromBearing(Eigen::Vector3d::UnitZ());

  ASSERT_TRUE(top.has_value());
  EXPECT_NEAR(top->row, 0.0, kPixelTol);
  EXPECT_EQ(p->height_px(), 360);
  EXPECT_NEAR(
      AngleBetween(p->BearingFromPixel({100.0, 0.0}), Eigen::Vector3d::UnitZ()),
      0.0, kBearingTolRad);
}

TEST(Panorama, ValidateNamesTheField) {
  Panorama::Options bad_resolution;
  bad_resolution.resolution_rad = -0.1;
  Panorama::Options uneven;
  uneven.resolution_rad = 0.0087;
  Panorama::Options flipped;
  flipped.elevation_max_rad = flipped.elevation_min_rad;
  Panorama::Options wide_overlap;
  wide_overlap.overlap_px = 361;

  const Status s1 = bad_resolution.Validate();
  const Status s2 = uneven.Validate();
  const Status s3 = flipped.Validate();
  const Status s4 = wide_overlap.Validate();

  ASSERT_FALSE(s1.has_value());
  EXPECT_EQ(s1.error().pointer, "/resolution_rad");
  EXPECT_NE(s1.error().message.find("-0.1"), std::string::npos);
  ASSERT_FALSE(s2.has_value());
  EXPECT_EQ(s2.error().pointer, "/resolution_rad");
  ASSERT_FALSE(s3.has_value());
  EXPECT_EQ(s3.error().pointer, "/elevation_max_rad");
  ASSERT_FALSE(s4.has_value());
  EXPECT_EQ(s4.error().pointer, "/overlap_px");
  EXPECT_EQ(Panorama::Create(wide_overlap).has_value(), false);
}

}  // namespace
}  // namespace ltnav::engine
