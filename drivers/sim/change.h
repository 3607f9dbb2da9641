#pragma once

// What differs between teaching a route and repeating it, and between the
// simulated sensor and its nominal figures: the realism levels of
// `ltnav experiment --change none|mild|strong` (drivers/sim/README.md gives
// the numbers and what they do to matching). Everything is drawn from
// seeds: the same level and seeds give the same worlds and sensors.
//
// Three kinds of draw:
// - the scene at the repeat (ChangedWorld, from the repeat's seed): light
//   and exposure change the look and the detection stability of a share of
//   the landmarks; some furniture is moved or taken away;
// - every run (TimetabledWorld, SensorFor's run part): people walk on a
//   timetable of their own, not in step with the teach; the bearing noise
//   of the camera is drawn around its nominal value;
// - the robot (SensorFor's robot part, from the teach seed, the same for a
//   teach and its repeats): the mirror calibration error.
// The floor's unevenness is the world's (OmniCameraOptions), the command
// latency the harness's (drivers/sim/experiment.h).

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "drivers/sim/omni_camera.h"
#include "drivers/sim/world.h"
#include "engine/common/result.h"
#include "engine/vision/matcher.h"

namespace ltnav::drivers::sim {

enum class ChangeLevel { kNone, kMild, kStrong };

std::string_view ChangeLevelName(ChangeLevel level);
// "none", "mild", "strong"; kInvalidArgument naming the value otherwise.
engine::Result<ChangeLevel> ParseChangeLevel(std::string_view name);

// Every figure 0 / false / 1 (the factors) means that realism feature is
// off; ChangeOptions{} is the clean simulator.
struct ChangeOptions {
  // Teach -> repeat, the scene (ChangedWorld).
  // Share of the static landmarks that light and exposure change: their
  // stability is drawn again, uniform in [relit_stability_min, 1], and
  // each bit of their descriptor flips with probability relit_bit_flip.
  double relit_share = 0.0;
  double relit_stability_min = 0.3;
  double relit_bit_flip = 0.0;
  // Share of the furniture clusters moved (by a distance uniform in
  // [moved_min_m, moved_max_m], any direction, with their obstacle) and
  // share taken away (never detected, obstacle gone).
  double cluster_moved_share = 0.0;
  double cluster_removed_share = 0.0;
  double moved_min_m = 0.2;
  double moved_max_m = 0.8;
  // People move furniture, but not into the walkway: a cluster is moved
  // only where its collision geometry stays at least this far from the
  // polyline of every teach path of the world (or, if it already stood
  // closer, no closer than it stood); otherwise it stays where it was. A
  // desk pushed across the route blocks any base that has no obstacle
  // avoidance, which is not what a changed scene tests. It only bounds the
  // furniture feature, so it is on even in ChangeOptions{}. 0: off (moved
  // furniture may land on the route).
  double walkway_clearance_m = 0.6;

  // Every run.
  // People start at a phase drawn per run (not the file's phase_s), and
  // hide what is behind them.
  bool people_timetable_per_run = false;
  bool people_occlude = false;
  // The run's bearing noise is the nominal one times a factor uniform in
  // [min, max]; the estimator keeps its own default.
  double bearing_noise_min_factor = 1.0;
  double bearing_noise_max_factor = 1.0;
  // The robot's mirror calibration error: centre offset uniform in
  // [0, max] px towards a uniform azimuth; elevation scale error uniform
  // in ±max.
  double mirror_centre_offset_max_px = 0.0;
  double elevation_scale_error_max = 0.0;
  // The floor's slope (OmniCameraOptions::floor_tilt_max_rad).
  double floor_tilt_max_rad = 0.0;
  // The descriptor model calibrated on real BRISK matches
  // (drivers/sim/descriptor_model.h: families of look-alikes, per-landmark
  // noise, scale and blur) for teach and repeat alike; false: independent
  // uniform descriptors.
  bool calibrated_descriptors = false;
  // Frames between an image and the command computed from it reaching the
  // wheels (the repeat; the teach operator watches the robot).
  int command_latency_frames = 0;

  // Names the field, the value and the rule.
  engine::Status Validate(const std::string& prefix = "") const;
};

// The figures of a level (drivers/sim/README.md).
ChangeOptions ChangeFor(ChangeLevel level);

// The world as the repeat `seed` finds it: relit landmarks, moved and
// removed furniture. Landmark ids stay (removed ones are never detected);
// `world` itself is unchanged. ChangeOptions{}: a copy of `world`.
World ChangedWorld(const World& world, const ChangeOptions& change,
                   uint64_t seed);

// `world` with its people on the timetable of run `seed`
// (people_timetable_per_run), else unchanged.
World TimetabledWorld(const World& world, const ChangeOptions& change,
                      uint64_t seed);

// The camera of one run: `nominal` with the run's bearing noise (from
// `run_seed`), the robot's mirror calibration error (from `robot_seed`),
// the floor's tilt and people's occlusion as `change` asks.
OmniCameraOptions SensorFor(const OmniCameraOptions& nominal,
                            const ChangeOptions& change, uint64_t robot_seed,
                            uint64_t run_seed);

// How much of what teaching saw the repeat still matches: at each of
// `poses` (standing still), a frame of the teach camera in `teach_world`
// and one of the repeat camera in `repeat_world` are matched by
// MatchLandmarks(`match`); the rate is the correct matches (the same world
// landmark) over the teach frame's detections of world landmarks.
struct TrueMatchRate {
  double rate = 0.0;
  int64_t teach_detections = 0;
  int64_t true_matches = 0;
  int64_t false_matches = 0;
};
TrueMatchRate MeasureTrueMatchRate(const World& teach_world,
                                   const OmniCameraOptions& teach_camera,
                                   const World& repeat_world,
                                   const OmniCameraOptions& repeat_camera,
                                   const std::vector<PlanarPose>& poses,
                                   uint64_t seed,
                                   const engine::MatchOptions& match);

}  // namespace ltnav::drivers::sim
