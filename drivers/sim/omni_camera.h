#pragma once

// The simulated catadioptric camera and its feature front-end (paper §V–VI):
// per frame, the landmarks a BRISK detector would find in the unwarped
// panorama, as bearings in the body frame with descriptors.
//
// Visibility: inside the mirror's elevation band, within range, line of
// sight clear of the obstacles (prisms), facing the camera. Detection is a
// draw with probability
//   stability · detection_max · size_term · view_term · blur_term · change_term
// size_term   = 1 - exp(-(α/pixel)²), α = size/range: far small texture fades;
// view_term   = sqrt(cos θ), θ the angle between the surface normal and the
//               line of sight (foreshortening), 0 beyond max_view_angle;
// blur_term   = exp(-(b/pixel)²/2), b the image motion during the exposure
//               from translation (|v × l|/range) and rotation;
// change_term = exp(-(Δθ/view_change_scale)²), Δθ the viewing-angle change
//               between frames from parallax (|v × l|/range/rate):
// near landmarks flicker while driving, far ones persist.
// Descriptors: the landmark's own 512 bits, with the bits of a per-landmark
// random subset flipped that grows with θ (so wide view changes stop
// matching, as with BRISK), plus per-frame noise flips. Outliers: a fraction
// of detections carry the descriptor of another detection in the same frame
// (repeated texture: wrong matches), a few
// clutter detections carry fresh random ones, and moving objects move.

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "drivers/base.h"
#include "drivers/sim/random.h"
#include "drivers/sim/world.h"
#include "engine/common/angles.h"
#include "engine/common/observation.h"
#include "engine/common/result.h"

namespace ltnav::drivers::sim {

struct OmniCameraOptions {
  double rate_hz = 5.0;  // paper §VI
  double height_m =
      0.6;  // mirror centre above the ground, over the body origin
  // The paper's panorama: 172 rows at 0.5°/px = 86° of elevation.
  double min_elevation_rad = engine::DegToRad(-36.0);
  double max_elevation_rad = engine::DegToRad(50.0);
  double min_range_m = 0.3;  // nearer: under the mirror, out of focus
  double max_range_m = 2500.0;
  double pixel_rad = engine::DegToRad(0.5);          // panorama resolution
  double bearing_noise_rad = engine::DegToRad(0.5);  // one sigma per axis
  double detection_max = 0.97;  // repeatability of the detector at best
  double max_view_angle_rad = engine::DegToRad(80.0);
  double exposure_s = 0.01;
  double view_change_scale_rad = engine::DegToRad(10.0);
  double descriptor_noise = 0.03;  // per-frame probability of a bit flip
  double view_flip_max = 0.25;     // fraction of bits changed at max view angle
  double wrong_match_probability = 0.05;
  int clutter_per_frame = 15;

  // Realism (all off by default; drivers/sim/change.h draws them per run).
  // People (moving objects) hide what is behind them: a cylinder of their
  // radius_m and height_m cuts the line of sight.
  bool moving_objects_occlude = false;
  // Mirror calibration error. The unwarping assumes the ring centre
  // mirror_centre_offset_px away from where it is, towards body azimuth
  // mirror_centre_azimuth_rad: a feature at azimuth a is reported
  // offset·pixel_rad·cos(a − φ) too high and offset/ring_radius_px·
  // sin(a − φ) turned; elevations are reported (1 + elevation_scale_error)
  // times their true value (a wrong mirror profile).
  double mirror_centre_offset_px = 0.0;
  double mirror_centre_azimuth_rad = 0.0;
  double ring_radius_px = 160.0;  // mean radius of the ring on the sensor
  double elevation_scale_error = 0.0;
  // Floor unevenness: the body rolls and pitches with the local slope of
  // the floor, a smooth field of the world (the same in every run at the
  // same place) of at most floor_tilt_max_rad, waves of
  // floor_wavelength_m. The bearings are then in the tilted body frame;
  // the engine assumes a level one.
  double floor_tilt_max_rad = 0.0;
  double floor_wavelength_m = 2.5;

  // Descriptor model (drivers/sim/descriptor_model.h; 0: off). Per octave
  // of range away from the range where the feature spans
  // scale_reference_px pixels, a further fixed per-landmark share of bits
  // changes (a larger or smaller BRISK pattern sees other pixels); the
  // per-frame noise grows by blur_flip_per_px per pixel of motion blur.
  double scale_flip_per_octave = 0.0;
  double scale_reference_px = 4.0;
  double blur_flip_per_px = 0.0;
  // 0: every landmark's per-frame noise is descriptor_noise. k in [1, 8]:
  // each landmark's own noise is descriptor_noise times a fixed factor
  // drawn per landmark from a gamma distribution of shape k and mean 1
  // (some keypoints are far less repeatable than others).
  int descriptor_noise_shape = 0;

