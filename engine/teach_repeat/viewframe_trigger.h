#pragma once

// When teaching adds a viewframe (paper §V-A, engine/README.md). The
// Teacher measures, per frame, δ_t (Eq. 1) against the last viewframe,
// whether Z∞ related this frame to it at all, and which of its landmarks it
// sees (by track, or re-identified by descriptor once a landmark's track
// has ended); this class decides. The spacing follows what homing needs
// rather than one world's thresholds: a repeating robot must be able to
// relate each viewframe to the one before (Z∞ against it succeeds, enough
// of its landmarks are matched), and δ_t places viewframes in proportion
// to how far the scene's landmarks are.
//
// The rules, in the order they are checked (the first that holds is the
// reason reported):
//  1. The first viewframe: at the second frame (the volatile check needs a
//     previous image) and any later one until one is added.
//  2. Odometry, when the base reports it and the bound is set:
//     max_viewframe_spacing_m driven since the last viewframe.
//  3. Fewer than min_tracked_from_viewframe of the last viewframe's
//     landmarks matched in this frame by unbroken tracks (re-identified
//     ones too with min_tracked_counts_reidentified): too few to relate the
//     next frames to it.
//  4. Z∞ against the last viewframe found no rotation in
//     max_unrelated_frames frames in a row: from here the viewframe is out
//     of reach (a rack hides it, the corridor turned), so a repeating robot
//     could not home on it from here either. A viewframe here keeps the
//     chain of viewframes unbroken.
//  5. δ_t above delta_t_threshold: the paper's rule. δ_t grows with
//     (distance / range of the near landmarks)⁴, so it spaces viewframes in
//     proportion to how far the scene is: about every 0.25 m in a 6 m lab
//     or a 2.4 m corridor, every 0.4–1.9 m in a park.
//  5b. Instead of 5, with delta_t_relative_ratio set: δ_t above that many
//     times its value where the flow against the viewframe first became
//     significant.
//  6. The scene's landmarks run out: fewer than min_tracked_fraction of the
//     last viewframe's landmarks are still alive. A landmark is alive while
//     it was seen in one of the last `track_window_frames` frames (the
//     viewframe's own frame included), so a detector that misses half the
//     landmarks in any one frame (a sparse warehouse: about 25 of 55 per
//     frame) does not count as losing them. Relative to what the viewframe
//     had, so it spaces a sparse scene as it spaces a rich one.
// With odometry and min_viewframe_spacing_m set, rules 5 and 6 wait until
// the robot has driven that far (1–4 do not).
//
// Every rule depends on where the robot is relative to the viewframe, not
// on how many frames were taken since: a robot that stands or creeps (a
// teleop teach whose commands come late on a loaded machine, a pause)
// takes many frames in one place. The tracker ends a track after a few
// missed detections, so, counted by track alone, the viewframe's
// landmarks ran out while the robot stood (a viewframe every ~10 frames
// there, by rule 6; 26 in a 1.7 m indoor-lab teach that stood 100 frames
// at each end, against 7 driven steadily). The Teacher therefore
// re-identifies a viewframe landmark whose track ended by its descriptor,
// and reports it under the viewframe's id (the Teacher knows the new track
// by that id from then on, also in the map).
//
// Rules 3, 4 and 6 replaced one absolute count, 30 landmarks matched in
// this frame, which fired in almost every frame of a sparse scene that
// offers about 25 per frame (7.8 viewframes per metre, one per frame, on
// the warehouse tuning world). The defaults and the measurements behind
// them are in engine/README.md (Viewframe spacing).
//
// Thread-compatible; the Teacher owns one (robot-loop only).

#include <cstdint>
#include <optional>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "engine/common/result.h"

