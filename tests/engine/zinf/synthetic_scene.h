#pragma once

// Synthetic bearing correspondences with known truth for the Z∞ tests.
// Frames as in engine/README.md: the reference view sits at the origin of frame
// A; the current view at `current_position_in_reference` with orientation
// `reference_from_current`. Deterministic for a given seed (std::mt19937_64
// with hand-made variates, as ../shared/bench/gen_bearings.cpp).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "engine/common/angles.h"
#include "engine/geometry/bearing.h"
#include "engine/zinf/zinf_types.h"

namespace ltnav::engine::testing {

struct SceneSpec {
  Eigen::Matrix3d reference_from_current = Eigen::Matrix3d::Identity();
  Eigen::Vector3d current_position_in_reference = Eigen::Vector3d::Zero();
  int far_count = 120;
  int near_count = 120;
  double outlier_ratio = 0.0;  // of all matches, replaced by random bearings
  double noise_rad = 0.0;      // per-axis, on every bearing
  double far_min_m = 50.0, far_max_m = 1000.0;
  double near_min_m = 1.0, near_max_m = 10.0;
  double elevation_min_rad = DegToRad(-30), elevation_max_rad = DegToRad(60);
  double azimuth_min_rad = -kPi, azimuth_max_rad = kPi;  // of every landmark
  uint64_t seed = 1;
};

struct Scene {
  std::vector<BearingMatch> matches;
  std::vector<bool> is_far, is_outlier;
  Eigen::Matrix3d reference_from_current;
  Eigen::Vector3d homing_direction_in_reference;  // zero without translation
};

class SceneRng {
 public:
  explicit SceneRng(uint64_t seed) : engine_(seed) {}
  double Uniform(double a, double b) {
    return a + (b - a) * static_cast<double>(engine_() >> 11) * 0x1.0p-53;
  }
  double Normal() {
    const double u1 = std::max(Uniform(0, 1), 1e-300), u2 = Uniform(0, 1);
    return std::sqrt(-2 * std::log(u1)) * std::cos(2 * kPi * u2);
  }
  Bearing Direction(double az_min, double az_max, double el_min,
                    double el_max) {
    const double s = Uniform(std::sin(el_min), std::sin(el_max));
    return BearingFromAzEl(Uniform(az_min, az_max), std::asin(s));
  }
  Bearing Noisy(const Bearing& l, double sigma) {
    if (sigma <= 0) return l;
    const Eigen::Vector3d e1 = l.unitOrthogonal(), e2 = l.cross(e1);
    return (l + sigma * (Normal() * e1 + Normal() * e2)).normalized();
  }

 private:
  std::mt19937_64 engine_;
};

// Adds one landmark at `point_in_reference` that the current view sees at
// `point_seen_from_current` (in frame A; differs from the first only for
// objects that move).
inline void AddLandmark(const Eigen::Vector3d& point_in_reference,
                        const Eigen::Vector3d& point_seen_in_reference,
                        const Eigen::Matrix3d& reference_from_current,
                        const Eigen::Vector3d& position, double noise_rad,
                        SceneRng& rng, Scene& scene) {
  BearingMatch m;
  m.bearing_in_reference =
      rng.Noisy(point_in_reference.normalized(), noise_rad);
  m.bearing_in_current = rng.Noisy((reference_from_current.transpose() *
                                    (point_seen_in_reference - position))
                                       .normalized(),
                                   noise_rad);
  scene.matches.push_back(m);
}

inline Scene MakeScene(const SceneSpec& spec) {
  SceneRng rng(spec.seed);
  Scene scene;
  scene.reference_from_current = spec.reference_from_current;
  const Eigen::Vector3d& c = spec.current_position_in_reference;
  scene.homing_direction_in_reference =
      c.norm() > 0 ? Eigen::Vector3d(-c.normalized()) : Eigen::Vector3d::Zero();
  const int total = spec.far_count + spec.near_count;
  for (int i = 0; i < total; ++i) {
    const bool far = i < spec.far_count;
    const Bearing d =
        rng.Direction(spec.azimuth_min_rad, spec.azimuth_max_rad,
                      spec.elevation_min_rad, spec.elevation_max_rad);
    const double range = far ? rng.Uniform(spec.far_min_m, spec.far_max_m)
                             : rng.Uniform(spec.near_min_m, spec.near_max_m);
    AddLandmark(range * d, range * d, spec.reference_from_current, c,
                spec.noise_rad, rng, scene);
    scene.is_far.push_back(far);
    scene.is_outlier.push_back(false);
  }
  // Wrong matches: the current bearing is any bearing of the band.
  const int outliers =
      static_cast<int>(std::lround(spec.outlier_ratio * total));
  for (int placed = 0; placed < outliers && placed < total;) {
    const int i = static_cast<int>(rng.Uniform(0, total)) % total;
    if (scene.is_outlier[i]) continue;
    ++placed;
    scene.is_outlier[i] = true;
    scene.matches[i].bearing_in_current = rng.Direction(
        -kPi, kPi, spec.elevation_min_rad, spec.elevation_max_rad);
  }
  return scene;
}

}  // namespace ltnav::engine::testing
