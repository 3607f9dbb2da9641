#include "engine/vision/ring_calibration.h"

#include <cmath>
#include <opencv2/core.hpp>
#include <optional>
#include <sstream>

#include "engine/common/angles.h"
#include "engine/common/validate.h"

namespace ltnav::engine {
namespace {

// The ring is sampled at this many radii to check that the elevation model
// is monotonic; 1 px apart for the paper's 474 px images.
constexpr int kMonotonicSamples = 256;

// RadiusAtElevation bisects to this precision.
constexpr double kRadiusTolPx = 1e-9;
constexpr int kMaxBisections = 80;

constexpr std::string_view kFormat = "ltnav-ring-calibration/1";

// "/" + key, spelled out: g++ 12 at -O3 flags operator+(const char*, string)
// with a false -Wrestrict.
std::string Pointer(std::string_view key) {
  std::string pointer = "/";
  pointer.append(key);
  return pointer;
}

double Polynomial(const std::vector<double>& a, double x) {
  double y = 0.0;
  for (auto it = a.rbegin(); it != a.rend(); ++it) y = y * x + *it;
  return y;
}

// Reads JSON through OpenCV's FileStorage (already an engine dependency, so
// the engine needs no JSON library). FileNode throws cv::Exception only on
// malformed text, which ParseRingCalibration catches.
class Reader {
 public:
  explicit Reader(const cv::FileNode& root) : root_(root) {}

  std::optional<double> Number(const char* key, bool required) {
    const cv::FileNode node = root_[key];
    if (node.empty() || node.isNone()) {
      if (required) Fail(std::string(key) + " is required", key);
      return std::nullopt;
    }
    if (!node.isReal() && !node.isInt()) {
      Fail(std::string(key) + " must be a number", key);
      return std::nullopt;
    }
    return node.real();
  }

  std::optional<std::vector<double>> Numbers(const char* key) {
    const cv::FileNode node = root_[key];
    if (node.empty() || node.isNone()) return std::nullopt;
    if (!node.isSeq()) {
      Fail(std::string(key) + " must be an array of numbers", key);
      return std::nullopt;
    }
    std::vector<double> out;
    for (const cv::FileNode& item : node) {
      if (!item.isReal() && !item.isInt()) {
        Fail(std::string(key) + " must be an array of numbers", key);
        return std::nullopt;
      }
      out.push_back(item.real());
    }
    return out;
  }

  const std::optional<Error>& error() const { return error_; }

 private:
  void Fail(std::string message, const char* key) {
    if (!error_) error_ = InvalidArgument(std::move(message), Pointer(key));
  }

