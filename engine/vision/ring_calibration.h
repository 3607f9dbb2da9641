#pragma once

// The calibration of a catadioptric ring image (paper §V–VI): where the
// mirror's ring lies in the camera image and which elevation each radius
// sees. OpenCV-free, so the server can read and print calibrations.
//
// Image angles: a pixel (u, v) (column, row; row 0 at the top) at radius ρ
// from the centre has the image angle φ = atan2(centre_y − v, u − centre_x),
// counter-clockwise as the image is displayed. Its azimuth in the body frame
// is a = s · (φ − forward_image_angle), s = +1 when azimuth_counter_clockwise,
// −1 for a mirror-flipped view.
//
// Elevation model, one of:
// - linear (default): elevation runs linearly from elevation_at_inner_rad at
//   inner_radius_px to elevation_at_outer_rad at outer_radius_px;
// - polynomial, OCamCalib style (Scaramuzza's cam2world): the ray through
//   radius ρ is (ρ, f(ρ)) in the mirror's meridian plane, f(ρ) = Σ a_i ρ^i
//   with a = ocam_polynomial, so elevation = atan2(f(ρ), ρ). The inner and
//   outer radius then only bound the usable ring.
// Either model must be strictly monotonic in ρ over [inner, outer].
//
// File format (JSON, degrees and pixels at the edge, engine/README.md):
//   {
//     "format": "ltnav-ring-calibration/1",
//     "image_width_px": 474, "image_height_px": 474,
//     "centre_x_px": 237.0, "centre_y_px": 237.0,
//     "inner_radius_px": 60.0, "outer_radius_px": 230.0,
//     "elevation_at_inner_deg": -30.0, "elevation_at_outer_deg": 56.0,
//     "forward_image_angle_deg": 0.0,       // optional, default 0
//     "azimuth_counter_clockwise": true,    // optional, default true
//     "ocam_polynomial": [-206.4, 0.0, 2.2e-3]  // optional
//   }
// With "ocam_polynomial" the two elevation fields are optional and ignored.

#include <string>
#include <string_view>
#include <vector>

#include "engine/common/result.h"

namespace ltnav::engine {

struct RingCalibration {
  int image_width_px = 474;
  int image_height_px = 474;
  double centre_x_px = 237.0;
  double centre_y_px = 237.0;
  double inner_radius_px = 60.0;
  double outer_radius_px = 230.0;
  double elevation_at_inner_rad = -0.52359877559829887;  // −30°
  double elevation_at_outer_rad = 0.97738438111682457;   // +56°
  double forward_image_angle_rad = 0.0;
  bool azimuth_counter_clockwise = true;
  std::vector<double> ocam_polynomial;  // a_0, a_1, ...; empty: linear model

  // Names the field, the value and the rule: positive image size; centre
  // inside the image; 0 ≤ inner < outer radius; finite angles; elevations in
  // [−π/2, π/2]; the elevation strictly monotonic over the ring.
  Status Validate() const;

  // The elevation seen at radius `radius_px` (any radius; the model is
  // extrapolated outside the ring).
  double ElevationAtRadius(double radius_px) const;

  // The radius in [inner, outer] that sees `elevation_rad`, or a negative
  // value when the ring does not see that elevation. Requires a validated
  // calibration.
  double RadiusAtElevation(double elevation_rad) const;

  // Lowest and highest elevation the ring sees.
  double min_elevation_rad() const;
  double max_elevation_rad() const;
};

// Parses the JSON format above. Errors are kInvalidArgument with the JSON
// Pointer of the offending field; the result is validated.
Result<RingCalibration> ParseRingCalibration(std::string_view json_text);

// The JSON form, parseable by ParseRingCalibration (round trip to 1e-12).
std::string FormatRingCalibration(const RingCalibration& calibration);

}  // namespace ltnav::engine
