#pragma once

// Teaching (paper §V-A, DESIGN §3.4): the robot is driven once along a route
// and the route is learnt as an LT-map. Per frame: landmarks are tracked
// frame to frame (Hamming matching, ratio test, mutual check); the rotation
// of the body against the route frame is integrated by Z∞ against the last
// viewframe (frame-to-frame Z∞ when that fails), so every stored bearing is
// rotation-compensated into the route frame; δ_t (Eq. 1) between the last
// viewframe and now triggers the next viewframe; a triggered viewframe keeps
// only the landmarks also matched in the previous image (volatile ones are
// rejected); the map prunes itself online when LtMap::Options::budget_bytes
// is set.
//
// Frames: the route frame is the body frame at the first observation.

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <unordered_map>
#include <vector>

#include "engine/common/observation.h"
#include "engine/common/result.h"
#include "engine/ltmap/lt_map.h"
#include "engine/vision/matcher.h"
#include "engine/zinf/zinf_estimator.h"

namespace ltnav::engine {

struct TeacherOptions {
  MatchOptions match;
  // A track missed by the detector is held this many frames and re-matched
  // by descriptor (FeatureTracker): one missed detection must not end a
  // landmark's life in the LT-map.
  int max_missed_frames = 0;
  ZinfEstimator::Options zinf;
  LtMap::Options map;
  // δ_t of Eq. 1 against the last viewframe above this adds a viewframe.
  double delta_t_threshold = 2e-5;  // as SyntheticRouteOptions
  double huber_b = 0.01;            // b of the Pseudo-Huber cost in Eq. 1
  // Fewer landmarks still tracked from the last viewframe than this adds a
  // viewframe too: δ_t over too few is meaningless and the next frames
  // could not be related to the last viewframe at all.
  int min_tracked_from_viewframe = 30;
  // A viewframe needs at least this many landmarks that survived the
  // volatile check; a trigger with fewer waits for a better frame.
  int min_viewframe_landmarks = 20;

  // Names the field, the value and the rule.
  Status Validate() const;
};

// What one teach frame did.
struct TeachStep {
  bool viewframe_added = false;
  int viewframe_count = 0;
  // δ_t against the last viewframe, Eq. 1, over Z∞'s inliers (0 when Z∞
  // found no rotation against it: then only the tracked count triggers).
  double delta_t = 0.0;
  int tracked_from_viewframe = 0;  // landmarks matched to the last viewframe
  ZinfStatus zinf_status = ZinfStatus::kTooFewMatches;
  bool rotation_from_viewframe = false;  // else integrated frame to frame
  Eigen::Matrix3d route_from_body = Eigen::Matrix3d::Identity();
};

// Robot-loop only; owns its map until Finish() hands it out.
class Teacher {
 public:
  // Fails with kInvalidArgument on invalid options.
  static Result<Teacher> Create(const TeacherOptions& options, uint64_t seed);

  // Continues a teach that was interrupted (issue 8): `partial` is the map
  // as it was (its viewframes are kept; not complete, at least one
  // viewframe), and the robot is near its last viewframe. The last
  // viewframe's landmarks are held as tracks under their stored ids, so the
  // first frames match them by descriptor, Z∞ against their stored
  // route-frame bearings re-establishes the rotation against the route
  // frame, and still-tracked landmarks keep their nodes. No viewframe is
  // added before that rotation is found. A map whose teach state was
  // dropped (no track ids) resumes too: its next viewframe starts a new
  // branch at the root. kInvalidArgument on invalid options,
  // kFailedPrecondition on a complete or empty map.
  static Result<Teacher> Resume(const TeacherOptions& options, LtMap partial,
                                uint64_t seed);

  // One frame. `position_in_route` is where the frame was taken when the
  // caller knows it (the simulator's truth, for evaluation only: teaching
  // never reads it); stored with the viewframe. Fails with
  // kFailedPrecondition after Finish, kInvalidArgument on a non-unit bearing
  // and with the map's error when adding a viewframe fails.
  Result<TeachStep> Observe(
      const Observation& observation,
      const std::optional<Eigen::Vector3d>& position_in_route = std::nullopt);

  // Adds the goal viewframe at the last frame (unless that frame just was
  // one), ends teaching and returns the map. kFailedPrecondition before the
  // second frame or when called twice.
  Result<LtMap> Finish();

  const LtMap& map() const { return map_; }
  const Eigen::Matrix3d& route_from_body() const { return route_from_body_; }

 private:
  Teacher(const TeacherOptions& options, LtMap map, uint64_t seed);
  Status AddViewframe(const std::optional<Eigen::Vector3d>& position_in_route);

  struct FrameTracks {
    std::vector<LandmarkObservation> landmarks;
    std::vector<uint64_t> track_ids;
    std::vector<char> matched_previous;  // seen in the previous image
  };

  TeacherOptions options_;
  LtMap map_;
  FeatureTracker tracker_;
  ZinfEstimator zinf_;
  bool finished_ = false;
  int frames_ = 0;
  bool last_frame_added_ = false;
  // False after Resume until Z∞ against the last viewframe succeeds.
  bool rotation_established_ = true;
  std::optional<Eigen::Vector3d> last_position_;
  Eigen::Matrix3d route_from_body_ = Eigen::Matrix3d::Identity();
  FrameTracks current_;
  FrameTracks previous_;
  Eigen::Matrix3d route_from_previous_ = Eigen::Matrix3d::Identity();
  // The last viewframe: body bearings by track id, and its orientation.
  std::unordered_map<uint64_t, Bearing> viewframe_bearings_;
  Eigen::Matrix3d route_from_viewframe_ = Eigen::Matrix3d::Identity();
};

}  // namespace ltnav::engine