  const cv::FileNode& root_;
  std::optional<Error> error_;
};

}  // namespace

double RingCalibration::ElevationAtRadius(double radius_px) const {
  if (!ocam_polynomial.empty()) {
    return std::atan2(Polynomial(ocam_polynomial, radius_px), radius_px);
  }
  const double s =
      (radius_px - inner_radius_px) / (outer_radius_px - inner_radius_px);
  return elevation_at_inner_rad +
         s * (elevation_at_outer_rad - elevation_at_inner_rad);
}

double RingCalibration::min_elevation_rad() const {
  return std::min(ElevationAtRadius(inner_radius_px),
                  ElevationAtRadius(outer_radius_px));
}

double RingCalibration::max_elevation_rad() const {
  return std::max(ElevationAtRadius(inner_radius_px),
                  ElevationAtRadius(outer_radius_px));
}

double RingCalibration::RadiusAtElevation(double elevation_rad) const {
  if (!(elevation_rad >= min_elevation_rad()) ||
      !(elevation_rad <= max_elevation_rad())) {
    return -1.0;
  }
  // Monotonic (Validate), so bisection on the sign of e(ρ) − e finds it.
  double lo = inner_radius_px;
  double hi = outer_radius_px;
  const bool rising = ElevationAtRadius(hi) > ElevationAtRadius(lo);
  for (int i = 0; i < kMaxBisections && hi - lo > kRadiusTolPx; ++i) {
    const double mid = 0.5 * (lo + hi);
    const bool below = ElevationAtRadius(mid) < elevation_rad;
    if (below == rising) {
      lo = mid;
    } else {
      hi = mid;
    }
  }
  return 0.5 * (lo + hi);
}

Status RingCalibration::Validate() const {
  const std::string width = "image_width_px " + FormatNumber(image_width_px);
  const std::string height = "image_height_px " + FormatNumber(image_height_px);
  if (Status s = FirstError({
          Require(image_width_px > 0, "image_width_px", "> 0", image_width_px),
          Require(image_height_px > 0, "image_height_px", "> 0",
                  image_height_px),
          RequireInRange("centre_x_px", centre_x_px,
                         Closed(0.0, image_width_px).Shown("0", width)),
          RequireInRange("centre_y_px", centre_y_px,
                         Closed(0.0, image_height_px).Shown("0", height)),
          RequireNonNegative("inner_radius_px", inner_radius_px),
          RequireFinite("outer_radius_px", outer_radius_px),
          Require(outer_radius_px > inner_radius_px, "outer_radius_px",
                  "> inner_radius_px " + FormatNumber(inner_radius_px),
                  outer_radius_px),
          RequireFinite("forward_image_angle_rad", forward_image_angle_rad),
      });
      !s) {
    return s;
  }
  if (ocam_polynomial.empty()) {
    for (const auto& [name, value] :
         {std::pair{"elevation_at_inner_rad", elevation_at_inner_rad},
          std::pair{"elevation_at_outer_rad", elevation_at_outer_rad}}) {
      if (!(std::abs(value) <= kPi / 2)) {
        return Violation(name, "in [-π/2, π/2]", value);
      }
    }
  }
  for (double a : ocam_polynomial) {
    if (!std::isfinite(a)) {
      return InvalidArgument(
          "ocam_polynomial must hold finite numbers, got " + FormatNumber(a),
          "/ocam_polynomial");
    }
  }
  // Monotonic over the ring: otherwise one elevation would be seen at two
  // radii and the unwarp would be ambiguous.
  double previous = ElevationAtRadius(inner_radius_px);
  const double direction =
      ElevationAtRadius(outer_radius_px) - ElevationAtRadius(inner_radius_px);
  for (int i = 1; i <= kMonotonicSamples; ++i) {
    const double r = inner_radius_px + (outer_radius_px - inner_radius_px) * i /
                                           kMonotonicSamples;
    const double e = ElevationAtRadius(r);
    if (!((e - previous) * direction > 0.0)) {
      return InvalidArgument(
          "the elevation model must be strictly monotonic over "
          "[inner_radius_px, outer_radius_px], it is not at radius " +
              FormatNumber(r) + " px",
          ocam_polynomial.empty() ? "/elevation_at_outer_rad"
                                  : "/ocam_polynomial");
    }
    previous = e;
  }
  return OkStatus();
}

Result<RingCalibration> ParseRingCalibration(std::string_view json_text) {
  RingCalibration c;
  try {
    cv::FileStorage storage(std::string(json_text),
                            cv::FileStorage::READ | cv::FileStorage::MEMORY |
                                cv::FileStorage::FORMAT_JSON);
    const cv::FileNode root = storage.root();
    if (!storage.isOpened() || !root.isMap()) {
      return InvalidArgument("calibration must be a JSON object");
    }
    const cv::FileNode format = root["format"];
    if (!format.isString() || format.string() != kFormat) {
      return InvalidArgument("format must be \"" + std::string(kFormat) + "\"",
                             "/format");
    }
    Reader r(root);
    const auto width = r.Number("image_width_px", true);
    const auto height = r.Number("image_height_px", true);
    const auto cx = r.Number("centre_x_px", true);
    const auto cy = r.Number("centre_y_px", true);
    const auto inner = r.Number("inner_radius_px", true);
    const auto outer = r.Number("outer_radius_px", true);
    const auto polynomial = r.Numbers("ocam_polynomial");
    const bool linear = !polynomial.has_value();
    const auto e_inner = r.Number("elevation_at_inner_deg", linear);
    const auto e_outer = r.Number("elevation_at_outer_deg", linear);
    const auto forward = r.Number("forward_image_angle_deg", false);
    const auto ccw = r.Number("azimuth_counter_clockwise", false);
    if (r.error()) return *r.error();
    for (const auto& [name, value] : {std::pair{"image_width_px", *width},
                                      std::pair{"image_height_px", *height}}) {
      if (value != std::floor(value) || !(std::abs(value) < 1e9)) {
        return InvalidArgument(std::string(name) + " must be an integer, got " +
                                   FormatNumber(value),
                               Pointer(name));
      }
    }
    // FileStorage reads JSON true/false as the integers 1/0.
    if (ccw && *ccw != 0.0 && *ccw != 1.0) {
      return InvalidArgument("azimuth_counter_clockwise must be a boolean",
                             "/azimuth_counter_clockwise");
    }
    c.image_width_px = static_cast<int>(*width);
    c.image_height_px = static_cast<int>(*height);
    c.centre_x_px = *cx;
    c.centre_y_px = *cy;
    c.inner_radius_px = *inner;
    c.outer_radius_px = *outer;
    if (linear) {
      c.elevation_at_inner_rad = DegToRad(*e_inner);
      c.elevation_at_outer_rad = DegToRad(*e_outer);
    } else {
      c.ocam_polynomial = *polynomial;
    }
    c.forward_image_angle_rad = forward ? DegToRad(*forward) : 0.0;
    c.azimuth_counter_clockwise = !ccw || *ccw == 1.0;
  } catch (const cv::Exception& e) {
    return InvalidArgument("calibration is not valid JSON: " + e.msg);
  }
  if (Status s = c.Validate(); !s) {
    Error error = s.error();
    // Report the file's field names: the *_rad fields are *_deg there.
    for (const char* field :
         {"elevation_at_inner", "elevation_at_outer", "forward_image_angle"}) {
      const std::string stem = Pointer(field);
      if (error.pointer == stem + "_rad") error.pointer = stem + "_deg";
    }
    return error;
  }
  return c;
}

std::string FormatRingCalibration(const RingCalibration& c) {
  std::ostringstream out;
  out.precision(17);
  out << "{\n  \"format\": \"" << kFormat << "\",\n"
      << "  \"image_width_px\": " << c.image_width_px << ",\n"
      << "  \"image_height_px\": " << c.image_height_px << ",\n"
      << "  \"centre_x_px\": " << c.centre_x_px << ",\n"
      << "  \"centre_y_px\": " << c.centre_y_px << ",\n"
      << "  \"inner_radius_px\": " << c.inner_radius_px << ",\n"
      << "  \"outer_radius_px\": " << c.outer_radius_px << ",\n"
      << "  \"elevation_at_inner_deg\": " << RadToDeg(c.elevation_at_inner_rad)
      << ",\n"
      << "  \"elevation_at_outer_deg\": " << RadToDeg(c.elevation_at_outer_rad)
      << ",\n"
      << "  \"forward_image_angle_deg\": "
      << RadToDeg(c.forward_image_angle_rad) << ",\n"
      << "  \"azimuth_counter_clockwise\": "
      << (c.azimuth_counter_clockwise ? "true" : "false");
  if (!c.ocam_polynomial.empty()) {
    out << ",\n  \"ocam_polynomial\": [";
    for (size_t i = 0; i < c.ocam_polynomial.size(); ++i) {
      out << (i ? ", " : "") << c.ocam_polynomial[i];
    }
    out << "]";
  }
  out << "\n}\n";
  return out.str();
}

}  // namespace ltnav::engine