namespace ltnav::engine {

struct ViewframeTriggerOptions {
  // δ_t of Eq. 1 against the last viewframe above this adds a viewframe.
  double delta_t_threshold = 2e-5;  // as SyntheticRouteOptions
  // Scene-normalised δ_t (rule 5b; 0: off, the absolute threshold above
  // spaces the viewframes). > 0: the absolute threshold is not used; a
  // viewframe is added when δ_t against the last viewframe exceeds this
  // many times its value where the flow against it first became
  // significant (Z∞ found a strong homing direction in two frames in a
  // row): the distance at which a repeating robot can tell the viewframe
  // from here at all, measured in the scene itself. δ_t grows with
  // (distance)⁴, so the spacing is ratio^¼ times that distance.
  double delta_t_relative_ratio = 0.0;
  // Fewer of the last viewframe's landmarks alive (seen in one of the last
  // track_window_frames frames) than this fraction of them adds a
  // viewframe. 0 switches the rule off.
  double min_tracked_fraction = 0.5;
  // Fewer landmarks matched to the last viewframe in this frame than this
  // adds a viewframe: the next frames could not be related to it at all.
  int min_tracked_from_viewframe = 20;
  // Whether that count includes the viewframe's landmarks re-identified by
  // descriptor after their tracks ended (the alive fraction of rule 6 and
  // Z∞ always do). Off: only unbroken tracks count here. In a sparse scene
  // whose racks hide landmarks and show them again, the re-identified ones
  // kept the count up while Z∞'s relation to the viewframe thinned
  // (tune-warehouse seed 1: a second viewframe 0.47 m in, by rule 4, with
  // 31 matched of which 11 re-identified, where unbroken tracks had fallen
  // to 19 at 0.14 m; its repeat was lost at the start).
  bool min_tracked_counts_reidentified = false;
  // Z∞ against the last viewframe found no rotation in this many frames in
  // a row: the viewframe is out of reach from here, so a robot repeating
  // the route could not home on it from here either. 0 switches it off.
  int max_unrelated_frames = 1;
  // With odometry: viewframes are at least min_viewframe_spacing_m apart
  // (rules 3 and 4), and at most max_viewframe_spacing_m (an open place
  // with only far landmarks still gets viewframes to home on). 0 switches
  // each bound off. Without odometry neither applies.
  double min_viewframe_spacing_m = 0.0;
  double max_viewframe_spacing_m = 0.0;

  // Names the field, the value and the rule.
  Status Validate() const;
};

enum class ViewframeTriggerReason {
  kNone,
  kFirst,            // no viewframe yet
  kMaxSpacing,       // odometry: max_viewframe_spacing_m driven
  kDeltaT,           // δ_t above delta_t_threshold
  kDeltaTRelative,   // δ_t above delta_t_relative_ratio times its reference
  kTrackedFraction,  // fewer than min_tracked_fraction alive
  kTooFewTracked,    // fewer than min_tracked_from_viewframe matched now
  kUnrelated,        // Z∞ against the viewframe failed max_unrelated_frames
};

std::string_view ViewframeTriggerReasonName(ViewframeTriggerReason reason);

class ViewframeTrigger {
 public:
  // `options` must have passed Validate(). `track_window_frames` >= 1: how
  // many frames a landmark stays alive without being seen (the tracker's
  // missed frames plus one).
  ViewframeTrigger(const ViewframeTriggerOptions& options,
                   int track_window_frames);

  // What the Teacher measured in one frame, against the last viewframe.
  struct Frame {
    // δ_t (Eq. 1); nullopt when Z∞ found no rotation against the viewframe.
    std::optional<double> delta_t;
    // Ids (the Teacher's track ids) of the viewframe's landmarks matched in
    // this frame.
    std::vector<uint64_t> tracked_ids;
    // Distance driven since the viewframe, by odometry; nullopt without.
    std::optional<double> driven_m;
    // Z∞ against the viewframe found a strong homing direction (flow
    // beyond noise): for delta_t_relative_ratio.
    bool flow_significant = false;
    // Of tracked_ids, those re-identified by descriptor (their tracks had
    // ended).
    int reidentified = 0;
  };

  // One frame (call once per frame, in order): whether a viewframe should
  // be added now, and why. The caller may not add one (too few landmarks
  // for it); the trigger then holds and asks again next frame.
  ViewframeTriggerReason Update(const Frame& frame);

  // A viewframe was added (or resumed) with the landmarks `ids`, at the
  // frame of the last Update (or before the next one, after Resume).
  void OnViewframe(const std::vector<uint64_t>& ids);

  // Of the last Update: the viewframe's landmarks alive and their count.
  int alive() const { return alive_; }
  int viewframe_landmarks() const {
    return static_cast<int>(last_seen_.size());
  }

 private:
  ViewframeTriggerOptions options_;
  int window_ = 1;
  int64_t frame_ = 0;  // the frame of the last Update
  bool have_viewframe_ = false;
  int frames_without_viewframe_ = 0;
  int alive_ = 0;
  int unrelated_ = 0;  // frames in a row without δ_t
  // delta_t_relative_ratio: frames in a row with significant flow, and δ_t
  // where that first reached two (the reference).
  int significant_ = 0;
  std::optional<double> delta_t_reference_;
  // The last viewframe's landmarks: the frame each was last seen in.
  std::unordered_map<uint64_t, int64_t> last_seen_;
};

}  // namespace ltnav::engine
