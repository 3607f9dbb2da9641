#include "engine/geometry/panorama.h"

#include <cmath>
#include <string>

#include "engine/common/angles.h"
#include "engine/common/check.h"
#include "engine/common/validate.h"

namespace ltnav::engine {
namespace {

// 360° must be a whole number of columns to this many pixels, otherwise the
// seam would not line up with a pixel border.
constexpr double kWholeColumnsTolPx = 1e-6;

// Bearings this close outside the top edge (in pixels) are on the edge.
constexpr double kEdgeTolPx = 1e-9;

}  // namespace

Status Panorama::Options::Validate() const {
  if (Status s = RequireInRange("resolution_rad", resolution_rad,
                                OpenClosed(0.0, kPi).Shown("0", "π"));
      !s) {
    return s;
  }
  const double columns = 2.0 * kPi / resolution_rad;
  if (std::abs(columns - std::round(columns)) > kWholeColumnsTolPx) {
    return InvalidArgument(
        "resolution_rad must divide 2π into whole columns, "
        "got " +
            FormatNumber(resolution_rad) + " (" + FormatNumber(columns) +
            " columns)",
        "/resolution_rad");
  }
  const int core = static_cast<int>(std::lround(columns));
  return FirstError({
      Require(elevation_min_rad >= -kPi / 2, "elevation_min_rad", ">= -π/2",
              elevation_min_rad),
      RequireInRange("elevation_max_rad", elevation_max_rad,
                     OpenClosed(elevation_min_rad, kPi / 2)
                         .Shown("elevation_min_rad", "π/2")),
      RequireInRange("overlap_px", overlap_px, 0, core / 2),
  });
}

Result<Panorama> Panorama::Create(const Options& options) {
  if (Status s = options.Validate(); !s) return s.error();
  const int core =
      static_cast<int>(std::lround(2.0 * kPi / options.resolution_rad));
  const int rows = static_cast<int>(
      std::ceil((options.elevation_max_rad - options.elevation_min_rad) /
                    options.resolution_rad -
                kWholeColumnsTolPx));
  return Panorama(options, core, rows);
}

Bearing Panorama::BearingFromPixel(const PanoramaPixel& pixel) const {
  LTNAV_CHECK(pixel.column >= 0.0 && pixel.column < width_px() &&
              pixel.row >= 0.0 && pixel.row < height_px())
      << "pixel (" << pixel.column << ", " << pixel.row << ") outside "
      << width_px() << "x" << height_px();
  const double core_column = pixel.column - options_.overlap_px;
  const double azimuth = WrapToPi(kPi - core_column * options_.resolution_rad);
  const double elevation =
      options_.elevation_max_rad - pixel.row * options_.resolution_rad;
  return BearingFromAzEl(azimuth, elevation);
}

std::optional<PanoramaPixel> Panorama::PixelFromBearing(
    const Bearing& bearing) const {
  const AzEl ae = AzElFromBearing(bearing);
  double row =
      (options_.elevation_max_rad - ae.elevation_rad) / options_.resolution_rad;
  // The top edge belongs to the image; rounding must not push it out.
  if (row < 0.0 && row > -kEdgeTolPx) row = 0.0;
  if (!(row >= 0.0) || !(row < height_px_)) return std::nullopt;
  // Azimuth in [-π, π) -> core column in (0, core]; π - a lies in (0, 2π].
  double core_column = (kPi - ae.azimuth_rad) / options_.resolution_rad;
  if (core_column >= core_width_px_) core_column -= core_width_px_;
  return PanoramaPixel{core_column + options_.overlap_px, row};
}

std::optional<double> Panorama::SeamTwinColumn(double column) const {
  const double overlap = options_.overlap_px;
  const double core = core_width_px_;
  if (column < overlap) return column + core;
  if (column >= core + overlap) return column - core;
  if (column >= core) return column - core;  // copied into the left margin
  if (column < 2.0 * overlap) return column + core;  // into the right margin
  return std::nullopt;
}

}  // namespace ltnav::engine
