#pragma once

// One helper per angle chore (engine/README.md). Radians throughout.

#include <cmath>
#include <numbers>
#include <vector>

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

// The circular mean direction atan2(Σ sin, Σ cos), in [-π, π). Precondition
// (checked): `angles_rad` is not empty. When the angles cancel out exactly
// (e.g. {0, π}) the result is 0.
double CircularMean(const std::vector<double>& angles_rad);

// The circular median of Eq. 7 (paper §V-B): the angles are cut open opposite
// their centre φ̄, the ordinary median is taken, and the result is shifted
// back: med({mod(φ_k − φ̄ + π, 2π)}) + φ̄ − π, wrapped to [-π, π). An even
// count averages the two middle values. Precondition (checked): not empty.
//
// Deviation from the paper: φ̄ is the circular mean, not the arithmetic
// mean of the raw values. With the arithmetic mean, headings on both sides of
// ±π (say 179° and −179°) average to 0°, the cut lands in the middle of the
// data and the median comes out on the wrong side of the circle.
double CircularMedian(std::vector<double> angles_rad);

constexpr double DegToRad(double deg) { return deg * kPi / 180.0; }
constexpr double RadToDeg(double rad) { return rad * 180.0 / kPi; }

}  // namespace ltnav::engine
