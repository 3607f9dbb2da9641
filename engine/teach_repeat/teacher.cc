#include "engine/teach_repeat/teacher.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <string>
#include <utility>

#include "engine/common/angles.h"
#include "engine/common/check.h"
#include "engine/common/validate.h"
#include "engine/geometry/rotation.h"
#include "engine/ltmap/lt_map_value.h"
#include "engine/ltmap/similarity.h"

namespace ltnav::engine {
namespace {

constexpr double kUnitNormTol = 1e-6;

// Gauss-Newton steps of the ground-motion refinement (it converges in a few).
constexpr int kGroundMotionIterations = 20;
// A loop closure needs at least this fraction of its descriptor matches
// among Z∞'s inliers: tune-atrium-loop seed 3 closed with 20 of 54 and
// turned the route frame 3° the wrong way (from 0.8° to 2.2° off).
constexpr double kLoopClosureMinInlierFraction = 0.5;

double WrapAngle(double a) { return std::remainder(a, 2.0 * kPi); }

}  // namespace

Status TeacherOptions::Validate() const {
  if (value_budget_bytes < 0 ||
      (value_budget_bytes > 0 && map.budget_bytes > 0)) {
    return InvalidArgument(
        "value_budget_bytes must be >= 0 and not set with map.budget_bytes, "
        "got " +
            std::to_string(value_budget_bytes),
        "/value_budget_bytes");
  }
  return FirstError({
      Nested("match", match.Validate()),
      Nested("zinf", zinf.Validate()),
      Nested("map", map.Validate()),
      ViewframeTriggerOptions::Validate(),
      RequirePositive("huber_b", huber_b),
      RequireAtLeast("max_missed_frames", max_missed_frames, 0),
      RequireInRange("max_stored_parallax_rad", max_stored_parallax_rad,
                     OpenClosed(0.0, kPi).Shown("0", "π")),
      RequireAtLeast("route_link_viewframes", route_link_viewframes, 1),
      RequirePositive("route_link_gate_rad", route_link_gate_rad),
      RequireAtLeast("route_link_min_matches", route_link_min_matches, 1),
      RequirePositive("odometry_yaw_gate_rad", odometry_yaw_gate_rad),
      RequireNonNegative("odometry_yaw_gate_per_m", odometry_yaw_gate_per_m),
      RequireNonNegative("odometry_yaw_gate_per_rad",
                         odometry_yaw_gate_per_rad),
      Nested("route_window", route_window.Validate()),
      RequireAtLeast("gap_fill.top_levels", gap_fill.top_levels, 0),
      RequireInRange("gap_fill.max_hamming_bits", gap_fill.max_hamming_bits, 0,
                     512),
      RequireInRange("gap_fill.max_angle_rad", gap_fill.max_angle_rad,
                     ClosedOpen(0.0, kPi).Shown("0", "π")),
      RequireAtLeast("min_viewframe_landmarks", min_viewframe_landmarks, 1),
      RequireAtLeast("loop_closure_viewframes", loop_closure_viewframes, 1),
      RequireNonNegative("loop_closure_min_driven_m",
                         loop_closure_min_driven_m),
      RequirePositive("loop_closure_radius_m", loop_closure_radius_m),
      RequireAtLeast("loop_closure_min_matches", loop_closure_min_matches, 5),
      RequireInRange("loop_closure_gate_rad", loop_closure_gate_rad,
                     OpenClosed(0.0, kPi).Shown("0", "π")),
      RequireAtLeast("loop_closure_min_far_inliers",
                     loop_closure_min_far_inliers, 0),
  });
}

Result<Teacher> Teacher::Create(const TeacherOptions& options, uint64_t seed) {
  if (Status valid = options.Validate(); !valid) return valid.error();
  Result<LtMap> map = LtMap::Create(options.map);
  if (!map) return map.error();
  return Teacher(options, std::move(*map), seed);
}

Result<Teacher> Teacher::Resume(const TeacherOptions& options, LtMap partial,
                                uint64_t seed) {
  if (Status valid = options.Validate(); !valid) return valid.error();
  if (partial.complete()) {
    return FailedPrecondition(
        "the map is complete; only an interrupted teach can be resumed");
  }
  if (partial.viewframe_count() == 0) {
    return FailedPrecondition(
        "the map has no viewframe; start a new teach instead");
  }
  const LtMapSnapshot snapshot = partial.Snapshot();
  Teacher teacher(options, std::move(partial), seed);
  // Tracker ids stay below kFirstMapId, the ids of landmarks stored again
  // (parallax) above it: both ranges continue where the map left them.
  uint64_t max_track_id = 0;
  for (const LtMapSnapshot::NodeData& node : snapshot.nodes) {
    for (uint64_t id : node.track_ids) {
      if (id < kFirstMapId) {
        max_track_id = std::max(max_track_id, id);
      } else {
        teacher.next_map_id_ = std::max(teacher.next_map_id_, id + 1);
      }
    }
  }
  teacher.tracker_.ReserveIdsThrough(max_track_id);
  // The last branch's landmarks, under their ids, at their stored
  // route-frame bearings: the reference "viewframe" is the route frame.
  std::vector<Descriptor> descriptors;
  std::vector<uint64_t> ids;
  std::vector<int32_t> branch;
  teacher.map_.BranchNodes(teacher.map_.viewframe_count() - 1, &branch);
  for (int32_t n : branch) {
    const LtMapSnapshot::NodeData& node = snapshot.nodes[n];
    for (size_t i = 0; i < node.track_ids.size(); ++i) {
      if (node.track_ids[i] == 0) continue;
      descriptors.push_back(node.landmarks[i].descriptor);
      ids.push_back(node.track_ids[i]);
      teacher.viewframe_bearings_.emplace(node.track_ids[i],
                                          node.landmarks[i].bearing_in_route());
      teacher.viewframe_descriptors_.emplace(node.track_ids[i],
                                             node.landmarks[i].descriptor);
      teacher.viewframe_matched_frame_.emplace(node.track_ids[i], 1);
      teacher.stored_.emplace(
          node.track_ids[i],
          StoredTrack{node.track_ids[i], node.landmarks[i].bearing_in_route(),
                      /*last_viewframe=*/0});
    }
  }
  teacher.tracker_.Hold(descriptors, ids);
  teacher.trigger_.OnViewframe(ids);
  teacher.route_from_viewframe_ = Eigen::Matrix3d::Identity();
  teacher.vision_from_viewframe_ = Eigen::Matrix3d::Identity();
  teacher.frames_ = 1;  // the interrupted teach had frames
  teacher.last_frame_added_ = true;
  teacher.rotation_established_ = false;
  return teacher;
}

Teacher::Teacher(const TeacherOptions& options, LtMap map, uint64_t seed)
    : options_(options),
      map_(std::move(map)),
      tracker_(options.match, options.max_missed_frames),
      zinf_(options.zinf, seed),
      trigger_(options, options.max_missed_frames + 1),
      window_(options.route_window) {}

Eigen::Matrix3d Teacher::LinkRotation(const std::vector<BearingMatch>& matches,
                                      const ZinfEstimate& estimate) const {
  const double noise = options_.zinf.bearing_noise_rad;
  if (!options_.ground_motion) return estimate.reference_from_current;
  Eigen::Matrix3d rotation =
      RotationAboutVertical(YawOfRotation(estimate.reference_from_current));
  if (!estimate.has_homing_direction()) return rotation;
  std::vector<int> points = estimate.far_inliers;
  points.insert(points.end(), estimate.near_inliers.begin(),
                estimate.near_inliers.end());
  Eigen::Vector3d t = estimate.homing_direction_in_reference;
  double variance = 0.0;  // the refinement's; not used here
  RefineGroundMotion(matches, points, noise,
                     options_.zinf.translation_threshold_sigmas,
                     kGroundMotionIterations, rotation, t, variance);
  return rotation;
}

bool Teacher::YawAgreesWithOdometry(
    const Eigen::Matrix3d& route_from_body,
    const Eigen::Matrix3d& route_from_reference,
    const std::optional<TeachOdometry>& reference_odometry) const {
  if (!options_.use_odometry_yaw || !odometry_ || !reference_odometry ||
      !rotation_established_) {
    return true;
  }
  const double wheels =
      WrapAngle(odometry_->yaw_rad - reference_odometry->yaw_rad);
  const double driven = DrivenBetween(*reference_odometry, *odometry_);
  const double vision = WrapAngle(YawOfRotation(route_from_body) -
                                  YawOfRotation(route_from_reference));
  const double gate = options_.odometry_yaw_gate_rad +
                      options_.odometry_yaw_gate_per_m * driven +
                      options_.odometry_yaw_gate_per_rad * std::abs(wheels);
  return std::abs(WrapAngle(vision - wheels)) <= gate;
}

Result<TeachStep> Teacher::Observe(
    const Observation& observation,
    const std::optional<Eigen::Vector3d>& position_in_route,
    const std::optional<TeachOdometry>& odometry) {
  if (finished_) return FailedPrecondition("teaching already finished");
  if (odometry &&
      (!std::isfinite(odometry->x_m) || !std::isfinite(odometry->y_m) ||
       !std::isfinite(odometry->yaw_rad))) {
    return InvalidArgument("odometry must be finite", "/odometry");
  }
  for (size_t i = 0; i < observation.landmarks.size(); ++i) {
    const Bearing& b = observation.landmarks[i].bearing_in_body;
    if (!b.allFinite() || std::abs(b.norm() - 1.0) > kUnitNormTol) {
      return InvalidArgument("bearing is not a finite unit vector",
                             "/landmarks/" + std::to_string(i));
    }
  }
  std::swap(previous_, current_);
  vision_from_previous_ = vision_from_body_;
  const FeatureTracker::Frame tracks = tracker_.Track(observation.landmarks);
  current_.landmarks = observation.landmarks;
  current_.track_ids = tracks.track_ids;
  current_.matched_previous = tracks.continued;
  ++frames_;
  ApplyTrackAliases();
  last_position_ = position_in_route;
  previous_odometry_ = odometry_;
  odometry_ = odometry;

  TeachStep step;
  // Rotation against the last viewframe: the landmarks tracked since.
  std::vector<BearingMatch> matches;
  std::vector<int> current_index;
  const std::vector<uint64_t> in_viewframe = ViewframeLandmarks();
  for (size_t i = 0; i < current_.landmarks.size(); ++i) {
    if (in_viewframe[i] == 0) continue;
    matches.push_back({viewframe_bearings_.at(in_viewframe[i]),
                       current_.landmarks[i].bearing_in_body});
    current_index.push_back(static_cast<int>(i));
    step.reidentified_from_viewframe += current_reidentified_[i];
  }
  step.tracked_from_viewframe = static_cast<int>(matches.size());
  // Z∞ against the last viewframe: δ_t, the used set and the chaining
  // fallback.
  bool have_rotation = false;
  bool flow_significant = false;
  // Z∞'s inliers (far and near): δ_t over all tracked landmarks is
  // dominated by the few wrong matches (Pseudo-Huber grows linearly).
  std::vector<int> inliers;
  Eigen::Matrix3d viewframe_from_body = Eigen::Matrix3d::Identity();
  // The rotation the route frame chains (Z∞'s, or refined as ground motion).
  Eigen::Matrix3d route_link_rotation = Eigen::Matrix3d::Identity();
  if (!matches.empty()) {
    Result<ZinfEstimate> estimate = zinf_.Estimate(matches);
    LTNAV_CHECK(estimate.has_value()) << estimate.error().message;
    step.zinf_status = estimate->status;
    if (estimate->has_rotation()) {
      flow_significant = estimate->has_strong_homing_direction();
      viewframe_from_body = estimate->reference_from_current;
      have_rotation = true;
      step.rotation_from_viewframe = true;
      const Eigen::Matrix3d body_from_reference =
          estimate->reference_from_current.transpose();
      step.used.reserve(estimate->far_inliers.size() +
                        estimate->near_inliers.size());
      for (const std::vector<int>* set :
           {&estimate->far_inliers, &estimate->near_inliers}) {
        for (int i : *set) {
          step.used.push_back(
              {matches[i].bearing_in_current,
               (body_from_reference * matches[i].bearing_in_reference)
                   .normalized(),
               set == &estimate->far_inliers});
        }
      }
      inliers = estimate->far_inliers;
      inliers.insert(inliers.end(), estimate->near_inliers.begin(),
                     estimate->near_inliers.end());
      route_link_rotation = LinkRotation(matches, *estimate);
    }
  }
  // 1. The route frame through every kept viewframe that still shares
  // enough tracked landmarks, the last one included: each gives the yaw as
  // its own orientation times its link to this frame; their mean, weighted
  // by inliers, is the route frame (an older viewframe's link skips the
  // links in between, so their errors do not add up).
  bool have_route = false;
  if (options_.route_link_viewframes > 1 && options_.ground_motion &&
      rotation_established_) {
    struct Through {
      double yaw;
      double weight;
    };
    std::vector<Through> through;
    if (have_rotation) {
      through.push_back(
          {YawOfRotation(vision_from_viewframe_ * route_link_rotation),
           static_cast<double>(inliers.size())});
    }
    for (const LinkViewframe& link : links_) {
      if (link.index == viewframes_added_) break;  // the last one: above
      std::vector<BearingMatch> linked;
      for (size_t i = 0; i < current_.landmarks.size(); ++i) {
        const auto it = link.bearings.find(current_.track_ids[i]);
        if (it == link.bearings.end()) continue;
        linked.push_back({it->second, current_.landmarks[i].bearing_in_body});
      }
      if (static_cast<int>(linked.size()) < options_.route_link_min_matches)
        continue;
      Result<ZinfEstimate> estimate = zinf_.Estimate(linked);
      LTNAV_CHECK(estimate.has_value()) << estimate.error().message;
      if (!estimate->has_rotation()) continue;
      const Eigen::Matrix3d linked_route =
          link.route_from_viewframe * LinkRotation(linked, *estimate);
      if (!YawAgreesWithOdometry(linked_route, link.route_from_viewframe,
                                 link.odometry)) {
        continue;
      }
      through.push_back({YawOfRotation(linked_route),
                         static_cast<double>(estimate->far_inliers.size() +
                                             estimate->near_inliers.size())});
    }
    if (through.size() > 1) {
      // Around the best-supported one; a yaw further from it than
      // route_link_gate_rad is a wrong link and left out.
      const Through& base =
          *std::max_element(through.begin(), through.end(),
                            [](const Through& x, const Through& y) {
                              return x.weight < y.weight;
                            });
      double sum = 0.0;
      double sum_w = 0.0;
      int used = 0;
      for (const Through& t : through) {
        const double offset = WrapAngle(t.yaw - base.yaw);
        if (std::abs(offset) > options_.route_link_gate_rad) continue;
        sum += t.weight * offset;
        sum_w += t.weight;
        ++used;
      }
      const Eigen::Matrix3d averaged =
          RotationAboutVertical(base.yaw + sum / sum_w);
      if (used > 1 && YawAgreesWithOdometry(averaged, vision_from_previous_,
                                            previous_odometry_)) {
        vision_from_body_ = averaged;
        have_route = true;
        step.link_viewframes = used;
      }
    }
  }
  // 2. Chaining from the last viewframe.
  if (!have_route && have_rotation) {
    const Eigen::Matrix3d chained =
        vision_from_viewframe_ * route_link_rotation;
    if (YawAgreesWithOdometry(chained, vision_from_viewframe_,
                              viewframe_odometry_)) {
      vision_from_body_ = chained;
      have_route = true;
    }
  }
  if (have_route) rotation_established_ = true;
  // 3. Frame to frame (after a viewframe with few survivors, or when the
  // far set against the viewframe is lost), then the wheels.
  if (!have_route && rotation_established_ && !tracks.matches.empty()) {
    std::vector<BearingMatch> f2f;
    f2f.reserve(tracks.matches.size());
    for (const DescriptorMatch& m : tracks.matches) {
      f2f.push_back({previous_.landmarks[m.reference_index].bearing_in_body,
                     current_.landmarks[m.current_index].bearing_in_body});
    }
    Result<ZinfEstimate> estimate = zinf_.Estimate(f2f);
    LTNAV_CHECK(estimate.has_value()) << estimate.error().message;
    if (estimate->has_rotation()) {
      const Eigen::Matrix3d integrated =
          vision_from_previous_ * LinkRotation(f2f, *estimate);
      if (YawAgreesWithOdometry(integrated, vision_from_previous_,
                                previous_odometry_)) {
        vision_from_body_ = integrated;
        have_route = true;
      }
    }
  }
  if (!have_route && rotation_established_ && options_.use_odometry_yaw &&
      odometry_ && previous_odometry_) {
    vision_from_body_ = vision_from_previous_ *
                        RotationAboutVertical(WrapAngle(
                            odometry_->yaw_rad - previous_odometry_->yaw_rad));
  }

  // The route frame: the vision estimate's change since the last viewframe.
  route_from_body_ = route_from_viewframe_ *
                     (vision_from_viewframe_.transpose() * vision_from_body_);

  // Where the route frame puts the base: the wheels' travel since the
  // previous frame (in the previous body frame) turned by the route yaw.
  if (odometry_ && previous_odometry_) {
    const double dx = odometry_->x_m - previous_odometry_->x_m;
    const double dy = odometry_->y_m - previous_odometry_->y_m;
    const double turn =
        YawOfRotation(route_from_body_) -
        WrapAngle(odometry_->yaw_rad - previous_odometry_->yaw_rad) -
        previous_odometry_->yaw_rad;
    route_position_m_ +=
        Eigen::Vector2d(std::cos(turn) * dx - std::sin(turn) * dy,
                        std::sin(turn) * dx + std::cos(turn) * dy);
    driven_m_ += DrivenBetween(*previous_odometry_, *odometry_);
  }

  // δ_t (Eq. 1) over the landmarks tracked from the last viewframe, both
  // sides rotation-compensated into the route frame; the trigger decides.
  ViewframeTrigger::Frame trigger_frame;
  if (map_.viewframe_count() > 0) {
    if (!inliers.empty()) {
      std::vector<Bearing> reference;
      std::vector<Bearing> current;
      reference.reserve(inliers.size());
      current.reserve(inliers.size());
      for (int i : inliers) {
        reference.push_back(matches[i].bearing_in_reference);
        current.push_back(viewframe_from_body * matches[i].bearing_in_current);
      }
      Result<double> delta = DeltaT(reference, current, options_.huber_b);
      LTNAV_CHECK(delta.has_value()) << delta.error().message;
      step.delta_t = *delta;
      trigger_frame.delta_t = *delta;
      trigger_frame.flow_significant = flow_significant;
    }
    for (int i : current_index)
      trigger_frame.tracked_ids.push_back(in_viewframe[i]);
    trigger_frame.reidentified = step.reidentified_from_viewframe;
    if (odometry_ && viewframe_odometry_) {
      trigger_frame.driven_m = DrivenBetween(*viewframe_odometry_, *odometry_);
    }
  }
  step.trigger = trigger_.Update(trigger_frame);
  const bool trigger = step.trigger != ViewframeTriggerReason::kNone;

  last_frame_added_ = false;
  if (trigger && rotation_established_) {
    int survivors = 0;
    for (char m : current_.matched_previous) survivors += m;
    if (survivors >= options_.min_viewframe_landmarks) {
      if (Status s = AddViewframe(position_in_route); !s) return s.error();
      step.viewframe_added = true;
      step.window_refined = window_refined_;
      step.window_yaw_correction_rad = window_correction_rad_;
      step.window_landmarks = window_landmarks_;
      step.loop_closed = loop_closed_;
      step.loop_yaw_correction_rad = loop_correction_rad_;
      step.loop_matches = loop_matches_;
      step.loop_inliers = loop_inliers_;
    }
  }
  step.viewframe_count = map_.viewframe_count();
  step.route_from_body = route_from_body_;
  return step;
}

void Teacher::RefineViewframeYaw() {
  window_refined_ = false;
  window_correction_rad_ = 0.0;
  window_landmarks_ = 0;
  if (!options_.route_window_refinement || !options_.ground_motion ||
      !rotation_established_) {
    return;
  }
  std::vector<WindowObservation> seen;
  for (size_t i = 0; i < current_.landmarks.size(); ++i) {
    if (!current_.matched_previous[i] && !options_.window_all_landmarks)
      continue;
    seen.push_back(
        {current_.track_ids[i], current_.landmarks[i].bearing_in_body,
         options_.route_window.reidentify
             ? std::optional<Descriptor>(current_.landmarks[i].descriptor)
             : std::nullopt});
  }
  std::optional<double> driven_m;
  std::optional<double> turned_rad;
  if (odometry_ && viewframe_odometry_ && viewframes_added_ > 0) {
    driven_m = DrivenBetween(*viewframe_odometry_, *odometry_);
    // The wheels' turn: a yaw prior where route_window asks for one.
    if (options_.route_window.odometry_yaw_prior) {
      turned_rad = WrapAngle(odometry_->yaw_rad - viewframe_odometry_->yaw_rad);
    }
  }
  const double guess = YawOfRotation(route_from_body_);
  const RouteWindow::Refinement r =
      window_.Add(guess, std::move(seen), driven_m, turned_rad);
  window_landmarks_ = r.landmarks;
  if (!r.refined) return;
  window_refined_ = true;
  window_correction_rad_ = AngleDiff(r.yaw_rad, guess);
  TurnRouteFrame(window_correction_rad_);
}

void Teacher::TurnRouteFrame(double yaw_rad) {
  const Eigen::Matrix3d turn = RotationAboutVertical(yaw_rad);
  route_from_body_ = turn * route_from_body_;
  vision_from_body_ = turn * vision_from_body_;
}

void Teacher::CloseLoop() {
  loop_closed_ = false;
  loop_correction_rad_ = 0.0;
  loop_matches_ = 0;
  loop_inliers_ = 0;
  if (!options_.loop_closure || !rotation_established_ || !odometry_ ||
      loop_references_.empty() ||
      !(driven_m_ >= options_.loop_closure_min_driven_m)) {
    return;
  }
  std::vector<int> candidates;
  std::vector<Descriptor> descriptors;
  for (size_t i = 0; i < current_.landmarks.size(); ++i) {
    if (!current_.matched_previous[i]) continue;
    candidates.push_back(static_cast<int>(i));
    descriptors.push_back(current_.landmarks[i].descriptor);
  }
  // The reference with the most inliers gives the yaw.
  int best_inliers = 0;
  int best_matches = 0;
  double best_yaw = 0.0;
  for (const LoopReference& ref : loop_references_) {
    if (!((route_position_m_ - ref.position_m).norm() <=
          options_.loop_closure_radius_m)) {
      continue;
    }
    std::vector<BearingMatch> matches;
    for (const DescriptorMatch& m :
         MatchDescriptors(ref.descriptors, descriptors, options_.match)) {
      matches.push_back(
          {ref.bearings[m.reference_index],
           current_.landmarks[candidates[m.current_index]].bearing_in_body});
    }
    best_matches = std::max(best_matches, static_cast<int>(matches.size()));
    if (static_cast<int>(matches.size()) < options_.loop_closure_min_matches)
      continue;
    Result<ZinfEstimate> estimate = zinf_.Estimate(matches);
    LTNAV_CHECK(estimate.has_value()) << estimate.error().message;
    if (!estimate->has_rotation()) continue;
    const int inliers = static_cast<int>(estimate->far_inliers.size() +
                                         estimate->near_inliers.size());
    if (static_cast<int>(estimate->far_inliers.size()) <
        options_.loop_closure_min_far_inliers) {
      continue;
    }
    if (inliers < options_.loop_closure_min_matches ||
        inliers < kLoopClosureMinInlierFraction *
                      static_cast<double>(matches.size()) ||
        inliers <= best_inliers) {
      continue;
    }
    best_inliers = inliers;
    best_yaw = YawOfRotation(ref.route_from_viewframe *
                             LinkRotation(matches, *estimate));
  }
  loop_matches_ = best_matches;
  loop_inliers_ = best_inliers;
  if (best_inliers == 0) return;
  const double correction =
      AngleDiff(best_yaw, YawOfRotation(route_from_body_));
  if (!(std::abs(correction) <= options_.loop_closure_gate_rad)) return;
  loop_closed_ = true;
  loop_correction_rad_ = correction;
  TurnRouteFrame(correction);
  window_.Turn(correction);
}

void Teacher::ApplyTrackAliases() {
  current_reidentified_.assign(current_.track_ids.size(), 0);
  if (track_alias_.empty()) return;
  std::unordered_map<uint64_t, int> seen;
  for (size_t i = 0; i < current_.track_ids.size(); ++i) {
    seen.emplace(current_.track_ids[i], static_cast<int>(i));
  }
  for (size_t i = 0; i < current_.track_ids.size(); ++i) {
    const auto a = track_alias_.find(current_.track_ids[i]);
    if (a == track_alias_.end()) continue;
    a->second.last_frame = frames_;
    // The landmark's own track came back after all: it keeps the id.
    if (seen.count(a->second.id)) continue;
    seen.emplace(a->second.id, static_cast<int>(i));
    current_.track_ids[i] = a->second.id;
    current_reidentified_[i] = 1;
  }
  // The tracker holds an unseen track max_missed_frames frames.
  for (auto it = track_alias_.begin(); it != track_alias_.end();) {
    if (frames_ - it->second.last_frame > options_.max_missed_frames + 1) {
      it = track_alias_.erase(it);
    } else {
      ++it;
    }
  }
}

std::vector<uint64_t> Teacher::ViewframeLandmarks() {
  const size_t n = current_.landmarks.size();
  std::vector<uint64_t> of(n, 0);
  std::vector<int> unknown;  // this frame's landmarks none of the viewframe's
  for (size_t i = 0; i < n; ++i) {
    const uint64_t track = current_.track_ids[i];
    uint64_t id = 0;
    if (viewframe_bearings_.count(track)) {
      id = track;
    } else if (const auto a = viewframe_alias_.find(track);
               a != viewframe_alias_.end()) {
      id = a->second;
      current_reidentified_[i] = 1;
    }
    if (id == 0) {
      unknown.push_back(static_cast<int>(i));
      continue;
    }
    // One landmark of this frame per viewframe landmark: the first.
    int& matched = viewframe_matched_frame_[id];
    if (matched == frames_) continue;
    matched = frames_;
    of[i] = id;
  }
  std::vector<uint64_t> ended;
  for (const auto& [id, matched] : viewframe_matched_frame_) {
    if (frames_ - matched > options_.max_missed_frames) ended.push_back(id);
  }
  if (!options_.reidentify_viewframe_landmarks || ended.empty() ||
      unknown.empty()) {
    return of;
  }
  std::sort(ended.begin(), ended.end());  // the same run every time
  std::vector<Descriptor> ended_descriptors;
  ended_descriptors.reserve(ended.size());
  for (uint64_t id : ended)
    ended_descriptors.push_back(viewframe_descriptors_.at(id));
  std::vector<Descriptor> candidates;
  candidates.reserve(unknown.size());
  for (int i : unknown) candidates.push_back(current_.landmarks[i].descriptor);
  for (const DescriptorMatch& m :
       MatchDescriptors(ended_descriptors, candidates, options_.match)) {
    const uint64_t id = ended[m.reference_index];
    const int i = unknown[m.current_index];
    of[i] = id;
    current_reidentified_[i] = 1;
    viewframe_matched_frame_[id] = frames_;
    if (options_.reidentified_keep_id) {
      track_alias_[current_.track_ids[i]] = Alias{id, frames_};
      current_.track_ids[i] = id;
    } else {
      viewframe_alias_[current_.track_ids[i]] = id;
    }
  }
  return of;
}

Status Teacher::AddViewframe(
    const std::optional<Eigen::Vector3d>& position_in_route) {
  CloseLoop();
  RefineViewframeYaw();
  // Volatile landmarks (§V-A): only those matched in an earlier image (the
  // previous one, or before a missed detection).
  std::vector<TrackedLandmark> tracked;
  std::unordered_map<uint64_t, Bearing> bearings;
  std::unordered_map<uint64_t, Descriptor> descriptors;
  std::unordered_map<uint64_t, StoredTrack> stored;
  const int index = viewframes_added_ + 1;
  for (size_t i = 0; i < current_.landmarks.size(); ++i) {
    if (!current_.matched_previous[i]) continue;
    const LandmarkObservation& l = current_.landmarks[i];
    const uint64_t track_id = current_.track_ids[i];
    const Bearing in_route =
        (route_from_body_ * l.bearing_in_body).normalized();
    StoredTrack s{track_id, in_route, index};
    if (const auto it = stored_.find(track_id); it != stored_.end()) {
      s = it->second;
      s.last_viewframe = index;
      if (AngleBetween(s.stored_in_route, in_route) >
          options_.max_stored_parallax_rad) {
        s.map_id = next_map_id_++;  // stored again, as of now
        s.stored_in_route = in_route;
      }
    }
    stored.emplace(track_id, s);
    tracked.push_back({s.map_id, l.descriptor, in_route});
    bearings.emplace(track_id, l.bearing_in_body);
    descriptors.emplace(track_id, l.descriptor);
  }
  // Tracks missed at this viewframe keep their entry for one more: a held
  // track that comes back is still the landmark stored before.
  for (const auto& [id, s] : stored_) {
    if (s.last_viewframe + 1 >= index && !stored.count(id))
      stored.emplace(id, s);
  }
  if (Status s = map_.AddViewframe(tracked, position_in_route); !s) return s;
  stored_ = std::move(stored);
  viewframes_added_ = index;
  if (options_.route_link_viewframes > 1 && options_.ground_motion) {
    links_.push_back({index, vision_from_body_, bearings, odometry_});
    while (static_cast<int>(links_.size()) > options_.route_link_viewframes)
      links_.pop_front();
  }
  std::vector<uint64_t> ids;
  ids.reserve(bearings.size());
  for (const auto& [id, bearing] : bearings) ids.push_back(id);
  trigger_.OnViewframe(ids);
  viewframe_bearings_ = std::move(bearings);
  viewframe_descriptors_ = std::move(descriptors);
  viewframe_matched_frame_.clear();
  for (const uint64_t id : ids) viewframe_matched_frame_.emplace(id, frames_);
  viewframe_alias_.clear();
  route_from_viewframe_ = route_from_body_;
  vision_from_viewframe_ = vision_from_body_;
  viewframe_odometry_ = odometry_;
  if (options_.loop_closure && static_cast<int>(loop_references_.size()) <
                                   options_.loop_closure_viewframes) {
    LoopReference ref{route_from_body_, route_position_m_, {}, {}};
    for (size_t i = 0; i < current_.landmarks.size(); ++i) {
      if (!current_.matched_previous[i]) continue;
      ref.bearings.push_back(current_.landmarks[i].bearing_in_body);
      ref.descriptors.push_back(current_.landmarks[i].descriptor);
    }
    loop_references_.push_back(std::move(ref));
  }
  last_frame_added_ = true;
  if (options_.value_budget_bytes > 0) {
    OnlineValueOptions online;
    online.far_depth = options_.gap_fill.top_levels;
    return PruneByValueWhileTeaching(map_, options_.value_budget_bytes, online);
  }
  return OkStatus();
}

Result<LtMap> Teacher::Finish() {
  if (finished_) return FailedPrecondition("teaching already finished");
  if (frames_ < 2) {
    return FailedPrecondition("teaching needs at least 2 frames, got " +
                              std::to_string(frames_));
  }
  if (!last_frame_added_ && rotation_established_) {
    if (Status s = AddViewframe(last_position_); !s) return s.error();
  }
  if (map_.viewframe_count() < 2) {
    return FailedPrecondition("a route needs at least 2 viewframes, got " +
                              std::to_string(map_.viewframe_count()));
  }
  if (options_.fill_gaps_at_finish) {
    Result<int> merged = map_.FillGaps(options_.gap_fill);
    if (!merged) return merged.error();
  }
  map_.FinishTeach();
  finished_ = true;
  return std::move(map_);
}

}  // namespace ltnav::engine
