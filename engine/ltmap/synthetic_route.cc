#include "engine/ltmap/synthetic_route.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstring>
#include <random>
#include <string>

#include "engine/common/angles.h"
#include "engine/ltmap/similarity.h"

namespace ltnav::engine {
namespace {

constexpr double kCameraHeightM = 0.3;

uint64_t DescriptorKey(const Descriptor& descriptor) {
  uint64_t key = 0;
  std::memcpy(&key, descriptor.bytes.data(), sizeof(key));
  return key;
}

double Wiggle(const SyntheticRouteOptions& o, double s) {
  return o.wiggle_amplitude_m * std::sin(2.0 * kPi * s / o.wiggle_period_m);
}

double Median(std::vector<double> values) {
  if (values.empty()) return 0.0;
  const std::size_t mid = values.size() / 2;
  std::nth_element(values.begin(), values.begin() + mid, values.end());
  if (values.size() % 2 == 1) return values[mid];
  const double upper = values[mid];
  return 0.5 *
         (upper + *std::max_element(values.begin(), values.begin() + mid));
}

}  // namespace

int32_t SyntheticRoute::WorldIndexOf(const Descriptor& descriptor) const {
  const auto it = index_by_descriptor_key.find(DescriptorKey(descriptor));
  if (it == index_by_descriptor_key.end()) return -1;
  return landmarks[it->second].descriptor == descriptor ? it->second : -1;
}

SyntheticRoute MakeSyntheticRoute(const SyntheticRouteOptions& o) {
  SyntheticRoute route;
  std::mt19937_64 rng(o.seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::uniform_int_distribution<int> byte(0, 255);

  // Landmarks, and the visibility radius of each.
  std::vector<double> radius;
  route.landmarks.reserve(o.landmark_count);
  const double log_min = std::log(o.min_distance_m);
  const double log_max = std::log(o.max_distance_m);
  const double reach =
      std::sqrt(std::max(0.0, o.visibility_ratio * o.visibility_ratio - 1.0));
  while (static_cast<int>(route.landmarks.size()) < o.landmark_count) {
    SyntheticLandmark l;
    l.distance_m = std::exp(log_min + (log_max - log_min) * unit(rng));
    const double half_window = l.distance_m * reach;
    const double x = -half_window + (o.length_m + 2 * half_window) * unit(rng);
    const double side = unit(rng) < 0.5 ? -1.0 : 1.0;
    l.position_in_route = {x, Wiggle(o, x) + side * l.distance_m,
                           o.max_height_m * unit(rng)};
    for (uint8_t& b : l.descriptor.bytes) b = static_cast<uint8_t>(byte(rng));
    const uint64_t key = DescriptorKey(l.descriptor);
    if (route.index_by_descriptor_key.count(key) > 0) continue;
    route.index_by_descriptor_key[key] =
        static_cast<int32_t>(route.landmarks.size());
    route.landmarks.push_back(l);
    radius.push_back(o.visibility_ratio * l.distance_m);
  }

  // Sweep along x: a landmark can be visible only while |Δx| <= its radius.
  std::vector<int32_t> by_start(route.landmarks.size());
  for (std::size_t i = 0; i < by_start.size(); ++i) {
    by_start[i] = static_cast<int32_t>(i);
  }
  std::sort(by_start.begin(), by_start.end(), [&](int32_t a, int32_t b) {
    return route.landmarks[a].position_in_route.x() - radius[a] <
           route.landmarks[b].position_in_route.x() - radius[b];
  });
  std::size_t next_start = 0;
  std::vector<int32_t> active;
  std::vector<uint64_t> track(route.landmarks.size(), 0);
  uint64_t next_track_id = 1;
  // Bearings at the last viewframe, by world index (valid while its track
  // is the one recorded there).
  std::vector<uint64_t> last_track(route.landmarks.size(), 0);
  std::vector<Bearing> last_bearing(route.landmarks.size(), Bearing::UnitX());

  const int frames = static_cast<int>(std::floor(o.length_m / o.step_m)) + 1;
  std::vector<Bearing> reference, current, observed_bearing;
  std::vector<int32_t> visible, observed;
  for (int f = 0; f < frames; ++f) {
    const double s = f * o.step_m;
    const Eigen::Vector3d p(s, Wiggle(o, s), kCameraHeightM);
    while (next_start < by_start.size()) {
      const int32_t i = by_start[next_start];
      if (route.landmarks[i].position_in_route.x() - radius[i] > s) break;
      active.push_back(i);
      ++next_start;
    }
    // Pass 1: who is visible and tracked, and where (cheap: no copies).
    visible.clear();
    observed.clear();
    observed_bearing.clear();
    std::size_t kept = 0;
    for (int32_t i : active) {
      const Eigen::Vector3d& x = route.landmarks[i].position_in_route;
      if (x.x() + radius[i] < s) {
        track[i] = 0;
        continue;  // passed for good: leaves the active list
      }
      active[kept++] = i;
      if ((x - p).norm() > radius[i]) {
        track[i] = 0;
        continue;
      }
      visible.push_back(i);
      if (o.dropout > 0.0 && unit(rng) < o.dropout) {
        track[i] = 0;
        continue;
      }
      if (track[i] == 0) track[i] = next_track_id++;
      // One draw gives three uniform components of unit variance.
      const uint64_t bits = rng();
      const auto component = [bits](int k) {
        const double u = static_cast<double>((bits >> (21 * k)) & 0x1FFFFF) /
                         static_cast<double>(0x1FFFFF);
        return std::sqrt(3.0) * (2.0 * u - 1.0);
      };
      const Eigen::Vector3d noise(component(0), component(1), component(2));
      observed.push_back(i);
      observed_bearing.push_back(
          ((x - p).normalized() + o.bearing_noise_rad * noise).normalized());
    }
    active.resize(kept);

    reference.clear();
    current.clear();
    for (std::size_t j = 0; j < observed.size(); ++j) {
      const int32_t i = observed[j];
      if (last_track[i] != track[i]) continue;
      reference.push_back(last_bearing[i]);
      current.push_back(observed_bearing[j]);
    }
    const Result<double> delta_t = DeltaT(reference, current, o.huber_b);
    const bool trigger = route.viewframes.empty() || f == frames - 1 ||
                         !delta_t.has_value() || *delta_t > o.delta_t_threshold;
    if (!trigger) continue;
    // Pass 2: the viewframe teaching hands to the map.
    SyntheticViewframe frame;
    frame.position_in_route = p;
    frame.visible_world = visible;
    frame.tracked_world = observed;
    frame.tracked.reserve(observed.size());
    for (std::size_t j = 0; j < observed.size(); ++j) {
      const int32_t i = observed[j];
      frame.tracked.push_back(
          {track[i], route.landmarks[i].descriptor, observed_bearing[j]});
      last_track[i] = track[i];
      last_bearing[i] = observed_bearing[j];
    }
    std::sort(frame.visible_world.begin(), frame.visible_world.end());
    route.viewframes.push_back(std::move(frame));
  }
  return route;
}

Result<LtMap> TeachSyntheticRoute(const SyntheticRoute& route,
                                  const LtMap::Options& options) {
  Result<LtMap> map = LtMap::Create(options);
  if (!map) return map.error();
  for (const SyntheticViewframe& v : route.viewframes) {
    if (Status added = map->AddViewframe(v.tracked, v.position_in_route);
        !added) {
      return added.error();
    }
  }
  map->FinishTeach();
  return map;
}

Result<RouteFidelity> MeasureFidelity(const LtMap& map,
                                      const SyntheticRoute& route) {
  if (map.viewframe_count() != static_cast<int>(route.viewframes.size())) {
    return InvalidArgument("map has " + std::to_string(map.viewframe_count()) +
                           " viewframes but the route " +
                           std::to_string(route.viewframes.size()) +
                           "; fidelity needs them one to one");
  }
  RouteFidelity out;
  std::vector<int32_t> branch;
  std::vector<int32_t> held;
  std::vector<int> first_viewframe(map.node_count(), -1);
  for (int k = 0; k < map.viewframe_count(); ++k) {
    const SyntheticViewframe& truth = route.viewframes[k];
    map.BranchNodes(k, &branch);
    held.clear();
    for (int32_t n : branch) {
      if (first_viewframe[n] < 0) first_viewframe[n] = k;
      for (const Landmark& l : map.node_landmarks(n)) {
        held.push_back(route.WorldIndexOf(l.descriptor));
      }
    }
    std::vector<int32_t> observed = truth.tracked_world;
    std::sort(observed.begin(), observed.end());
    std::vector<int32_t> held_sorted = held;
    std::sort(held_sorted.begin(), held_sorted.end());
    int64_t found = 0;
    for (int32_t i : observed) {
      found += std::binary_search(held_sorted.begin(), held_sorted.end(), i);
    }
    int64_t visible = 0;
    for (int32_t i : held) {
      visible += std::binary_search(truth.visible_world.begin(),
                                    truth.visible_world.end(), i);
    }
    out.recall.push_back(observed.empty()
                             ? 1.0
                             : static_cast<double>(found) /
                                   static_cast<double>(observed.size()));
    out.precision.push_back(held.empty()
                                ? 1.0
                                : static_cast<double>(visible) /
                                      static_cast<double>(held.size()));
  }
  out.level_landmarks.assign(map.height(), 0);
  out.level_mean_distance_m.assign(map.height(), 0.0);
  for (int n = 0; n < map.node_count(); ++n) {
    const int k = first_viewframe[n];
    if (k < 0) continue;
    const int depth = map.node_depth(n);
    for (const Landmark& l : map.node_landmarks(n)) {
      const int32_t i = route.WorldIndexOf(l.descriptor);
      if (i < 0) continue;
      out.level_mean_distance_m[depth] += route.landmarks[i].distance_m;
      ++out.level_landmarks[depth];
    }
  }
  for (std::size_t d = 0; d < out.level_landmarks.size(); ++d) {
    if (out.level_landmarks[d] > 0) {
      out.level_mean_distance_m[d] /=
          static_cast<double>(out.level_landmarks[d]);
    }
  }
  out.recall_median = Median(out.recall);
  out.precision_median = Median(out.precision);
  return out;
}

}  // namespace ltnav::engine
