#pragma once

// One helper per angle chore (STYLE §7). Radians throughout.

#include <cmath>
#include <numbers>

namespace ltnav::engine {

inline constexpr double kPi = std::numbers::pi;

// Wraps to [-π, π).
inline double WrapToPi(double angle_rad) {
  double a = std::fmod(angle_rad + kPi, 2.0 * kPi);
  if (a < 0.0) a += 2.0 * kPi;
  return a - kPi;
}

// The signed smallest rotation from `from_rad` to `to_rad`, in [-π, π).
inline double AngleDiff(double to_rad, double from_rad) {
  return WrapToPi(to_rad - from_rad);
}

inline double DegToRad(double deg) { return deg * kPi / 180.0; }
inline double RadToDeg(double rad) { return rad * 180.0 / kPi; }

}  // namespace ltnav::engine
