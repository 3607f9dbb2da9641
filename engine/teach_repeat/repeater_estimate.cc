// The Repeater's per-frame estimate against its target: matching, Z∞ on the
// whole branch and on the local nodes, synthetic far landmarks where the far
// set is missing (placed by the wheels' yaw or by the rotation against a
// neighbouring viewframe), the median window's entry and δ_t (see
// repeater.h).

#include <algorithm>
#include <cmath>
#include <optional>
#include <utility>

#include "engine/geometry/rotation.h"
#include "engine/ltmap/similarity.h"
#include "engine/teach_repeat/repeater.h"

namespace ltnav::engine {
namespace {

// Synthetic far landmarks standing in for a missing far set.
constexpr int kSyntheticFar = 12;

// The rotation about the vertical (the route frame's z) by `yaw_rad`.
Eigen::Matrix3d YawRotation(double yaw_rad) {
  return RotationFromAxisAngle(Eigen::Vector3d::UnitZ(), yaw_rad);
}

// Eq. 1 over the lowest (1 - trim) share of the per-landmark costs.
double TrimmedDeltaT(const std::vector<Bearing>& reference,
                     const std::vector<Bearing>& now, double b, double trim) {
  std::vector<double> costs(reference.size());
  for (size_t i = 0; i < reference.size(); ++i) {
    costs[i] = PseudoHuber(1.0 - reference[i].dot(now[i]), b);
  }
  const size_t keep = std::max<size_t>(
      1, static_cast<size_t>(
             std::ceil((1.0 - trim) * static_cast<double>(costs.size()))));
  std::nth_element(costs.begin(), costs.begin() + static_cast<long>(keep - 1),
                   costs.end());
  double sum = 0.0;
  for (size_t i = 0; i < keep; ++i) sum += costs[i];
  return sum / static_cast<double>(keep);
}

}  // namespace

Result<bool> Repeater::EstimateAnchored(const Eigen::Matrix3d& route_from_body,
                                        std::vector<BearingMatch>& matches,
                                        std::vector<Bearing>& observed,
                                        std::vector<char>& local,
                                        std::vector<char>& synthetic,
                                        ZinfEstimate& estimate) {
  std::vector<BearingMatch> with = matches;
  for (int j = 0; j < kSyntheticFar; ++j) {
    BearingMatch b;
    b.bearing_in_reference =
        BearingFromAzEl(2.0 * kPi * j / kSyntheticFar, j % 2 == 0 ? 0.3 : -0.3);
    b.bearing_in_current =
        (route_from_body.transpose() * b.bearing_in_reference).normalized();
    b.prior_far = true;
    with.push_back(b);
  }
  Result<ZinfEstimate> anchored = zinf_.Estimate(with);
  if (!anchored) return anchored.error();
  if (!anchored->has_rotation()) return false;
  for (int j = 0; j < kSyntheticFar; ++j) {
    observed.push_back(with[matches.size() + j].bearing_in_current);
    local.push_back(0);
    synthetic.push_back(1);
  }
  matches = std::move(with);
  estimate = std::move(*anchored);
  return true;
}

BearingMatch Repeater::Reference::Pair(const DescriptorMatch& m,
                                       const Observation& observation) const {
  BearingMatch b;
  b.bearing_in_reference = bearings[m.reference_index];
  b.bearing_in_current = observation.landmarks[m.current_index].bearing_in_body;
  b.prior_far = prior[m.reference_index] != 0;
  return b;
}

Result<std::optional<std::pair<Eigen::Matrix3d, int>>>
Repeater::NeighbourRotation(const std::vector<Descriptor>& current,
                            const Observation& observation) {
  if (!neighbours_loaded_) {
    neighbours_loaded_ = true;
    const int count = static_cast<int>(order_.size());
    for (int d = 1; d <= options_.neighbour_rotation_viewframes; ++d) {
      for (const int step : {step_ - d, step_ + d}) {
        if (step < 0 || step >= count) continue;
        neighbours_.emplace_back(order_[step], Reference{});
        LoadReference(order_[step], neighbours_.back().second);
      }
    }
  }
  std::vector<BearingMatch> matches;
  for (const auto& [viewframe, reference] : neighbours_) {
    matches.clear();
    for (const DescriptorMatch& m :
         MatchDescriptors(reference.descriptors, current, options_.match)) {
      matches.push_back(reference.Pair(m, observation));
    }
    Result<ZinfEstimate> estimate = zinf_.Estimate(matches);
    if (!estimate) return estimate.error();
    if (estimate->has_rotation()) {
      return std::optional(
          std::pair(estimate->reference_from_current, viewframe));
    }
  }
  return std::optional<std::pair<Eigen::Matrix3d, int>>();
}

Result<Repeater::FrameEstimate> Repeater::Estimate(
    const Observation& observation, RepeatTelemetry& out) {
  // Z∞ against the current viewframe (§V-B).
  std::vector<Descriptor> current;
  current.reserve(observation.landmarks.size());
  for (const LandmarkObservation& l : observation.landmarks) {
    current.push_back(l.descriptor);
  }
  const std::vector<DescriptorMatch> matched =
      MatchDescriptors(target_.descriptors, current, options_.match);
  std::vector<BearingMatch> matches;
  std::vector<char> local;
  // The measured bearing of each match: the second pass below replaces an
  // upper node's by its prediction.
  std::vector<Bearing> observed;
  matches.reserve(matched.size());
  observed.reserve(matched.size());
  for (const DescriptorMatch& m : matched) {
    const BearingMatch b = target_.Pair(m, observation);
    matches.push_back(b);
    observed.push_back(b.bearing_in_current);
    local.push_back(target_.local[m.reference_index]);
    out.local_matches += target_.local[m.reference_index];
  }
  out.matches = static_cast<int>(matches.size());
  Result<ZinfEstimate> estimate = zinf_.Estimate(matches);
  if (!estimate) return estimate.error();
  // No far set this frame (a sparse aisle: 25–40 matches, racks hiding the
  // far walls): with odometry, and within coast_max_m of the last rotation
  // Z∞ found (as far as coasting trusts the wheels), that rotation turned
  // by the wheels' yaw stands in for the far set, as synthetic far
  // landmarks placed where it predicts them, so the near matches still
  // give a direction. They carry no translation and are never reported.
  std::vector<char> synthetic(matches.size(), 0);
  bool odometry_rotation = false;
  if (!estimate->has_rotation() && have_rotation_ && odometry_ &&
      rotation_odometry_ && options_.coast_max_m > 0.0 &&
      DrivenBetween(*rotation_odometry_, *odometry_) < options_.coast_max_m) {
    const Eigen::Matrix3d predicted =
        route_from_body_at_rotation_ *
        YawRotation(odometry_->yaw_rad - rotation_odometry_->yaw_rad);
    Result<bool> anchored = EstimateAnchored(predicted, matches, observed,
                                             local, synthetic, *estimate);
    if (!anchored) return anchored.error();
    odometry_rotation = *anchored;
  }
  // Still none (a leg's start, no odometry, or too far from the last
  // rotation): the rotation against a neighbouring viewframe, in the same
  // route frame, places the synthetic far landmarks instead.
  if (!estimate->has_rotation() && options_.neighbour_rotation_viewframes > 0) {
    Result<std::optional<std::pair<Eigen::Matrix3d, int>>> neighbour =
        NeighbourRotation(current, observation);
    if (!neighbour) return neighbour.error();
    if (*neighbour) {
      const auto& [rotation, viewframe] = **neighbour;
      out.rotation_viewframe = viewframe;
      // A rotation from vision: an anchor for the wheels' yaw even when
      // the target's matches give no direction with it.
      route_from_body_ = rotation;
      have_rotation_ = true;
      route_from_body_at_rotation_ = rotation;
      rotation_odometry_ = odometry_;
      Result<bool> anchored = EstimateAnchored(rotation, matches, observed,
                                               local, synthetic, *estimate);
      if (!anchored) return anchored.error();
    }
  }
  // Translation from the local nodes only (see the header): the upper
  // nodes' far inliers join where the rotation puts them.
  if (estimate->has_rotation() && out.local_matches < out.matches) {
    std::vector<BearingMatch> second;
    std::vector<char> second_local;
    std::vector<Bearing> second_observed;
    std::vector<char> second_synthetic;
    for (size_t i = 0; i < matches.size(); ++i) {
      if (!local[i]) continue;
      second.push_back(matches[i]);
      second_local.push_back(1);
      second_observed.push_back(observed[i]);
      second_synthetic.push_back(0);
    }
    const Eigen::Matrix3d current_from_reference =
        estimate->reference_from_current.transpose();
    for (int i : estimate->far_inliers) {
      if (local[i]) continue;
      BearingMatch b = matches[i];
      b.bearing_in_current =
          (current_from_reference * b.bearing_in_reference).normalized();
      b.prior_far = true;
      second.push_back(b);
      second_local.push_back(0);
      second_observed.push_back(observed[i]);
      second_synthetic.push_back(synthetic[i]);
    }
    Result<ZinfEstimate> refined = zinf_.Estimate(second);
    if (!refined) return refined.error();
    if (refined->has_rotation()) {
      estimate = std::move(refined);
      matches = std::move(second);
      local = std::move(second_local);
      observed = std::move(second_observed);
      synthetic = std::move(second_synthetic);
    } else {
      // The rotation stands; the local landmarks gave no direction.
      estimate->status = ZinfStatus::kTooFewMatches;
      estimate->near_inliers.clear();
    }
  }
  out.zinf_status = estimate->status;
  int synthetic_inliers = 0;
  if (estimate->has_rotation()) {
    route_from_body_ = estimate->reference_from_current;
    have_rotation_ = true;
    if (!odometry_rotation) {
      // The wheels' prediction is no new anchor for the next one.
      route_from_body_at_rotation_ = route_from_body_;
      rotation_odometry_ = odometry_;
    }
    const Eigen::Matrix3d body_from_route = route_from_body_.transpose();
    out.used.reserve(estimate->far_inliers.size() +
                     estimate->near_inliers.size());
    for (const std::vector<int>* set :
         {&estimate->far_inliers, &estimate->near_inliers}) {
      for (int i : *set) {
        if (synthetic[i]) {
          ++synthetic_inliers;
          continue;
        }
        out.used.push_back(
            {observed[i],
             (body_from_route * matches[i].bearing_in_reference).normalized(),
             set == &estimate->far_inliers});
      }
    }
  } else if (have_rotation_ && odometry_ && rotation_odometry_) {
    // No rotation this frame: the last one, turned as the wheels turned.
    route_from_body_ =
        route_from_body_at_rotation_ *
        YawRotation(odometry_->yaw_rad - rotation_odometry_->yaw_rad);
  }
  FrameEstimate frame;
  frame.estimate = std::move(*estimate);
  frame.matches = std::move(matches);
  frame.local = std::move(local);
  frame.observed = std::move(observed);
  frame.synthetic = std::move(synthetic);
  frame.synthetic_inliers = synthetic_inliers;
  if (!frame.estimate.has_homing_direction() &&
      options_.direction_lookahead_viewframes > 0 && have_rotation_) {
    if (Status s = LookaheadDirection(current, observation, frame); !s) {
      return s.error();
    }
  }
  return frame;
}

Status Repeater::LookaheadDirection(const std::vector<Descriptor>& current,
                                    const Observation& observation,
                                    FrameEstimate& frame) {
  if (!ahead_loaded_) {
    ahead_loaded_ = true;
    const int count = static_cast<int>(order_.size());
    for (int d = 1; d <= options_.direction_lookahead_viewframes; ++d) {
      if (step_ + d >= count) break;
      ahead_.emplace_back();
      LoadReference(order_[step_ + d], ahead_.back());
    }
  }
  std::vector<BearingMatch> matches;
  std::vector<Bearing> observed;
  std::vector<char> local;
  std::vector<char> synthetic;
  for (const Reference& reference : ahead_) {
    matches.clear();
    observed.clear();
    local.clear();
    synthetic.clear();
    for (const DescriptorMatch& m :
         MatchDescriptors(reference.descriptors, current, options_.match)) {
      matches.push_back(reference.Pair(m, observation));
      observed.push_back(matches.back().bearing_in_current);
      local.push_back(reference.local[m.reference_index]);
      synthetic.push_back(0);
    }
    // The rotation of this frame anchors it: the same route frame.
    ZinfEstimate estimate;
    Result<bool> anchored = EstimateAnchored(
        route_from_body_, matches, observed, local, synthetic, estimate);
    if (!anchored) return anchored.error();
    if (*anchored && estimate.has_homing_direction()) {
      int real = 0;
      for (const std::vector<int>* set :
           {&estimate.far_inliers, &estimate.near_inliers}) {
        for (int i : *set) real += synthetic[i] ? 0 : 1;
      }
      frame.lookahead_direction = estimate.homing_direction_in_reference;
      frame.lookahead_n = real;
      return Status();
    }
  }
  return Status();
}

void Repeater::PushDirection(const FrameEstimate& frame, Timestamp stamp) {
  const ZinfEstimate& estimate = frame.estimate;
  WindowEntry entry;
  entry.step = step_;
  if (estimate.has_homing_direction() && !indistinct_target_) {
    entry.valid = true;
    entry.direction_in_route =
        AzElFromBearing(estimate.homing_direction_in_reference);
    entry.n = static_cast<int>(estimate.far_inliers.size() +
                               estimate.near_inliers.size()) -
              frame.synthetic_inliers;
    last_direction_stamp_ = stamp;
  } else if (!frame.lookahead_direction.isZero() && !indistinct_target_) {
    entry.valid = true;
    entry.direction_in_route = AzElFromBearing(frame.lookahead_direction);
    entry.n = frame.lookahead_n;
    last_direction_stamp_ = stamp;
  }
  entry.steer_in_route = frame.pursuit_direction.isZero()
                             ? entry.direction_in_route
                             : AzElFromBearing(frame.pursuit_direction);
  window_.push_back(entry);
  while (static_cast<int>(window_.size()) > options_.k_max) window_.pop_front();
}

// δ_t (Eq. 1), rotation-compensated, over Z∞'s inliers among the local
// landmarks: over all matches the few wrong ones dominate it (Pseudo-Huber
// grows linearly), and upper-node bearings were recorded elsewhere.
bool Repeater::DeltaT(const FrameEstimate& frame, RepeatTelemetry& out) const {
  const ZinfEstimate& estimate = frame.estimate;
  if (!estimate.has_rotation()) return false;
  std::vector<Bearing> reference;
  std::vector<Bearing> now;
  for (const std::vector<int>* set :
       {&estimate.far_inliers, &estimate.near_inliers}) {
    for (int i : *set) {
      if (!frame.local[i]) continue;
      reference.push_back(frame.matches[i].bearing_in_reference);
      now.push_back(route_from_body_ * frame.matches[i].bearing_in_current);
    }
  }
  if (reference.empty()) return false;
  out.delta_t =
      TrimmedDeltaT(reference, now, options_.huber_b, options_.delta_t_trim);
  return true;
}

}  // namespace ltnav::engine
