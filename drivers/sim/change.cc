#include "drivers/sim/change.h"

#include <cmath>
#include <map>
#include <utility>

#include "drivers/sim/internal/validate.h"
#include "drivers/sim/random.h"
#include "engine/common/angles.h"

namespace ltnav::drivers::sim {
namespace {

constexpr uint64_t kSceneStream = 0x7363656e65;            // "scene"
constexpr uint64_t kTimetableStream = 0x74696d657461626c;  // "timetabl"
constexpr uint64_t kNoiseStream = 0x6e6f697365;            // "noise"
constexpr uint64_t kMirrorStream = 0x6d6972726f72;         // "mirror"
// People's phases are drawn in [0, this): longer than any path's period.
constexpr double kTimetableSpanS = 3600.0;

}  // namespace

std::string_view ChangeLevelName(ChangeLevel level) {
  switch (level) {
    case ChangeLevel::kNone:
      return "none";
    case ChangeLevel::kMild:
      return "mild";
    case ChangeLevel::kStrong:
      return "strong";
  }
  return "none";
}

engine::Result<ChangeLevel> ParseChangeLevel(std::string_view name) {
  for (ChangeLevel l :
       {ChangeLevel::kNone, ChangeLevel::kMild, ChangeLevel::kStrong}) {
    if (name == ChangeLevelName(l)) return l;
  }
  return engine::InvalidArgument(
      "change level must be none, mild or strong, "
      "got '" +
      std::string(name) + "'");
}

engine::Status ChangeOptions::Validate(const std::string& prefix) const {
  const auto fail = [&](const char* name, const std::string& rule,
                        double value) {
    return internal::UnderPointer(prefix, engine::Violation(name, rule, value));
  };
  const std::pair<const char*, double> shares[] = {
      {"relit_share", relit_share},
      {"relit_stability_min", relit_stability_min},
      {"relit_bit_flip", relit_bit_flip},
      {"cluster_moved_share", cluster_moved_share},
      {"cluster_removed_share", cluster_removed_share},
  };
  for (const auto& [name, value] : shares) {
    if (!(value >= 0.0 && value <= 1.0)) return fail(name, "in [0, 1]", value);
  }
  if (!(cluster_moved_share + cluster_removed_share <= 1.0)) {
    return fail("cluster_removed_share", "<= 1 - cluster_moved_share",
                cluster_removed_share);
  }
  if (!(moved_min_m >= 0.0 && moved_max_m >= moved_min_m))
    return fail("moved_max_m", ">= moved_min_m >= 0", moved_max_m);
  if (!(bearing_noise_min_factor > 0.0 &&
        bearing_noise_max_factor >= bearing_noise_min_factor)) {
    return fail("bearing_noise_max_factor", ">= bearing_noise_min_factor > 0",
                bearing_noise_max_factor);
  }
  if (!(mirror_centre_offset_max_px >= 0.0 &&
        mirror_centre_offset_max_px <= 50.0)) {
    return fail("mirror_centre_offset_max_px", "in [0, 50]",
                mirror_centre_offset_max_px);
  }
  if (!(elevation_scale_error_max >= 0.0 && elevation_scale_error_max <= 0.5))
    return fail("elevation_scale_error_max", "in [0, 0.5]",
                elevation_scale_error_max);
  if (!(floor_tilt_max_rad >= 0.0 &&
        floor_tilt_max_rad <= engine::DegToRad(10.0))) {
    return fail("floor_tilt_max_rad", "in [0, 10°]", floor_tilt_max_rad);
  }
  if (command_latency_frames < 0 || command_latency_frames > 10)
    return fail("command_latency_frames", "in [0, 10]", command_latency_frames);
  return engine::OkStatus();
}

ChangeOptions ChangeFor(ChangeLevel level) {
  ChangeOptions c;
  if (level == ChangeLevel::kNone) return c;
  const bool strong = level == ChangeLevel::kStrong;
  c.relit_share = strong ? 0.45 : 0.2;
  c.relit_stability_min = strong ? 0.2 : 0.3;
  c.relit_bit_flip = strong ? 0.1 : 0.06;
  c.cluster_moved_share = strong ? 0.3 : 0.15;
  c.cluster_removed_share = strong ? 0.2 : 0.1;
  c.moved_min_m = 0.2;
  c.moved_max_m = strong ? 1.5 : 0.8;
  c.people_timetable_per_run = true;
  c.people_occlude = true;
  c.bearing_noise_min_factor = 0.8;
  c.bearing_noise_max_factor = strong ? 2.0 : 1.4;
  c.mirror_centre_offset_max_px = strong ? 3.0 : 1.5;
  c.elevation_scale_error_max = strong ? 0.02 : 0.01;
  c.floor_tilt_max_rad = engine::DegToRad(strong ? 2.0 : 1.0);
  c.command_latency_frames = strong ? 2 : 1;
  c.calibrated_descriptors = true;
  return c;
}

World ChangedWorld(const World& world, const ChangeOptions& change,
                   uint64_t seed) {
  World out = world;
  Random random(seed, kSceneStream);
  // Light and exposure.
  if (change.relit_share > 0.0) {
    for (WorldLandmark& l : out.landmarks) {
      if (l.moving_object >= 0) continue;
      if (!random.Bernoulli(change.relit_share)) continue;
      l.stability = random.Uniform(change.relit_stability_min, 1.0);
      for (int bit = 0; bit < 512; ++bit) {
        if (random.Bernoulli(change.relit_bit_flip)) {
          l.descriptor.bytes[static_cast<size_t>(bit / 8)] ^=
              static_cast<uint8_t>(1u << (bit % 8));
        }
      }
    }
  }
  // Furniture: one decision per cluster generator, in generator order.
  if (change.cluster_moved_share > 0.0 || change.cluster_removed_share > 0.0) {
    std::map<int32_t, std::pair<bool, Eigen::Vector2d>> fate;  // removed, by
    for (const WorldLandmark& l : out.landmarks) {
      if (l.kind != LandmarkKind::kCluster || fate.count(l.generator) > 0)
        continue;
      const double u = random.Uniform();
      const double phi = random.Uniform(-engine::kPi, engine::kPi);
      const double d = random.Uniform(change.moved_min_m, change.moved_max_m);
      if (u < change.cluster_removed_share) {
        fate[l.generator] = {true, Eigen::Vector2d::Zero()};
      } else if (u <
                 change.cluster_removed_share + change.cluster_moved_share) {
        fate[l.generator] = {false,
                             d * Eigen::Vector2d(std::cos(phi), std::sin(phi))};
      } else {
        fate[l.generator] = {false, Eigen::Vector2d::Zero()};
      }
    }
    for (WorldLandmark& l : out.landmarks) {
      if (l.kind != LandmarkKind::kCluster) continue;
      const auto& [removed, by] = fate.at(l.generator);
      if (removed) {
        l.stability = 0.0;
      } else {
        l.position_m.head<2>() += by;
      }
    }
    std::vector<Obstacle> obstacles;
    for (const Obstacle& o : out.obstacles) {
      const auto it = fate.find(o.generator);
      if (o.generator < 0 || it == fate.end()) {
        obstacles.push_back(o);
      } else if (!it->second.first) {
        obstacles.push_back(Shifted(o, it->second.second));
      }
    }
    out.obstacles = std::move(obstacles);
    // The furniture's collision geometry goes with it.
    std::vector<Solid> solids;
    for (const Solid& solid : out.solids) {
      const auto it = fate.find(solid.generator);
      if (solid.generator < 0 || it == fate.end()) {
        solids.push_back(solid);
      } else if (!it->second.first) {
        solids.push_back(Shifted(solid, it->second.second));
      }
    }
    out.solids = std::move(solids);
  }
  return out;
}

World TimetabledWorld(const World& world, const ChangeOptions& change,
                      uint64_t seed) {
  World out = world;
  if (!change.people_timetable_per_run) return out;
  Random random(seed, kTimetableStream);
  for (MovingObject& m : out.moving_objects)
    m.phase_s = random.Uniform(0.0, kTimetableSpanS);
  return out;
}

OmniCameraOptions SensorFor(const OmniCameraOptions& nominal,
                            const ChangeOptions& change, uint64_t robot_seed,
                            uint64_t run_seed) {
  OmniCameraOptions o = nominal;
  if (change.bearing_noise_max_factor != 1.0 ||
      change.bearing_noise_min_factor != 1.0) {
    Random noise(run_seed, kNoiseStream);
    o.bearing_noise_rad *= noise.Uniform(change.bearing_noise_min_factor,
                                         change.bearing_noise_max_factor);
  }
  if (change.mirror_centre_offset_max_px > 0.0 ||
      change.elevation_scale_error_max > 0.0) {
    Random mirror(robot_seed, kMirrorStream);
    o.mirror_centre_offset_px =
        mirror.Uniform(0.0, change.mirror_centre_offset_max_px);
    o.mirror_centre_azimuth_rad = mirror.Uniform(-engine::kPi, engine::kPi);
    o.elevation_scale_error = mirror.Uniform(-change.elevation_scale_error_max,
                                             change.elevation_scale_error_max);
  }
  o.floor_tilt_max_rad =
      std::max(o.floor_tilt_max_rad, change.floor_tilt_max_rad);
  o.moving_objects_occlude = o.moving_objects_occlude || change.people_occlude;
  return o;
}

TrueMatchRate MeasureTrueMatchRate(const World& teach_world,
                                   const OmniCameraOptions& teach_camera,
                                   const World& repeat_world,
                                   const OmniCameraOptions& repeat_camera,
                                   const std::vector<PlanarPose>& poses,
                                   uint64_t seed,
                                   const engine::MatchOptions& match) {
  const OmniCameraModel teach(teach_camera, teach_world);
  const OmniCameraModel repeat(repeat_camera, repeat_world);
  Random teach_random(seed, 0x7465616368);     // "teach"
  Random repeat_random(seed, 0x726570656174);  // "repeat"
  TrueMatchRate out;
  for (size_t i = 0; i < poses.size(); ++i) {
    const double t_s = 0.2 * static_cast<double>(i);
    engine::Observation a;
    engine::Observation b;
    FrameTruth ta;
    FrameTruth tb;
    teach.Observe(poses[i], {}, t_s, teach_random, a, ta);
    repeat.Observe(poses[i], {}, t_s, repeat_random, b, tb);
    for (const LandmarkTruth& t : ta.landmarks)
      out.teach_detections += t.landmark_id >= 0 ? 1 : 0;
    for (const engine::DescriptorMatch& m :
         engine::MatchLandmarks(a.landmarks, b.landmarks, match)) {
      const int32_t ia =
          ta.landmarks[static_cast<size_t>(m.reference_index)].landmark_id;
      const int32_t ib =
          tb.landmarks[static_cast<size_t>(m.current_index)].landmark_id;
      if (ia >= 0 && ia == ib) {
        ++out.true_matches;
      } else {
        ++out.false_matches;
      }
    }
  }
  out.rate = out.teach_detections > 0
                 ? static_cast<double>(out.true_matches) /
                       static_cast<double>(out.teach_detections)
                 : 0.0;
  return out;
}

}  // namespace ltnav::drivers::sim
