#include "engine/vision/ring_calibration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "engine/common/angles.h"

namespace ltnav::engine {
namespace {

constexpr double kRadiusTolPx = 1e-6;
constexpr double kAngleTolRad = 1e-12;

const char* const kLinearJson = R"({
  "format": "ltnav-ring-calibration/1",
  "image_width_px": 474, "image_height_px": 474,
  "centre_x_px": 236.5, "centre_y_px": 238.0,
  "inner_radius_px": 60, "outer_radius_px": 230,
  "elevation_at_inner_deg": -30, "elevation_at_outer_deg": 56,
  "forward_image_angle_deg": 90, "azimuth_counter_clockwise": false
})";

TEST(RingCalibration, ParsesTheDocumentedLinearFormat) {
  const Result<RingCalibration> c = ParseRingCalibration(kLinearJson);

  ASSERT_TRUE(c.has_value()) << c.error().message;
  EXPECT_EQ(c->image_width_px, 474);
  EXPECT_DOUBLE_EQ(c->centre_x_px, 236.5);
  EXPECT_DOUBLE_EQ(c->centre_y_px, 238.0);
  EXPECT_NEAR(c->elevation_at_inner_rad, DegToRad(-30.0), kAngleTolRad);
  EXPECT_NEAR(c->forward_image_angle_rad, kPi / 2, kAngleTolRad);
  EXPECT_FALSE(c->azimuth_counter_clockwise);
  EXPECT_TRUE(c->ocam_polynomial.empty());
}

TEST(RingCalibration, FormatThenParseRoundTrips) {
  RingCalibration c;
  c.centre_x_px = 241.25;
  c.ocam_polynomial = {-206.3866, 0.0, 2.16561e-3, -4.495456e-6, 1.810639e-8};
  c.inner_radius_px = 40.0;
  c.outer_radius_px = 230.0;

  const Result<RingCalibration> back =
      ParseRingCalibration(FormatRingCalibration(c));

  ASSERT_TRUE(back.has_value()) << back.error().message;
  EXPECT_DOUBLE_EQ(back->centre_x_px, c.centre_x_px);
  EXPECT_EQ(back->ocam_polynomial, c.ocam_polynomial);
}

TEST(RingCalibration, RejectsInnerRadiusNotBelowOuterNamingTheField) {
  std::string json = kLinearJson;
  json.replace(json.find("\"inner_radius_px\": 60"), 21,
               "\"inner_radius_px\": 300");

  const Result<RingCalibration> c = ParseRingCalibration(json);

  ASSERT_FALSE(c.has_value());
  EXPECT_EQ(c.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(c.error().pointer, "/outer_radius_px");
  EXPECT_NE(c.error().message.find("300"), std::string::npos)
      << c.error().message;
}

TEST(RingCalibration, RejectsMissingFieldAndWrongType) {
  std::string missing = kLinearJson;
  missing.replace(missing.find("\"centre_x_px\": 236.5,"), 21, "");
  std::string wrong = kLinearJson;
  wrong.replace(wrong.find("236.5"), 5, "\"x\"");

  const Result<RingCalibration> a = ParseRingCalibration(missing);
  const Result<RingCalibration> b = ParseRingCalibration(wrong);

  ASSERT_FALSE(a.has_value());
  EXPECT_EQ(a.error().pointer, "/centre_x_px");
  EXPECT_NE(a.error().message.find("required"), std::string::npos);
  ASSERT_FALSE(b.has_value());
  EXPECT_EQ(b.error().pointer, "/centre_x_px");
}

TEST(RingCalibration, RejectsMalformedJsonAndUnknownFormat) {
  std::string other = kLinearJson;
  other.replace(other.find("/1"), 2, "/9");

  EXPECT_FALSE(ParseRingCalibration("{\"format\": ").has_value());
  const Result<RingCalibration> c = ParseRingCalibration(other);
  ASSERT_FALSE(c.has_value());
  EXPECT_EQ(c.error().pointer, "/format");
}

TEST(RingCalibration, RejectsElevationReportedInTheFilesUnits) {
  std::string json = kLinearJson;
  json.replace(json.find("\"elevation_at_outer_deg\": 56"), 28,
               "\"elevation_at_outer_deg\": 120");

  const Result<RingCalibration> c = ParseRingCalibration(json);

  ASSERT_FALSE(c.has_value());
  EXPECT_EQ(c.error().pointer, "/elevation_at_outer_deg");
}

TEST(RingCalibration, RejectsNonMonotonicPolynomial) {
  RingCalibration c;
  // f(ρ) = −100 + ρ²/100 − ρ³/10⁴... rises then falls inside the ring.
  c.ocam_polynomial = {-100.0, 0.0, 0.05, -2e-4};

  const Status s = c.Validate();

  ASSERT_FALSE(s.has_value());
  EXPECT_EQ(s.error().pointer, "/ocam_polynomial");
}

TEST(RingCalibration, RadiusAndElevationAreInverseOverTheRing) {
  RingCalibration linear;
  RingCalibration ocam;
  ocam.ocam_polynomial = {-206.3866, 0.0, 2.16561e-3, -4.495456e-6,
                          1.810639e-8};
  ocam.inner_radius_px = 40.0;
  ocam.outer_radius_px = 230.0;
  ASSERT_TRUE(linear.Validate().has_value());
  ASSERT_TRUE(ocam.Validate().has_value());

  for (const RingCalibration* c : {&linear, &ocam}) {
    for (double r = c->inner_radius_px; r <= c->outer_radius_px; r += 7.0) {
      EXPECT_NEAR(c->RadiusAtElevation(c->ElevationAtRadius(r)), r,
                  kRadiusTolPx);
    }
    EXPECT_LT(c->RadiusAtElevation(c->max_elevation_rad() + 0.01), 0.0);
  }
}

}  // namespace
}  // namespace ltnav::engine
