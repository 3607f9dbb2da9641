#pragma once

// Inputs and outputs of the Z∞ motion estimator (engine/README.md, paper §IV).

#include <Eigen/Core>
#include <string_view>
#include <vector>

#include "engine/geometry/bearing.h"

namespace ltnav::engine {

// One landmark seen from the reference view (a viewframe) and the current
// view. Both bearings are unit vectors in their own body frames (REP-103).
struct BearingMatch {
  Bearing bearing_in_reference;
  Bearing bearing_in_current;
  // Confidence of this match, e.g. from the tracker; >= 0. Scales the
  // landmark's term in the rotation fit and in M of Eq. 2–3 (w_i).
  double weight = 1.0;
  // Set for landmarks from the LT-map's upper nodes (paper §IV): far
  // candidates that the rotation RANSAC samples first. A hint, not a label:
  // a wrong hint costs iterations, not accuracy.
  bool prior_far = false;
};

// What the estimate could determine. The rotation is valid from kOk and
// kNoTranslation; a homing direction to act on only with kOk (a weaker one
// may come with either: ZinfEstimate::translation_weak).
enum class ZinfStatus {
  kOk,
  kTooFewMatches,  // fewer matches than Options::min_matches
  kNoFarSet,       // no rotation hypothesis kept enough far inliers
  kNoSpread,       // far set along one axis: rotation about it unobservable
  kNoTranslation,  // all flow within noise ("at the reference")
};

std::string_view ZinfStatusName(ZinfStatus status);

// A landmark a Z∞ estimate kept, for showing (the camera view of Fig. 5),
// in the current body frame. `taught_in_body` is its reference bearing
// turned by the estimated rotation: where the landmark would appear from the
// reference position with the current heading. A far landmark has it on top
// of `bearing_in_body`; a near one is displaced along its translational
// flow, away from the direction towards the reference position.
struct UsedLandmark {
  Eigen::Vector3d bearing_in_body = Eigen::Vector3d::UnitX();
  Eigen::Vector3d taught_in_body = Eigen::Vector3d::UnitX();
  bool far =
      false;  // fits the rotation (the far set), else the homing direction
};

struct ZinfEstimate {
  ZinfStatus status = ZinfStatus::kTooFewMatches;

  // Maps current-frame vectors into the reference frame: for a far landmark
  // bearing_in_reference ≈ reference_from_current · bearing_in_current.
  // Identity when !has_rotation().
  Eigen::Matrix3d reference_from_current = Eigen::Matrix3d::Identity();
  // Unit vector, reference (route) frame, from the current position towards
  // the reference position (engine/README.md, sign rule of Eq. 6): the best
  // direction the matches give. Set with kOk, and also with kNoTranslation
  // when a direction could be fitted at all (then translation_weak is true);
  // zero otherwise.
  Eigen::Vector3d homing_direction_in_reference = Eigen::Vector3d::Zero();
  // True when homing_direction_in_reference is set but not strong: the
  // status is kNoTranslation (its flow is within noise, "at the
  // reference"), or kOk whose flow the sign test does not confirm
  // (Options::min_strong_flow_sign_sigmas). A weak direction is right more
  // often than not when the robot moved, and means nothing when it did not;
  // the status alone keeps its meaning.
  bool translation_weak = false;
  // 1-σ angular error of the homing direction along its worst-determined
  // axis, predicted from the epipolar information of its inliers (assuming
  // they are right); π when undetermined, 0 without a direction.
  double homing_uncertainty_rad = 0.0;

  // Indices into the matches, ascending. The far set: translation-invariant
  // landmarks that fit the rotation. The near set: landmarks outside the far
  // set that fit the homing direction (epipolar plane and sign).
  std::vector<int> far_inliers;
  std::vector<int> near_inliers;

  // Per match: angle between bearing_in_reference and the derotated current
  // bearing (empty when no rotation hypothesis survived).
  std::vector<double> rotation_residuals_rad;
  // Per match: angular distance of the derotated current bearing from the
  // epipolar plane through the reference bearing and the homing direction
  // (empty without a homing direction).
  std::vector<double> epipolar_residuals_rad;
  double far_rms_residual_rad = 0.0;   // over far_inliers
  double near_rms_residual_rad = 0.0;  // epipolar, over near_inliers

  // Spread of the far set: asin √(1 − λ_max) of the far bearings' scatter
  // matrix (1/n Σ l lᵀ); 0 when they all lie along one axis, 54.7° for a
  // full sphere, 45° for a full horizon.
  double far_spread_rad = 0.0;
  // Largest azimuth gap between neighbouring far bearings (the §IV guard
  // keeps it at most Options::max_azimuth_gap_rad).
  double far_max_azimuth_gap_rad = 0.0;

  int rotation_iterations = 0;
  int translation_iterations = 0;

  bool has_rotation() const {
    return status == ZinfStatus::kOk || status == ZinfStatus::kNoTranslation;
  }
  bool has_homing_direction() const { return status == ZinfStatus::kOk; }
  // A direction to act on: kOk and not weak.
  bool has_strong_homing_direction() const {
    return has_homing_direction() && !translation_weak;
  }
  // Any direction, strong or weak.
  bool has_any_homing_direction() const {
    return !homing_direction_in_reference.isZero();
  }
};

}  // namespace ltnav::engine
