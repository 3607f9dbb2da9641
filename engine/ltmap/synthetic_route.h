#pragma once

// A synthetic teach run with known landmark visibility, for the LT-map's
// fidelity tests and `ltnav bench ltmap` (not used by the robot). The robot
// drives a gently winding route along +x; landmarks stand beside it at
// distances spread log-uniformly, and one at distance d from the route is
// visible within visibility_ratio · d of it: far landmarks are seen long,
// near ones briefly. Viewframes are triggered by δ_t (Eq. 1) as in teaching.
// Deterministic for a given seed.

#include <Eigen/Core>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "engine/common/observation.h"
#include "engine/common/result.h"
#include "engine/ltmap/lt_map.h"
#include "engine/ltmap/lt_map_types.h"

namespace ltnav::engine {

struct SyntheticRouteOptions {
  double length_m = 60.0;
  double step_m = 0.1;  // between camera frames
  double wiggle_amplitude_m = 1.5;
  double wiggle_period_m = 30.0;
  int landmark_count = 3000;
  double min_distance_m = 0.5;  // of a landmark from the route
  double max_distance_m = 200.0;
  double visibility_ratio = 2.0;
  double max_height_m = 3.0;
  // Per frame, each visible landmark goes unseen with this probability; an
  // unseen landmark's track ends and a new one starts when it is seen again.
  double dropout = 0.0;
  double bearing_noise_rad = 0.0005;  // per axis, uniform, this std dev
  // Viewframe trigger: δ_t against the last viewframe above this.
  double delta_t_threshold = 2e-5;
  double huber_b = 0.01;
  uint64_t seed = 1;
};

struct SyntheticLandmark {
  Eigen::Vector3d position_in_route;
  Descriptor descriptor;
  double distance_m = 0.0;  // from the route
};

struct SyntheticViewframe {
  Eigen::Vector3d position_in_route;
  std::vector<TrackedLandmark> tracked;  // what teaching hands to the map
  std::vector<int32_t> tracked_world;    // world index of each tracked one
  std::vector<int32_t> visible_world;    // ground truth, sorted
};

struct SyntheticRoute {
  std::vector<SyntheticLandmark> landmarks;
  std::vector<SyntheticViewframe> viewframes;
  // The world landmark a stored descriptor came from, or -1.
  int32_t WorldIndexOf(const Descriptor& descriptor) const;

  std::unordered_map<uint64_t, int32_t> index_by_descriptor_key;
};

SyntheticRoute MakeSyntheticRoute(const SyntheticRouteOptions& options);

// Teaches `route` into a new map with `options` (FinishTeach included).
Result<LtMap> TeachSyntheticRoute(const SyntheticRoute& route,
                                  const LtMap::Options& options);

// Fidelity of an unpruned map taught from `route` (engine/README.md).
struct RouteFidelity {
  // Per viewframe: observed landmarks its branch holds / observed, and
  // branch landmarks visible there / branch landmarks.
  std::vector<double> recall;
  std::vector<double> precision;
  // Per tree level (index = depth): stored landmarks and their mean distance
  // to the robot as it passes them (their distance from the route; 0 when
  // the level is empty).
  std::vector<int64_t> level_landmarks;
  std::vector<double> level_mean_distance_m;
  double recall_median = 0.0;
  double precision_median = 0.0;
};

// Fails with kInvalidArgument when the map's viewframes do not correspond
// one to one to the route's (a pruned or merged map).
Result<RouteFidelity> MeasureFidelity(const LtMap& map,
                                      const SyntheticRoute& route);

}  // namespace ltnav::engine
