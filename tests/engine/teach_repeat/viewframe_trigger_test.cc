#include "engine/teach_repeat/viewframe_trigger.h"

#include <gtest/gtest.h>

#include <cstdint>
#include <optional>
#include <vector>

namespace ltnav::engine {
namespace {

using Reason = ViewframeTriggerReason;

std::vector<uint64_t> Ids(uint64_t first, uint64_t count) {
  std::vector<uint64_t> ids;
  for (uint64_t i = 0; i < count; ++i) ids.push_back(first + i);
  return ids;
}

// Every other id of `ids`, starting at `phase`: a detector that misses half
// the landmarks in each frame, a different half every frame.
std::vector<uint64_t> Half(const std::vector<uint64_t>& ids, int phase) {
  std::vector<uint64_t> half;
  for (size_t i = phase % 2; i < ids.size(); i += 2) half.push_back(ids[i]);
  return half;
}

ViewframeTrigger::Frame Seen(std::vector<uint64_t> ids,
                             std::optional<double> delta_t = 0.0,
                             std::optional<double> driven_m = std::nullopt) {
  return {delta_t, std::move(ids), driven_m};
}

// A trigger that has its first viewframe with `ids`.
ViewframeTrigger WithViewframe(const ViewframeTriggerOptions& options,
                               const std::vector<uint64_t>& ids,
                               int window = 3) {
  ViewframeTrigger trigger(options, window);
  EXPECT_EQ(trigger.Update({}), Reason::kNone);
  EXPECT_EQ(trigger.Update({}), Reason::kFirst);
  trigger.OnViewframe(ids);
  return trigger;
}

TEST(ViewframeTrigger, TheFirstViewframeComesAtTheSecondFrame) {
  ViewframeTrigger trigger(ViewframeTriggerOptions{}, 3);
  EXPECT_EQ(trigger.Update({}), Reason::kNone);
  EXPECT_EQ(trigger.Update({}), Reason::kFirst);
  EXPECT_EQ(trigger.Update({}), Reason::kFirst);  // not added yet: asks again
  trigger.OnViewframe(Ids(1, 50));
  EXPECT_EQ(trigger.Update(Seen(Ids(1, 50))), Reason::kNone);
}

TEST(ViewframeTrigger, DeltaTAboveTheThresholdTriggers) {
  ViewframeTriggerOptions options;
  options.delta_t_threshold = 1e-5;
  options.max_unrelated_frames = 0;
  ViewframeTrigger trigger = WithViewframe(options, Ids(1, 50));
  EXPECT_EQ(trigger.Update(Seen(Ids(1, 50), 0.9e-5)), Reason::kNone);
  EXPECT_EQ(trigger.Update(Seen(Ids(1, 50), std::nullopt)), Reason::kNone);
  EXPECT_EQ(trigger.Update(Seen(Ids(1, 50), 1.1e-5)), Reason::kDeltaT);
}

// The scene-normalised rule: δ_t counts relative to its value where the
// flow against the viewframe first became significant (two frames in a
// row), not against the absolute threshold, and the reference is the
// viewframe's own.
TEST(ViewframeTrigger, RelativeDeltaTCountsFromWhereTheFlowBecameSignificant) {
  ViewframeTriggerOptions options;
  options.delta_t_threshold = 1e-8;  // not used with a ratio
  options.delta_t_relative_ratio = 16.0;
  options.max_unrelated_frames = 0;
  const auto frame = [](double delta_t, bool significant) {
    ViewframeTrigger::Frame f = Seen(Ids(1, 50), delta_t);
    f.flow_significant = significant;
    return f;
  };
  for (int viewframe = 0; viewframe < 2; ++viewframe) {
    const double scale = viewframe == 0 ? 1.0 : 100.0;  // a nearer scene
    ViewframeTrigger trigger = WithViewframe(options, Ids(1, 50));
    // No reference yet: flow within noise, or significant in one frame.
    EXPECT_EQ(trigger.Update(frame(5e-7 * scale, false)), Reason::kNone);
    EXPECT_EQ(trigger.Update(frame(6e-7 * scale, true)), Reason::kNone);
    EXPECT_EQ(trigger.Update(frame(7e-7 * scale, false)), Reason::kNone);
    EXPECT_EQ(trigger.Update(frame(1e-7 * scale, true)), Reason::kNone);
    EXPECT_EQ(trigger.Update(frame(2e-7 * scale, true)), Reason::kNone);
    EXPECT_EQ(trigger.Update(frame(3.1e-6 * scale, true)), Reason::kNone);
    EXPECT_EQ(trigger.Update(frame(3.3e-6 * scale, false)),
              Reason::kDeltaTRelative);
    trigger.OnViewframe(Ids(1, 50));
    EXPECT_EQ(trigger.Update(frame(3.3e-6 * scale, true)), Reason::kNone);
  }
}

// The count of rule 3 is of unbroken tracks unless asked otherwise: 25 of
// the viewframe's landmarks matched, 10 of them re-identified, are 15.
TEST(ViewframeTrigger, TooFewTrackedCountsUnbrokenTracks) {
  for (const bool counts_reidentified : {false, true}) {
    ViewframeTriggerOptions options;
    options.min_tracked_from_viewframe = 20;
    options.min_tracked_counts_reidentified = counts_reidentified;
    ViewframeTrigger trigger = WithViewframe(options, Ids(1, 40));
    ViewframeTrigger::Frame frame = Seen(Ids(1, 25));
    frame.reidentified = 10;
    EXPECT_EQ(trigger.Update(frame),
              counts_reidentified ? Reason::kNone : Reason::kTooFewTracked);
  }
}

// The sparse-scene case the relative rule is for: a viewframe of 50
// landmarks of which any one frame sees about 25 (an absolute floor of 30
// fired in every such frame). As long as every landmark is seen again
// within the window, none is lost and nothing triggers.
TEST(ViewframeTrigger, AFlakyDetectorInASparseSceneDoesNotTrigger) {
  const std::vector<uint64_t> ids = Ids(1, 50);
  ViewframeTrigger trigger = WithViewframe(ViewframeTriggerOptions{}, ids);
  for (int frame = 0; frame < 40; ++frame) {
    EXPECT_EQ(trigger.Update(Seen(Half(ids, frame))), Reason::kNone)
        << "frame " << frame;
    EXPECT_EQ(trigger.alive(), 50);
  }
}

TEST(ViewframeTrigger, LosingHalfTheViewframesLandmarksTriggers) {
  const std::vector<uint64_t> ids = Ids(1, 60);
  ViewframeTrigger trigger = WithViewframe(ViewframeTriggerOptions{}, ids, 3);
  // Landmarks leave the view one per frame, for good; the rest are seen.
  Reason reason = Reason::kNone;
  int frames = 0;
  for (int gone = 1; gone <= 60 && reason == Reason::kNone; ++gone) {
    reason = trigger.Update(
        Seen(std::vector<uint64_t>(ids.begin() + gone, ids.end())));
    ++frames;
  }
  EXPECT_EQ(reason, Reason::kTrackedFraction);
  // Alive means seen within the last 3 frames: the 30th alive one is lost
  // 2 frames after the 31st landmark left.
  EXPECT_EQ(trigger.alive(), 29);
  EXPECT_EQ(frames, 33);
  EXPECT_EQ(trigger.viewframe_landmarks(), 60);
}

TEST(ViewframeTrigger, TheFractionIsOfWhatTheViewframeHad) {
  // The same loss, one landmark in four, triggers with 20 landmarks as with
  // 200: the rule does not care how rich the scene is.
  for (uint64_t count : {uint64_t{20}, uint64_t{200}}) {
    ViewframeTriggerOptions options;
    options.min_tracked_fraction = 0.8;
    options.min_tracked_from_viewframe = 0;
    const std::vector<uint64_t> ids = Ids(1, count);
    ViewframeTrigger trigger = WithViewframe(options, ids, 1);
    std::vector<uint64_t> three_in_four;
    for (size_t i = 0; i < ids.size(); ++i)
      if (i % 4 != 0) three_in_four.push_back(ids[i]);
    std::vector<uint64_t> nine_in_ten;
    for (size_t i = 0; i < ids.size(); ++i)
      if (i % 10 != 0) nine_in_ten.push_back(ids[i]);
    EXPECT_EQ(trigger.Update(Seen(nine_in_ten)), Reason::kNone) << count;
    EXPECT_EQ(trigger.Update(Seen(three_in_four)), Reason::kTrackedFraction)
        << count;
  }
}

TEST(ViewframeTrigger, FractionZeroSwitchesTheRuleOff) {
  ViewframeTriggerOptions options;
  options.min_tracked_fraction = 0.0;
  ViewframeTrigger trigger = WithViewframe(options, Ids(1, 100), 1);
  EXPECT_EQ(trigger.Update(Seen(Ids(1, 25))), Reason::kNone);
  EXPECT_EQ(trigger.alive(), 25);
}

TEST(ViewframeTrigger, AViewframeZinfCannotRelateToTriggers) {
  ViewframeTriggerOptions options;
  options.max_unrelated_frames = 2;
  ViewframeTrigger trigger = WithViewframe(options, Ids(1, 50));
  EXPECT_EQ(trigger.Update(Seen(Ids(1, 50), std::nullopt)), Reason::kNone);
  EXPECT_EQ(trigger.Update(Seen(Ids(1, 50), 0.0)), Reason::kNone);  // in a row
  EXPECT_EQ(trigger.Update(Seen(Ids(1, 50), std::nullopt)), Reason::kNone);
  EXPECT_EQ(trigger.Update(Seen(Ids(1, 50), std::nullopt)), Reason::kUnrelated);
  trigger.OnViewframe(Ids(1, 50));
  EXPECT_EQ(trigger.Update(Seen(Ids(1, 50), std::nullopt)), Reason::kNone);
}

TEST(ViewframeTrigger, TooFewMatchedNowTriggersEvenWithinTheMinimumSpacing) {
  ViewframeTriggerOptions options;
  options.min_tracked_from_viewframe = 10;
  options.min_viewframe_spacing_m = 0.5;
  ViewframeTrigger trigger = WithViewframe(options, Ids(1, 40));
  EXPECT_EQ(trigger.Update(Seen(Ids(1, 10), 0.0, 0.1)), Reason::kNone);
  EXPECT_EQ(trigger.Update(Seen(Ids(1, 9), 0.0, 0.2)), Reason::kTooFewTracked);
}

TEST(ViewframeTrigger, OdometryBoundsTheSpacing) {
  ViewframeTriggerOptions options;
  options.min_viewframe_spacing_m = 0.5;
  options.max_viewframe_spacing_m = 2.0;
  options.min_tracked_from_viewframe = 10;
  ViewframeTrigger trigger = WithViewframe(options, Ids(1, 40));
  // Within the minimum, δ_t and the fraction wait.
  EXPECT_EQ(trigger.Update(Seen(Ids(1, 40), 1.0, 0.4)), Reason::kNone);
  EXPECT_EQ(trigger.Update(Seen(Ids(1, 15), 0.0, 0.45)), Reason::kNone);
  EXPECT_EQ(trigger.Update(Seen(Ids(1, 15), 0.0, 0.46)), Reason::kNone);
  EXPECT_EQ(trigger.Update(Seen(Ids(1, 15), 0.0, 0.5)),
            Reason::kTrackedFraction);
  EXPECT_EQ(trigger.Update(Seen(Ids(1, 40), 1.0, 0.6)), Reason::kDeltaT);
  EXPECT_EQ(trigger.Update(Seen(Ids(1, 40), 0.0, 1.9)), Reason::kNone);
  EXPECT_EQ(trigger.Update(Seen(Ids(1, 40), 0.0, 2.0)), Reason::kMaxSpacing);
  // Without odometry neither bound applies.
  EXPECT_EQ(trigger.Update(Seen(Ids(1, 40), 0.0, std::nullopt)), Reason::kNone);
}

TEST(ViewframeTrigger, ANewViewframeResetsTheCount) {
  ViewframeTriggerOptions options;
  options.min_tracked_from_viewframe = 10;
  ViewframeTrigger trigger = WithViewframe(options, Ids(1, 40), 1);
  EXPECT_EQ(trigger.Update(Seen(Ids(1, 15))), Reason::kTrackedFraction);
  trigger.OnViewframe(Ids(100, 30));
  EXPECT_EQ(trigger.alive(), 30);
  // The old viewframe's landmarks no longer count.
  EXPECT_EQ(trigger.Update(Seen(Ids(1, 40))), Reason::kTooFewTracked);
  trigger.OnViewframe(Ids(100, 30));
  EXPECT_EQ(trigger.Update(Seen(Ids(100, 20))), Reason::kNone);
}

TEST(ViewframeTriggerOptions, ValidateNamesTheField) {
  ViewframeTriggerOptions options;
  EXPECT_TRUE(options.Validate().has_value());
  options.delta_t_threshold = 0.0;
  EXPECT_EQ(options.Validate().error().pointer, "/delta_t_threshold");
  options = ViewframeTriggerOptions{};
  options.min_tracked_fraction = 1.0;
  EXPECT_EQ(options.Validate().error().pointer, "/min_tracked_fraction");
  options.min_tracked_fraction = -0.1;
  EXPECT_EQ(options.Validate().error().pointer, "/min_tracked_fraction");
  options = ViewframeTriggerOptions{};
  options.min_tracked_from_viewframe = -1;
  EXPECT_EQ(options.Validate().error().pointer, "/min_tracked_from_viewframe");
  options = ViewframeTriggerOptions{};
  options.max_unrelated_frames = -1;
  EXPECT_EQ(options.Validate().error().pointer, "/max_unrelated_frames");
  options = ViewframeTriggerOptions{};
  options.min_viewframe_spacing_m = 1.0;
  options.max_viewframe_spacing_m = 0.5;
  EXPECT_EQ(options.Validate().error().pointer, "/max_viewframe_spacing_m");
}

TEST(ViewframeTriggerDeathTest, RequiresValidatedOptions) {
  ViewframeTriggerOptions options;
  options.min_tracked_fraction = 2.0;
  EXPECT_DEATH(ViewframeTrigger(options, 3), "not validated");
  EXPECT_DEATH(ViewframeTrigger(ViewframeTriggerOptions{}, 0),
               "track_window_frames");
}

}  // namespace
}  // namespace ltnav::engine
