#pragma once

// Panorama pixels <-> bearings (engine/README.md). An unwarped omnidirectional
// image maps column to azimuth and row to elevation at one fixed angular
// resolution. Azimuth falls from left to right, so the robot's left is on the
// image's left: the centre column of the core looks forward (+x), the left
// edge of the core looks back (azimuth +π) and the right edge of the core
// looks back too (azimuth −π, the seam). Row 0 is the highest elevation.
//
// The core image spans 360° in `core_width_px()` columns; `overlap_px`
// columns are added on each side, copies of the columns across the seam, so
// that features whose descriptor window crosses the seam survive (paper §VI).
//
// Pixel coordinates are continuous: pixel (c, r) covers [c, c+1) × [r, r+1),
// its centre is (c + 0.5, r + 0.5).

#include <optional>

#include "engine/common/result.h"
#include "engine/geometry/bearing.h"

namespace ltnav::engine {

struct PanoramaPixel {
  double column = 0.0;  // [0, width_px())
  double row = 0.0;     // [0, height_px())
};

class Panorama {
 public:
  struct Options {
    double resolution_rad = 0.00872664625997164788;   // 0.5° per pixel
    double elevation_min_rad = -0.52359877559829887;  // −30°
    double elevation_max_rad = 0.97738438111682457;   // +56°: 172 rows
    int overlap_px = 16;  // per side; covers a BRISK descriptor's radius

    // Names the field, the value and the rule: resolution_rad > 0 and 360°
    // an integer number of pixels (to 1e-6 px); −π/2 ≤ elevation_min_rad <
    // elevation_max_rad ≤ π/2; 0 ≤ overlap_px ≤ half the core width.
    Status Validate() const;
  };

  // Validates `options` first.
  static Result<Panorama> Create(const Options& options);

  int core_width_px() const { return core_width_px_; }  // 360°
  int width_px() const { return core_width_px_ + 2 * options_.overlap_px; }
  int height_px() const { return height_px_; }
  const Options& options() const { return options_; }

  // The bearing seen at a pixel position. Columns in the overlap margins map
  // to the same azimuths as their twins across the seam. Positions outside
  // the image are a bug (checked).
  Bearing BearingFromPixel(const PanoramaPixel& pixel) const;

  // The pixel position of a bearing in the core (never in the overlap), or
  // nullopt when the bearing's elevation is outside the image.
  std::optional<PanoramaPixel> PixelFromBearing(const Bearing& bearing) const;

  // The other column that shows the same azimuth, when `column` lies in an
  // overlap margin or in the part of the core copied into one; else nullopt.
  std::optional<double> SeamTwinColumn(double column) const;

 private:
  Panorama(const Options& options, int core_width_px, int height_px)
      : options_(options),
        core_width_px_(core_width_px),
        height_px_(height_px) {}

  Options options_;
  int core_width_px_;
  int height_px_;
};

}  // namespace ltnav::engine
