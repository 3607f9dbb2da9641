#include "engine/vision/matcher.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>

namespace ltnav::engine {
namespace {

std::vector<Descriptor> RandomDescriptors(int n, std::mt19937& random) {
  std::vector<Descriptor> out(n);
  for (Descriptor& d : out) {
    for (uint8_t& b : d.bytes) b = static_cast<uint8_t>(random());
  }
  return out;
}

Descriptor FlipBits(Descriptor d, int bits, std::mt19937& random) {
  for (int k = 0; k < bits; ++k) {
    const int bit = static_cast<int>(random() % 512);
    d.bytes[bit / 8] ^= static_cast<uint8_t>(1u << (bit % 8));
  }
  return d;
}

TEST(MatchDescriptors, FindsNoisyPermutedCopies) {
  std::mt19937 random(/*seed=*/11);
  const std::vector<Descriptor> reference = RandomDescriptors(300, random);
  std::vector<int> order(300);
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), random);
  std::vector<Descriptor> current;
  for (int i : order) current.push_back(FlipBits(reference[i], 20, random));

  const std::vector<DescriptorMatch> m =
      MatchDescriptors(reference, current, MatchOptions{});

  ASSERT_EQ(m.size(), 300u);
  for (const DescriptorMatch& match : m) {
    EXPECT_EQ(match.reference_index, order[match.current_index]);
    EXPECT_LE(match.distance_bits, 20);
  }
}

TEST(MatchDescriptors, RatioTestRejectsAmbiguousMatch) {
  std::mt19937 random(/*seed=*/12);
  std::vector<Descriptor> reference = RandomDescriptors(2, random);
  reference[1] = FlipBits(reference[0], 1, random);  // two near-twins
  const std::vector<Descriptor> current = {FlipBits(reference[0], 10, random)};

  const std::vector<DescriptorMatch> m =
      MatchDescriptors(reference, current, MatchOptions{});

  EXPECT_TRUE(m.empty());
}

TEST(MatchDescriptors, MutualCheckKeepsOnlyTheReferencesBest) {
  std::mt19937 random(/*seed=*/13);
  const std::vector<Descriptor> reference = RandomDescriptors(1, random);
  // Both currents match the single reference; only the closer one survives.
  const std::vector<Descriptor> current = {FlipBits(reference[0], 30, random),
                                           FlipBits(reference[0], 5, random)};
  MatchOptions without;
  without.mutual = false;

  const std::vector<DescriptorMatch> mutual =
      MatchDescriptors(reference, current, MatchOptions{});
  const std::vector<DescriptorMatch> plain =
      MatchDescriptors(reference, current, without);

  ASSERT_EQ(mutual.size(), 1u);
  EXPECT_EQ(mutual[0].current_index, 1);
  EXPECT_EQ(plain.size(), 2u);
}

TEST(MatchDescriptors, DistanceAboveLimitNeverMatches) {
  std::mt19937 random(/*seed=*/14);
  const std::vector<Descriptor> reference = RandomDescriptors(1, random);
  const std::vector<Descriptor> current = {FlipBits(reference[0], 200, random)};

  EXPECT_TRUE(MatchDescriptors(reference, current, MatchOptions{}).empty());
  EXPECT_TRUE(MatchDescriptors({}, current, MatchOptions{}).empty());
}

TEST(MatchOptions, RejectsRatioOutOfRange) {
  MatchOptions o;
  o.ratio = 1.5;

  const Status s = o.Validate();

  ASSERT_FALSE(s.has_value());
  EXPECT_EQ(s.error().pointer, "/ratio");
}

std::vector<LandmarkObservation> AsLandmarks(const std::vector<Descriptor>& d) {
  std::vector<LandmarkObservation> out;
  for (const Descriptor& x : d) out.push_back({Bearing::UnitX(), x});
  return out;
}

TEST(FeatureTracker, KeepsTrackIdsOfMatchedLandmarksAndHoldsOneFrame) {
  std::mt19937 random(/*seed=*/15);
  const std::vector<Descriptor> a = RandomDescriptors(100, random);
  std::vector<Descriptor> b(a.begin(), a.begin() + 60);  // 60 persist
  for (const Descriptor& d : RandomDescriptors(40, random)) b.push_back(d);
  FeatureTracker tracker{MatchOptions{}};

  const FeatureTracker::Frame first = tracker.Track(AsLandmarks(a));
  const FeatureTracker::Frame second = tracker.Track(AsLandmarks(b));
  for (int i = 0; i < 50; ++i)
    tracker.Track(AsLandmarks(RandomDescriptors(100, random)));

  for (int i = 0; i < 60; ++i)
    EXPECT_EQ(second.track_ids[i], first.track_ids[i]);
  const uint64_t max_first =
      *std::max_element(first.track_ids.begin(), first.track_ids.end());
  for (int i = 60; i < 100; ++i) EXPECT_GT(second.track_ids[i], max_first);
  EXPECT_EQ(second.matches.size(), 60u);
  EXPECT_EQ(tracker.held_count(), 100u);
}

TEST(FeatureTracker, HeldTrackSurvivesMissedDetections) {
  std::mt19937 random(/*seed=*/16);
  const std::vector<Descriptor> a = RandomDescriptors(50, random);
  const std::vector<Descriptor> b(a.begin(), a.begin() + 25);  // 25 missed
  FeatureTracker holding{MatchOptions{}, /*max_missed_frames=*/2};
  FeatureTracker forgetting{MatchOptions{}};

  const FeatureTracker::Frame first = holding.Track(AsLandmarks(a));
  holding.Track(AsLandmarks(b));
  holding.Track(AsLandmarks(b));
  const FeatureTracker::Frame back = holding.Track(AsLandmarks(a));
  const FeatureTracker::Frame forgot_first = forgetting.Track(AsLandmarks(a));
  forgetting.Track(AsLandmarks(b));
  const FeatureTracker::Frame forgot = forgetting.Track(AsLandmarks(a));

  for (int i = 0; i < 50; ++i) {
    EXPECT_EQ(back.track_ids[i], first.track_ids[i]) << i;
    EXPECT_TRUE(back.continued[i]);
  }
  // Only the 25 seen in the previous frame are frame-to-frame matches.
  EXPECT_EQ(back.matches.size(), 25u);
  for (int i = 25; i < 50; ++i) {
    EXPECT_NE(forgot.track_ids[i], forgot_first.track_ids[i]);
  }
}

TEST(FeatureTracker, HeldTrackIsDroppedAfterMaxMissedFrames) {
  std::mt19937 random(/*seed=*/17);
  const std::vector<Descriptor> a = RandomDescriptors(20, random);
  FeatureTracker tracker{MatchOptions{}, /*max_missed_frames=*/1};

  const FeatureTracker::Frame first = tracker.Track(AsLandmarks(a));
  tracker.Track({});
  tracker.Track({});
  const FeatureTracker::Frame later = tracker.Track(AsLandmarks(a));

  for (int i = 0; i < 20; ++i) {
    EXPECT_NE(later.track_ids[i], first.track_ids[i]);
  }
}

}  // namespace
}  // namespace ltnav::engine
