#pragma once

// A small synthetic planar world for teach/repeat tests: point landmarks with
// random 512-bit descriptors, near ones (walls of a corridor) and far ones (a
// horizon ring), seen by an omnidirectional camera from a planar pose with
// bearing noise and descriptor bit noise. Deterministic for a seed. Also a
// unicycle that integrates motion commands, so repeat runs closed loop in
// engine tests without the simulator.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <random>
#include <vector>

#include "engine/common/angles.h"
#include "engine/common/observation.h"
#include "engine/common/time.h"
#include "engine/geometry/bearing.h"

namespace ltnav::test {

struct PlanarPose2 {
  double x_m = 0.0;
  double y_m = 0.0;
  double yaw_rad = 0.0;
};

struct PlanarWorldOptions {
  int near_count = 400;  // in a band around the x axis from x_min to x_max
  double x_min_m = -4.0;
  double x_max_m = 14.0;
  double near_min_m = 1.5;  // lateral distance from y = 0
  double near_max_m = 5.0;
  int far_count = 150;  // ring
  double far_radius_m = 80.0;
  double max_range_m = 10.0;  // near landmarks beyond are not seen
  // A near landmark at lateral distance d is seen within visibility_ratio · d
  // (as SyntheticRouteOptions): near ones briefly, far ones long.
  double visibility_ratio = 2.0;
  // Per frame, each visible landmark goes unseen with this probability (its
  // track ends).
  double dropout = 0.05;
  double bearing_noise_rad = 0.002;
  double bit_flip = 0.02;  // per-frame probability of each descriptor bit
  uint64_t seed = 3;
};

struct PlanarLandmark {
  Eigen::Vector3d position_m;
  engine::Descriptor descriptor;
  bool far = false;
};

class PlanarWorld {
 public:
  explicit PlanarWorld(const PlanarWorldOptions& options)
      : options_(options), random_(options.seed) {
    std::uniform_real_distribution<double> u(0.0, 1.0);
    for (int i = 0; i < options.near_count; ++i) {
      const double side = (i % 2 == 0) ? 1.0 : -1.0;
      const double x =
          options.x_min_m + u(random_) * (options.x_max_m - options.x_min_m);
      const double y =
          side * (options.near_min_m +
                  u(random_) * (options.near_max_m - options.near_min_m));
      const double z = -0.5 + 2.0 * u(random_);
      landmarks_.push_back({{x, y, z}, RandomDescriptor(), false});
    }
    for (int i = 0; i < options.far_count; ++i) {
      const double a = 2.0 * engine::kPi * u(random_);
      const double z = options.far_radius_m * (0.02 + 0.3 * u(random_));
      landmarks_.push_back({{options.far_radius_m * std::cos(a),
                             options.far_radius_m * std::sin(a), z},
                            RandomDescriptor(),
                            true});
    }
  }

  // The frame at `pose`; the camera at height 0 over the body origin.
  engine::Observation Observe(const PlanarPose2& pose, double t_s) {
    engine::Observation o;
    o.stamp = engine::Timestamp(engine::FromSeconds(t_s));
    std::normal_distribution<double> noise(0.0, options_.bearing_noise_rad);
    std::uniform_real_distribution<double> u(0.0, 1.0);
    const double c = std::cos(pose.yaw_rad);
    const double s = std::sin(pose.yaw_rad);
    for (const PlanarLandmark& l : landmarks_) {
      const Eigen::Vector3d d_world =
          l.position_m - Eigen::Vector3d(pose.x_m, pose.y_m, 0.0);
      if (!l.far && (d_world.norm() > options_.max_range_m ||
                     d_world.norm() > options_.visibility_ratio *
                                          std::abs(l.position_m.y()))) {
        continue;
      }
      if (u(random_) < options_.dropout) continue;
      const Eigen::Vector3d d_body(c * d_world.x() + s * d_world.y(),
                                   -s * d_world.x() + c * d_world.y(),
                                   d_world.z());
      const engine::AzEl ae = engine::AzElFromBearing(d_body);
      engine::LandmarkObservation obs;
      obs.bearing_in_body = engine::BearingFromAzEl(
          ae.azimuth_rad + noise(random_), ae.elevation_rad + noise(random_));
      obs.descriptor = l.descriptor;
      for (uint8_t& byte : obs.descriptor.bytes) {
        for (int bit = 0; bit < 8; ++bit) {
          if (u(random_) < options_.bit_flip) byte ^= uint8_t(1u << bit);
        }
      }
      o.landmarks.push_back(obs);
    }
    std::shuffle(o.landmarks.begin(), o.landmarks.end(), random_);
    return o;
  }

  engine::Descriptor RandomDescriptor() {
    engine::Descriptor d;
    for (uint8_t& b : d.bytes) b = static_cast<uint8_t>(random_() & 0xff);
    return d;
  }

  const std::vector<PlanarLandmark>& landmarks() const { return landmarks_; }
  // To change the scene between teach and repeat (moved furniture).
  std::vector<PlanarLandmark>& mutable_landmarks() { return landmarks_; }
  std::mt19937_64& random() { return random_; }

 private:
  PlanarWorldOptions options_;
  std::mt19937_64 random_;
  std::vector<PlanarLandmark> landmarks_;
};

// Exact unicycle integration over dt.
inline void Drive(double linear_mps, double angular_radps, double dt_s,
                  PlanarPose2& pose) {
  const double dtheta = angular_radps * dt_s;
  const double ds = linear_mps * dt_s;
  const double mid = pose.yaw_rad + 0.5 * dtheta;
  pose.x_m += ds * std::cos(mid);
  pose.y_m += ds * std::sin(mid);
  pose.yaw_rad = engine::WrapToPi(pose.yaw_rad + dtheta);
}

inline Eigen::Vector3d Position(const PlanarPose2& p) {
  return {p.x_m, p.y_m, 0.0};
}

}  // namespace ltnav::test