  engine::Status Validate(const std::string& prefix = "") const;
};

// What really happened for one detection: the world landmark it belongs to
// (-1 for clutter) and whose descriptor it carries (differs for a wrong
// match; -1 for a fresh random one). Ground truth: never for the engine.
struct LandmarkTruth {
  int32_t landmark_id = -1;
  int32_t descriptor_id = -1;
  double range_m = 0.0;
};

// Ground truth of one frame, parallel to Observation::landmarks.
struct FrameTruth {
  engine::Timestamp stamp;
  PlanarPose world_from_body;
  PlanarPose odom_from_body;  // what the wheel odometry said at that time
  std::vector<LandmarkTruth> landmarks;
};

// The robot's motion at the frame, for motion blur.
struct BodyMotion {
  double linear_mps = 0.0;
  double angular_radps = 0.0;
};

// Thread-compatible; Observe() is const and draws only from the Random it
// is given. Holds `world` by reference: the world must outlive the model.
class OmniCameraModel {
 public:
  OmniCameraModel(const OmniCameraOptions& options, const World& world);

  // One frame at `world_from_body` and simulated time `t_s` (moving
  // objects). Fills `observation.landmarks` (shuffled, as a detector gives
  // no order) and `truth.landmarks`; stamps are the caller's.
  void Observe(const PlanarPose& world_from_body, const BodyMotion& motion,
               double t_s, Random& random, engine::Observation& observation,
               FrameTruth& truth) const;

  // Where landmark `id` is at time `t_s`, world frame.
  Eigen::Vector3d LandmarkPosition(int32_t id, double t_s) const;

  // Where the moving objects stand: by default where their timetables put
  // them at the frame's time (MovingObjectPosition); with `centres` (one
  // per World::moving_objects, world frame, m) there instead, whatever the
  // time: the simulator's people who give way (drivers/sim/people.h).
  // `centres` must outlive the model; nullptr: the timetables again.
  void UseMovingCentres(const std::vector<Eigen::Vector2d>* centres) {
    moving_centres_ = centres;
  }
  // The centre of moving object `index` at `t_s` (UseMovingCentres).
  Eigen::Vector2d MovingCentre(size_t index, double t_s) const;

  // The camera centre for a body pose, world frame.
  Eigen::Vector3d CameraPosition(const PlanarPose& world_from_body) const;

  // Geometry only, no draws: elevation band, range, facing, line of sight.
  bool Visible(const WorldLandmark& landmark, const Eigen::Vector3d& position_m,
               const Eigen::Vector3d& camera_m) const;
  bool LineOfSight(const Eigen::Vector3d& camera_m,
                   const Eigen::Vector3d& point_m) const;

  // The detection probability of a visible landmark (0 when not facing).
  double DetectionProbability(const WorldLandmark& landmark,
                              const Eigen::Vector3d& position_m,
                              const Eigen::Vector3d& camera_m,
                              const PlanarPose& world_from_body,
                              const BodyMotion& motion) const;

  // The body's roll and pitch from the floor's slope at `world_from_body`
  // (floor_tilt_max_rad), rad.
  Eigen::Vector2d RollPitch(const PlanarPose& world_from_body) const;

  // Whether a moving object other than `carrier` (-1: none) stands in the
  // line of sight at time `t_s` (moving_objects_occlude).
  bool HiddenByPeople(const Eigen::Vector3d& camera_m,
                      const Eigen::Vector3d& point_m, double t_s,
                      int32_t carrier) const;

  // The bearing the camera reports for the true body-frame direction `l`
  // (unit, level body frame) at roll/pitch `roll_pitch`: tilt and mirror
  // calibration error applied, before noise.
  engine::Bearing Distort(const Eigen::Vector3d& l,
                          const Eigen::Vector2d& roll_pitch) const;

  // The descriptor seen under view angle `view_rad` (and at `range_m`
  // for the scale part; <= 0: none), before per-frame noise.
  engine::Descriptor ViewDescriptor(const WorldLandmark& landmark,
                                    double view_rad,
                                    double range_m = 0.0) const;

  // The image motion of `landmark` at `position_m` during the exposure, px.
  double BlurPx(const Eigen::Vector3d& position_m,
                const Eigen::Vector3d& camera_m,
                const PlanarPose& world_from_body,
                const BodyMotion& motion) const;

  const OmniCameraOptions& options() const { return options_; }

 private:
  bool InRangeAndBand(const Eigen::Vector3d& camera_to_point_m) const;
  // The angle between the landmark's surface normal and the line of sight
  // to the camera; 0 for isotropic landmarks.
  double ViewAngle(const WorldLandmark& landmark,
                   const Eigen::Vector3d& position_m,
                   const Eigen::Vector3d& camera_m) const;

  OmniCameraOptions options_;
  const World& world_;
  const std::vector<Eigen::Vector2d>* moving_centres_ = nullptr;
};

}  // namespace ltnav::drivers::sim
