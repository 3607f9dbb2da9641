#include "drivers/sim/omni_camera.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <utility>

#include "drivers/sim/internal/validate.h"
#include "drivers/sim/polygon.h"
#include "engine/geometry/bearing.h"

namespace ltnav::drivers::sim {
namespace {

// Flips each bit of `d` with probability `p`, visiting only the flipped
// ones (geometric gaps), so a frame costs draws per flip, not per bit.
void FlipBits(double p, Random& random, engine::Descriptor& d) {
  if (!(p > 0.0)) return;
  const double log_keep = std::log1p(-p);
  constexpr int kBits = 512;
  int bit = -1;
  while (true) {
    const double u = 1.0 - random.Uniform();  // (0, 1]
    bit += 1 + static_cast<int>(std::floor(std::log(u) / log_keep));
    if (bit >= kBits || bit < 0) return;
    d.bytes[static_cast<size_t>(bit / 8)] ^=
        static_cast<uint8_t>(1u << (bit % 8));
  }
}

// A bearing moved off `l` by Gaussian noise of `sigma` per tangent axis.
engine::Bearing Perturb(const engine::Bearing& l, double sigma,
                        Random& random) {
  const Eigen::Vector3d helper = std::abs(l.z()) < 0.9
                                     ? Eigen::Vector3d::UnitZ()
                                     : Eigen::Vector3d::UnitX();
  const Eigen::Vector3d e1 = l.cross(helper).normalized();
  const Eigen::Vector3d e2 = l.cross(e1);
  const double a = random.Normal(0.0, sigma);
  const double b = random.Normal(0.0, sigma);
  return (l + a * e1 + b * e2).normalized();
}

// The image motion of a point `d` (camera to point, world frame) as the
// robot moves: the bearing's rate from translation (|v × l| / range), and
// the blur during the exposure [px], from that rate plus the turn rate's
// share about the vertical axis.
struct ImageMotion {
  double parallax_radps = 0.0;
  double blur_px = 0.0;
};
ImageMotion MotionInImage(const OmniCameraOptions& options,
                          const Eigen::Vector3d& d,
                          const PlanarPose& world_from_body,
                          const BodyMotion& motion) {
  const double range = d.norm();
  const Eigen::Vector3d velocity(
      motion.linear_mps * std::cos(world_from_body.yaw_rad),
      motion.linear_mps * std::sin(world_from_body.yaw_rad), 0.0);
  const Eigen::Vector3d l = d / range;
  ImageMotion m;
  m.parallax_radps = velocity.cross(l).norm() / range;
  const double rate = m.parallax_radps +
                      std::abs(motion.angular_radps) * std::hypot(l.x(), l.y());
  m.blur_px = rate * options.exposure_s / options.pixel_rad;
  return m;
}

}  // namespace

engine::Status OmniCameraOptions::Validate(const std::string& prefix) const {
  auto fail = [&](const char* name, const std::string& rule, double value) {
    return internal::UnderPointer(prefix, engine::Violation(name, rule, value));
  };
  const std::pair<const char*, double> positive[] = {
      {"rate_hz", rate_hz},
      {"height_m", height_m},
      {"min_range_m", min_range_m},
      {"max_range_m", max_range_m},
      {"pixel_rad", pixel_rad},
      {"max_view_angle_rad", max_view_angle_rad},
      {"view_change_scale_rad", view_change_scale_rad},
  };
  for (const auto& [name, value] : positive) {
    if (engine::Status s = engine::RequirePositive(name, value); !s) {
      return internal::UnderPointer(prefix, s);
    }
  }
  if (!(max_range_m > min_range_m))
    return fail("max_range_m", "> min_range_m", max_range_m);
  if (!(min_elevation_rad >= -engine::kPi / 2 &&
        min_elevation_rad < max_elevation_rad &&
        max_elevation_rad <= engine::kPi / 2)) {
    return fail("max_elevation_rad", "in (min_elevation_rad, π/2]",
                max_elevation_rad);
  }
  if (!(max_view_angle_rad <= engine::kPi / 2)) {
    return fail("max_view_angle_rad", "<= π/2", max_view_angle_rad);
  }
  const std::pair<const char*, double> non_negative[] = {
      {"bearing_noise_rad", bearing_noise_rad},
      {"exposure_s", exposure_s},
      {"mirror_centre_offset_px", mirror_centre_offset_px},
      {"floor_tilt_max_rad", floor_tilt_max_rad},
      {"scale_flip_per_octave", scale_flip_per_octave},
      {"blur_flip_per_px", blur_flip_per_px}};
  for (const auto& [name, value] : non_negative) {
    if (engine::Status s = engine::RequireNonNegative(name, value); !s) {
      return internal::UnderPointer(prefix, s);
    }
  }
  const std::pair<const char*, double> probabilities[] = {
      {"detection_max", detection_max},
      {"descriptor_noise", descriptor_noise},
      {"view_flip_max", view_flip_max},
      {"wrong_match_probability", wrong_match_probability},
  };
  for (const auto& [name, value] : probabilities) {
    if (!(value >= 0.0 && value <= 1.0)) return fail(name, "in [0, 1]", value);
  }
  if (clutter_per_frame < 0)
    return fail("clutter_per_frame", ">= 0", clutter_per_frame);
  if (descriptor_noise_shape < 0 || descriptor_noise_shape > 8)
    return fail("descriptor_noise_shape", "in [0, 8]", descriptor_noise_shape);
  if (!(scale_reference_px > 0.0))
    return fail("scale_reference_px", "> 0", scale_reference_px);
  if (!(ring_radius_px > 0.0))
    return fail("ring_radius_px", "> 0", ring_radius_px);
  if (!(floor_wavelength_m > 0.0))
    return fail("floor_wavelength_m", "> 0", floor_wavelength_m);
  if (!(std::abs(elevation_scale_error) <= 0.5))
    return fail("elevation_scale_error", "in [-0.5, 0.5]",
                elevation_scale_error);
  if (!(floor_tilt_max_rad <= engine::DegToRad(10.0)))
    return fail("floor_tilt_max_rad", "<= 10°", floor_tilt_max_rad);
  if (!std::isfinite(mirror_centre_azimuth_rad))
    return fail("mirror_centre_azimuth_rad", "finite",
                mirror_centre_azimuth_rad);
  return engine::OkStatus();
}

OmniCameraModel::OmniCameraModel(const OmniCameraOptions& options,
                                 const World& world)
    : options_(options), world_(world) {
  LTNAV_CHECK(options_.Validate().has_value())
      << options_.Validate().error().message;
}

Eigen::Vector3d OmniCameraModel::CameraPosition(
    const PlanarPose& world_from_body) const {
  return Eigen::Vector3d(world_from_body.x_m, world_from_body.y_m,
                         options_.height_m);
}

Eigen::Vector3d OmniCameraModel::LandmarkPosition(int32_t id,
                                                  double t_s) const {
  const WorldLandmark& l = world_.landmarks[static_cast<size_t>(id)];
  if (l.moving_object < 0) return l.position_m;
  const Eigen::Vector2d centre =
      MovingCentre(static_cast<size_t>(l.moving_object), t_s);
  return l.position_m + Eigen::Vector3d(centre.x(), centre.y(), 0.0);
}

Eigen::Vector2d OmniCameraModel::MovingCentre(size_t index, double t_s) const {
  if (moving_centres_ != nullptr) return (*moving_centres_)[index];
  return MovingObjectPosition(world_.moving_objects[index], t_s);
}

bool OmniCameraModel::LineOfSight(const Eigen::Vector3d& camera_m,
                                  const Eigen::Vector3d& point_m) const {
  const Eigen::Vector2d a = camera_m.head<2>();
  const Eigen::Vector2d b = point_m.head<2>();
  const Eigen::Vector2d lo = a.cwiseMin(b);
  const Eigen::Vector2d hi = a.cwiseMax(b);
  for (const Obstacle& o : world_.obstacles) {
    if ((o.max_m.array() < lo.array()).any() ||
        (o.min_m.array() > hi.array()).any())
      continue;
    bool blocked = false;
    // The sight line's height is linear along it: it is below the top
    // somewhere over the footprint iff it is below at an edge crossing.
    ForEachCrossing(o.footprint_m, a, b, [&](double s) {
      if (camera_m.z() + s * (point_m.z() - camera_m.z()) < o.height_m)
        blocked = true;
    });
    if (blocked) return false;
  }
  return true;
}

double OmniCameraModel::ViewAngle(const WorldLandmark& landmark,
                                  const Eigen::Vector3d& position_m,
                                  const Eigen::Vector3d& camera_m) const {
  if (landmark.normal.isZero()) return 0.0;
  const Eigen::Vector2d to_camera = (camera_m - position_m).head<2>();
  const double n = to_camera.norm();
  if (n == 0.0) return 0.0;  // straight above or below: a top texture
  return std::acos(std::clamp(landmark.normal.dot(to_camera) / n, -1.0, 1.0));
}

Eigen::Vector2d OmniCameraModel::RollPitch(
    const PlanarPose& world_from_body) const {
  if (!(options_.floor_tilt_max_rad > 0.0)) return Eigen::Vector2d::Zero();
  // The floor's slope: two crossed waves per axis with phases of the
  // world's seed, |slope| <= floor_tilt_max_rad.
  const double k = 2.0 * engine::kPi / options_.floor_wavelength_m;
  const auto phase = [&](uint64_t i) {
    return 2.0 * engine::kPi * HashUniform(world_.seed ^ 0x666c6f6f72, i);
  };
  const double x = world_from_body.x_m;
  const double y = world_from_body.y_m;
  const double a = options_.floor_tilt_max_rad / std::sqrt(2.0);
  const double gx =
      a * std::sin(k * x + phase(0)) * std::cos(0.7 * k * y + phase(1));
  const double gy =
      a * std::sin(k * y + phase(2)) * std::cos(0.8 * k * x + phase(3));
  // Nose up on a rising floor: pitch is the slope along the heading, roll
  // the slope across it.
  const double c = std::cos(world_from_body.yaw_rad);
  const double s = std::sin(world_from_body.yaw_rad);
  const double along = gx * c + gy * s;
  const double across = -gx * s + gy * c;
  return {across, -along};  // roll about +x, pitch about +y (REP-103)
}

bool OmniCameraModel::HiddenByPeople(const Eigen::Vector3d& camera_m,
                                     const Eigen::Vector3d& point_m, double t_s,
                                     int32_t carrier) const {
  if (!options_.moving_objects_occlude) return false;
  const Eigen::Vector2d a = camera_m.head<2>();
  const Eigen::Vector2d ab = point_m.head<2>() - a;
  const double len2 = ab.squaredNorm();
  for (size_t i = 0; i < world_.moving_objects.size(); ++i) {
    if (static_cast<int32_t>(i) == carrier) continue;
    const MovingObject& m = world_.moving_objects[i];
    const Eigen::Vector2d centre = MovingCentre(i, t_s);
    const double u =
        len2 > 0.0 ? std::clamp((centre - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
    if ((a + u * ab - centre).norm() >= m.radius_m) continue;
    // Below the person's top where the sight line passes closest.
    if (camera_m.z() + u * (point_m.z() - camera_m.z()) < m.height_m)
      return true;
  }
  return false;
}

engine::Bearing OmniCameraModel::Distort(
    const Eigen::Vector3d& l, const Eigen::Vector2d& roll_pitch) const {
  Eigen::Vector3d v = l;
  if (!roll_pitch.isZero()) {
    // The level direction seen from the tilted body: body_from_level.
    const Eigen::Matrix3d level_from_body =
        (Eigen::AngleAxisd(roll_pitch.x(), Eigen::Vector3d::UnitX()) *
         Eigen::AngleAxisd(roll_pitch.y(), Eigen::Vector3d::UnitY()))
            .toRotationMatrix();
    v = level_from_body.transpose() * v;
  }
  if (options_.mirror_centre_offset_px == 0.0 &&
      options_.elevation_scale_error == 0.0) {
    return v;  // a rotation of a unit vector, or `l` itself
  }
  const double azimuth = std::atan2(v.y(), v.x());
  const double elevation = std::asin(std::clamp(v.z() / v.norm(), -1.0, 1.0));
  const double off = azimuth - options_.mirror_centre_azimuth_rad;
  const double reported_elevation =
      elevation * (1.0 + options_.elevation_scale_error) +
      options_.mirror_centre_offset_px * options_.pixel_rad * std::cos(off);
  const double reported_azimuth = azimuth + options_.mirror_centre_offset_px /
                                                options_.ring_radius_px *
                                                std::sin(off);
  return engine::BearingFromAzEl(reported_azimuth, reported_elevation);
}

bool OmniCameraModel::InRangeAndBand(
    const Eigen::Vector3d& camera_to_point_m) const {
  const double range = camera_to_point_m.norm();
  if (!(range >= options_.min_range_m && range <= options_.max_range_m))
    return false;
  const double elevation = std::asin(camera_to_point_m.z() / range);
  return elevation >= options_.min_elevation_rad &&
         elevation <= options_.max_elevation_rad;
}

bool OmniCameraModel::Visible(const WorldLandmark& landmark,
                              const Eigen::Vector3d& position_m,
                              const Eigen::Vector3d& camera_m) const {
  if (!InRangeAndBand(position_m - camera_m)) return false;
  if (ViewAngle(landmark, position_m, camera_m) > options_.max_view_angle_rad)
    return false;
  return LineOfSight(camera_m, position_m);
}

double OmniCameraModel::DetectionProbability(const WorldLandmark& landmark,
                                             const Eigen::Vector3d& position_m,
                                             const Eigen::Vector3d& camera_m,
                                             const PlanarPose& world_from_body,
                                             const BodyMotion& motion) const {
  const double view = ViewAngle(landmark, position_m, camera_m);
  if (view > options_.max_view_angle_rad) return 0.0;
  const Eigen::Vector3d d = position_m - camera_m;
  const double range = d.norm();
  const double size_px = landmark.size_m / range / options_.pixel_rad;
  const double size_term = 1.0 - std::exp(-size_px * size_px);
  const ImageMotion image = MotionInImage(options_, d, world_from_body, motion);
  const double blur_term = std::exp(-0.5 * image.blur_px * image.blur_px);
  // The viewing angle changes by the parallax between frames: a near
  // landmark's appearance changes faster than the detector can keep up.
  const double change =
      image.parallax_radps / options_.rate_hz / options_.view_change_scale_rad;
  const double change_term = std::exp(-change * change);
  return landmark.stability * options_.detection_max * size_term *
         std::sqrt(std::cos(view)) * blur_term * change_term;
}

engine::Descriptor OmniCameraModel::ViewDescriptor(
    const WorldLandmark& landmark, double view_rad, double range_m) const {
  engine::Descriptor d = landmark.descriptor;
  // Nested sets: the bits changed at a share are a subset of those at a
  // larger share, so two views differ by the difference of their shares.
  const auto flip_share = [&](uint64_t key, double changed) {
    for (int bit = 0; bit < 512; ++bit) {
      if (HashUniform(key, static_cast<uint64_t>(bit)) < changed) {
        d.bytes[static_cast<size_t>(bit / 8)] ^=
            static_cast<uint8_t>(1u << (bit % 8));
      }
    }
  };
  const uint64_t key =
      landmark.look_key != 0
          ? landmark.look_key
          : (world_.seed << 32) ^ static_cast<uint64_t>(landmark.id);
  const double changed = options_.view_flip_max *
                         std::min(1.0, view_rad / options_.max_view_angle_rad);
  if (changed > 0.0) flip_share(key, changed);
  if (options_.scale_flip_per_octave > 0.0 && range_m > 0.0) {
    // Octaves away from the range where the feature spans
    // scale_reference_px: nearer and farther change different bits.
    const double reference_m =
        landmark.size_m / (options_.scale_reference_px * options_.pixel_rad);
    const double octaves = std::log2(range_m / reference_m);
    const double share =
        std::min(0.5, options_.scale_flip_per_octave * std::abs(octaves));
    flip_share(Mix64(key ^ (octaves < 0.0 ? 0x6e656172ULL : 0x666172ULL)),
               share);
  }
  return d;
}

double OmniCameraModel::BlurPx(const Eigen::Vector3d& position_m,
                               const Eigen::Vector3d& camera_m,
                               const PlanarPose& world_from_body,
                               const BodyMotion& motion) const {
  return MotionInImage(options_, position_m - camera_m, world_from_body, motion)
      .blur_px;
}

void OmniCameraModel::Observe(const PlanarPose& world_from_body,
                              const BodyMotion& motion, double t_s,
                              Random& random, engine::Observation& observation,
                              FrameTruth& truth) const {
  observation.landmarks.clear();
  truth.landmarks.clear();
  const Eigen::Vector3d camera = CameraPosition(world_from_body);
  const double c = std::cos(world_from_body.yaw_rad);
  const double s = std::sin(world_from_body.yaw_rad);
  auto to_body = [&](const Eigen::Vector3d& d) {  // body_from_world rotation
    return Eigen::Vector3d(c * d.x() + s * d.y(), -s * d.x() + c * d.y(),
                           d.z());
  };
  const Eigen::Vector2d roll_pitch = RollPitch(world_from_body);
  // Per detection, when the model varies it: the per-frame flip share.
  std::vector<double> frame_noise;
  const int32_t landmark_count = static_cast<int32_t>(world_.landmarks.size());
  for (int32_t id = 0; id < landmark_count; ++id) {
    const WorldLandmark& landmark = world_.landmarks[static_cast<size_t>(id)];
    const Eigen::Vector3d position = LandmarkPosition(id, t_s);
    const Eigen::Vector3d d = position - camera;
    if (!InRangeAndBand(d)) continue;
    const double range = d.norm();
    const double p = DetectionProbability(landmark, position, camera,
                                          world_from_body, motion);
    if (!random.Bernoulli(p)) continue;
    if (!LineOfSight(camera, position)) continue;
    if (HiddenByPeople(camera, position, t_s, landmark.moving_object)) continue;

    truth.landmarks.push_back(LandmarkTruth{id, id, range});
    observation.landmarks.push_back(
        {Perturb(Distort(to_body(d / range), roll_pitch),
                 options_.bearing_noise_rad, random),
         ViewDescriptor(landmark, ViewAngle(landmark, position, camera),
                        range)});
    if (options_.blur_flip_per_px > 0.0 ||
        options_.descriptor_noise_shape > 0) {
      double noise = options_.descriptor_noise;
      if (options_.descriptor_noise_shape > 0) {
        // Gamma(k, 1/k): the mean of k unit exponentials of the landmark.
        double sum = 0.0;
        const uint64_t key =
            Mix64((world_.seed << 32) ^ static_cast<uint64_t>(landmark.id) ^
                  0x6e6f697365ULL);
        for (int j = 0; j < options_.descriptor_noise_shape; ++j)
          sum -= std::log1p(-HashUniform(key, static_cast<uint64_t>(j)));
        noise *= sum / options_.descriptor_noise_shape;
      }
      noise += options_.blur_flip_per_px *
               BlurPx(position, camera, world_from_body, motion);
      frame_noise.push_back(std::min(0.5, noise));
    }
  }
  // Look-alikes: a detection that carries the appearance of another one in
  // the same frame (repeated texture), so a matcher pairs it wrongly.
  const size_t detected = observation.landmarks.size();
  std::vector<engine::Descriptor> looks(detected);
  for (size_t i = 0; i < detected; ++i)
    looks[i] = observation.landmarks[i].descriptor;
  for (size_t i = 0; i < detected; ++i) {
    if (detected > 1 && random.Bernoulli(options_.wrong_match_probability)) {
      size_t other = static_cast<size_t>(random.Index(detected - 1));
      if (other >= i) ++other;
      truth.landmarks[i].descriptor_id = truth.landmarks[other].landmark_id;
      observation.landmarks[i].descriptor = looks[other];
    }
    FlipBits(frame_noise.empty() ? options_.descriptor_noise : frame_noise[i],
             random, observation.landmarks[i].descriptor);
  }
  for (int i = 0; i < options_.clutter_per_frame; ++i) {
    const double azimuth = random.Uniform(-engine::kPi, engine::kPi);
    const double elevation =
        random.Uniform(options_.min_elevation_rad, options_.max_elevation_rad);
    observation.landmarks.push_back(
        {engine::BearingFromAzEl(azimuth, elevation),
         RandomDescriptor(random)});
    truth.landmarks.push_back(LandmarkTruth{});
  }
  // A detector reports in no particular order (Fisher–Yates, both lists).
  for (size_t i = observation.landmarks.size(); i > 1; --i) {
    const size_t j = static_cast<size_t>(random.Index(i));
    std::swap(observation.landmarks[i - 1], observation.landmarks[j]);
    std::swap(truth.landmarks[i - 1], truth.landmarks[j]);
  }
}

}  // namespace ltnav::drivers::sim
