#pragma once

#include <string>
#include <vector>

namespace ltnav::server {

// `ltnav vision estimate REFERENCE CURRENT [--calibration FILE|auto]
//                        [--panorama] [--json]`
// The Z∞ result between two camera images. With --json one object with the
// keys status, yaw_deg, rotation (9 numbers, row-major reference_from_current),
// homing (3 numbers, reference frame, or null when there is no translation),
// far_inliers, near_inliers, matches. `args` follow `vision`. Returns 0, 1
// when the images or calibration cannot be used, 2 on bad usage.
int RunVision(const std::vector<std::string>& args);

std::string VisionUsage();

class Flags;
// `--calibration FILE|auto` for the commands that open camera images: the
// file's text goes into `calibration_json`; "auto" (the default) leaves it
// empty, for the ring estimator. An unreadable file is a usage error.
void AddCalibrationFlag(Flags& flags, std::string& calibration_json);

}  // namespace ltnav::server
