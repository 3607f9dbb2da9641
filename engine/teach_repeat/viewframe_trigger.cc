#include "engine/teach_repeat/viewframe_trigger.h"

#include <cmath>
#include <string>

#include "engine/common/check.h"
#include "engine/common/validate.h"

namespace ltnav::engine {

Status ViewframeTriggerOptions::Validate() const {
  return FirstError({
      RequirePositive("delta_t_threshold", delta_t_threshold),
      RequireNonNegative("delta_t_relative_ratio", delta_t_relative_ratio),
      RequireInRange("min_tracked_fraction", min_tracked_fraction,
                     ClosedOpen(0.0, 1.0)),
      RequireAtLeast("min_tracked_from_viewframe", min_tracked_from_viewframe,
                     0),
      RequireAtLeast("max_unrelated_frames", max_unrelated_frames, 0),
      RequireNonNegative("min_viewframe_spacing_m", min_viewframe_spacing_m),
      RequireNonNegative("max_viewframe_spacing_m", max_viewframe_spacing_m),
      Require(max_viewframe_spacing_m == 0.0 ||
                  max_viewframe_spacing_m > min_viewframe_spacing_m,
              "max_viewframe_spacing_m",
              "0 or > min_viewframe_spacing_m (" +
                  FormatNumber(min_viewframe_spacing_m) + ")",
              max_viewframe_spacing_m),
  });
}

std::string_view ViewframeTriggerReasonName(ViewframeTriggerReason reason) {
  switch (reason) {
    case ViewframeTriggerReason::kNone:
      return "none";
    case ViewframeTriggerReason::kFirst:
      return "first";
    case ViewframeTriggerReason::kMaxSpacing:
      return "max_spacing";
    case ViewframeTriggerReason::kDeltaT:
      return "delta_t";
    case ViewframeTriggerReason::kDeltaTRelative:
      return "delta_t_relative";
    case ViewframeTriggerReason::kTrackedFraction:
      return "tracked_fraction";
    case ViewframeTriggerReason::kTooFewTracked:
      return "too_few_tracked";
    case ViewframeTriggerReason::kUnrelated:
      return "unrelated";
  }
  return "unknown";
}

ViewframeTrigger::ViewframeTrigger(const ViewframeTriggerOptions& options,
                                   int track_window_frames)
    : options_(options), window_(track_window_frames) {
  LTNAV_CHECK(options.Validate()) << "viewframe trigger options not validated";
  LTNAV_CHECK(track_window_frames >= 1)
      << "track_window_frames must be >= 1, got " << track_window_frames;
}

ViewframeTriggerReason ViewframeTrigger::Update(const Frame& frame) {
  ++frame_;
  if (!have_viewframe_) {
    alive_ = 0;
    // The volatile check of a viewframe needs a previous image.
    return ++frames_without_viewframe_ >= 2 ? ViewframeTriggerReason::kFirst
                                            : ViewframeTriggerReason::kNone;
  }
  int tracked = 0;
  for (uint64_t id : frame.tracked_ids) {
    const auto it = last_seen_.find(id);
    if (it == last_seen_.end()) continue;
    it->second = frame_;
    ++tracked;
  }
  unrelated_ = frame.delta_t ? 0 : unrelated_ + 1;
  significant_ = frame.delta_t && frame.flow_significant ? significant_ + 1 : 0;
  if (!delta_t_reference_ && significant_ >= 2) {
    delta_t_reference_ = *frame.delta_t;
  }
  alive_ = 0;
  for (const auto& [id, seen] : last_seen_) alive_ += frame_ - seen < window_;

  const bool driven_known = frame.driven_m.has_value();
  const double driven_m = frame.driven_m.value_or(0.0);
  if (driven_known && options_.max_viewframe_spacing_m > 0.0 &&
      driven_m >= options_.max_viewframe_spacing_m) {
    return ViewframeTriggerReason::kMaxSpacing;
  }
  if ((options_.min_tracked_counts_reidentified
           ? tracked
           : tracked - frame.reidentified) <
      options_.min_tracked_from_viewframe) {
    return ViewframeTriggerReason::kTooFewTracked;
  }
  if (options_.max_unrelated_frames > 0 &&
      unrelated_ >= options_.max_unrelated_frames) {
    return ViewframeTriggerReason::kUnrelated;
  }
  if (driven_known && options_.min_viewframe_spacing_m > 0.0 &&
      driven_m < options_.min_viewframe_spacing_m) {
    return ViewframeTriggerReason::kNone;
  }
  if (options_.delta_t_relative_ratio > 0.0) {
    if (frame.delta_t && delta_t_reference_ &&
        *frame.delta_t >
            options_.delta_t_relative_ratio * *delta_t_reference_) {
      return ViewframeTriggerReason::kDeltaTRelative;
    }
  } else if (frame.delta_t && *frame.delta_t > options_.delta_t_threshold) {
    return ViewframeTriggerReason::kDeltaT;
  }
  if (static_cast<double>(alive_) <
      options_.min_tracked_fraction * static_cast<double>(last_seen_.size())) {
    return ViewframeTriggerReason::kTrackedFraction;
  }
  return ViewframeTriggerReason::kNone;
}

void ViewframeTrigger::OnViewframe(const std::vector<uint64_t>& ids) {
  have_viewframe_ = true;
  last_seen_.clear();
  last_seen_.reserve(ids.size());
  for (uint64_t id : ids) last_seen_.emplace(id, frame_);
  alive_ = static_cast<int>(last_seen_.size());
  unrelated_ = 0;
  significant_ = 0;
  delta_t_reference_.reset();
}

}  // namespace ltnav::engine
