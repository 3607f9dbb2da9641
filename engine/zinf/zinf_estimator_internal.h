#pragma once

// Shared by the source files of ZinfEstimator, which is split by stage:
// zinf_estimator.cc (input checks, the order of the stages, the result),
// zinf_rotation.cc (rotation RANSAC and the azimuth-gap guard),
// zinf_translation.cc (homing direction), zinf_refinement.cc (the joint
// Gauss-Newton step). Not part of the engine's interface.

#include <limits>

namespace ltnav::engine::zinf_detail {

// Below this a cross product or a norm is treated as zero.
inline constexpr double kTinyNorm = 1e-12;
inline constexpr double kInf = std::numeric_limits<double>::infinity();

}  // namespace ltnav::engine::zinf_detail
