#include "engine/vision/matcher.h"

#include <algorithm>
#include <bit>
#include <cstring>
#include <limits>
#include <string>

#include "engine/common/check.h"
#include "engine/common/validate.h"

namespace ltnav::engine {
namespace {

constexpr int kNoMatch = -1;

struct Best {
  int index = kNoMatch;
  int distance = std::numeric_limits<int>::max();
  int second = std::numeric_limits<int>::max();

  void Offer(int i, int d) {
    if (d < distance) {
      second = distance;
      distance = d;
      index = i;
    } else if (d < second) {
      second = d;
    }
  }
};

// Distances of one current descriptor to all references, 8 words each.
// Compiled twice: with the POPCNT instruction where the CPU has it (about 4x
// faster, the matcher's whole cost), and portable otherwise.
template <typename Popcount>
inline void DistancesTo(const uint64_t* current, const uint64_t* references,
                        size_t count, int* out, Popcount popcount) {
  for (size_t r = 0; r < count; ++r) {
    const uint64_t* ref = references + 8 * r;
    int d = 0;
    for (int w = 0; w < 8; ++w) d += popcount(current[w] ^ ref[w]);
    out[r] = d;
  }
}

[[gnu::target("popcnt")]] void DistancesPopcnt(const uint64_t* current,
                                               const uint64_t* references,
                                               size_t count, int* out) {
  DistancesTo(current, references, count, out,
              [](uint64_t x) { return __builtin_popcountll(x); });
}

void DistancesPortable(const uint64_t* current, const uint64_t* references,
                       size_t count, int* out) {
  DistancesTo(current, references, count, out,
              [](uint64_t x) { return std::popcount(x); });
}

using DistancesFn = void (*)(const uint64_t*, const uint64_t*, size_t, int*);

DistancesFn PickDistances() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("popcnt") ? DistancesPopcnt : DistancesPortable;
}

std::vector<uint64_t> Words(const std::vector<Descriptor>& d) {
  std::vector<uint64_t> words(8 * d.size());
  for (size_t i = 0; i < d.size(); ++i) {
    std::memcpy(words.data() + 8 * i, d[i].bytes.data(), 64);
  }
  return words;
}

std::vector<Descriptor> Descriptors(const std::vector<LandmarkObservation>& l) {
  std::vector<Descriptor> out;
  out.reserve(l.size());
  for (const LandmarkObservation& o : l) out.push_back(o.descriptor);
  return out;
}

}  // namespace

Status MatchOptions::Validate() const {
  return FirstError({
      RequireInRange("max_distance_bits", max_distance_bits, 0, 512),
      RequireInRange("ratio", ratio, OpenClosed(0.0, 1.0)),
  });
}

std::vector<DescriptorMatch> MatchDescriptors(
    const std::vector<Descriptor>& reference,
    const std::vector<Descriptor>& current, const MatchOptions& options) {
  LTNAV_CHECK(options.Validate().has_value()) << "invalid MatchOptions";
  std::vector<Best> for_current(current.size());
  std::vector<Best> for_reference(reference.size());
  // One pass over all pairs fills both directions.
  static const DistancesFn distances = PickDistances();
  const std::vector<uint64_t> reference_words = Words(reference);
  const std::vector<uint64_t> current_words = Words(current);
  std::vector<int> row(reference.size());
  for (size_t c = 0; c < current.size(); ++c) {
    distances(current_words.data() + 8 * c, reference_words.data(),
              reference.size(), row.data());
    for (size_t r = 0; r < reference.size(); ++r) {
      for_current[c].Offer(static_cast<int>(r), row[r]);
      for_reference[r].Offer(static_cast<int>(c), row[r]);
    }
  }
  std::vector<DescriptorMatch> matches;
  for (size_t c = 0; c < current.size(); ++c) {
    const Best& b = for_current[c];
    if (b.index == kNoMatch || b.distance > options.max_distance_bits) continue;
    // Ratio test; a unique candidate (no second) passes.
    if (b.second != std::numeric_limits<int>::max() &&
        !(b.distance < options.ratio * b.second)) {
      continue;
    }
    if (options.mutual && for_reference[b.index].index != static_cast<int>(c)) {
      continue;
    }
    matches.push_back({b.index, static_cast<int>(c), b.distance});
  }
  return matches;
}

std::vector<DescriptorMatch> MatchLandmarks(
    const std::vector<LandmarkObservation>& reference,
    const std::vector<LandmarkObservation>& current,
    const MatchOptions& options) {
  return MatchDescriptors(Descriptors(reference), Descriptors(current),
                          options);
}

FeatureTracker::FeatureTracker(const MatchOptions& options,
                               int max_missed_frames)
    : options_(options), max_missed_frames_(max_missed_frames) {
  LTNAV_CHECK(options.Validate().has_value()) << "invalid MatchOptions";
  LTNAV_CHECK(max_missed_frames >= 0)
      << "max_missed_frames " << max_missed_frames;
}

FeatureTracker::Frame FeatureTracker::Track(
    const std::vector<LandmarkObservation>& landmarks) {
  std::vector<Descriptor> current = Descriptors(landmarks);
  std::vector<Descriptor> held;
  held.reserve(held_.size());
  for (const HeldTrack& t : held_) held.push_back(t.descriptor);
  const std::vector<DescriptorMatch> matched =
      MatchDescriptors(held, current, options_);
  Frame frame;
  frame.track_ids.assign(current.size(), 0);
  frame.continued.assign(current.size(), 0);
  std::vector<char> seen(held_.size(), 0);
  for (const DescriptorMatch& m : matched) {
    const HeldTrack& t = held_[m.reference_index];
    frame.track_ids[m.current_index] = t.id;
    frame.continued[m.current_index] = 1;
    seen[m.reference_index] = 1;
    if (t.missed == 0 && t.previous_index >= 0) {
      frame.matches.push_back(
          {t.previous_index, m.current_index, m.distance_bits});
    }
  }
  std::vector<HeldTrack> next;
  next.reserve(current.size() + held_.size());
  for (size_t i = 0; i < current.size(); ++i) {
    if (frame.track_ids[i] == 0) frame.track_ids[i] = next_id_++;
    next.push_back({current[i], frame.track_ids[i], 0, static_cast<int>(i)});
  }
  // Missed tracks stay held for a while, after the ones seen now.
  for (size_t r = 0; r < held_.size(); ++r) {
    if (seen[r] || held_[r].missed + 1 > max_missed_frames_) continue;
    HeldTrack t = held_[r];
    ++t.missed;
    t.previous_index = -1;
    next.push_back(t);
  }
  held_ = std::move(next);
  return frame;
}

void FeatureTracker::Hold(const std::vector<Descriptor>& descriptors,
                          const std::vector<uint64_t>& track_ids) {
  LTNAV_CHECK(descriptors.size() == track_ids.size())
      << descriptors.size() << " descriptors, " << track_ids.size() << " ids";
  for (size_t i = 0; i < descriptors.size(); ++i) {
    LTNAV_CHECK(track_ids[i] > 0) << "track id 0 is reserved";
    // missed = 0 keeps it for max_missed_frames + 1 frames; -1: not in the
    // previous frame.
    held_.push_back({descriptors[i], track_ids[i], 0, -1});
  }
}

}  // namespace ltnav::engine
