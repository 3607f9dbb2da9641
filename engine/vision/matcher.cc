#include "engine/vision/matcher.h"

#include <limits>
#include <string>

#include "engine/common/check.h"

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

std::vector<Descriptor> Descriptors(const std::vector<LandmarkObservation>& l) {
  std::vector<Descriptor> out;
  out.reserve(l.size());
  for (const LandmarkObservation& o : l) out.push_back(o.descriptor);
  return out;
}

}  // namespace

Status MatchOptions::Validate() const {
  if (max_distance_bits < 0 || max_distance_bits > 512) {
    return InvalidArgument("max_distance_bits must be in [0, 512], got " +
                               std::to_string(max_distance_bits),
                           "/max_distance_bits");
  }
  if (!(ratio > 0.0) || !(ratio <= 1.0)) {
    return InvalidArgument("ratio must be in (0, 1], got " + std::to_string(ratio),
                           "/ratio");
  }
  return OkStatus();
}

std::vector<DescriptorMatch> MatchDescriptors(
    const std::vector<Descriptor>& reference,
    const std::vector<Descriptor>& current, const MatchOptions& options) {
  LTNAV_CHECK(options.Validate().has_value()) << "invalid MatchOptions";
  std::vector<Best> for_current(current.size());
  std::vector<Best> for_reference(reference.size());
  // One pass over all pairs fills both directions.
  for (size_t c = 0; c < current.size(); ++c) {
    for (size_t r = 0; r < reference.size(); ++r) {
      const int d = HammingDistance(reference[r], current[c]);
      for_current[c].Offer(static_cast<int>(r), d);
      for_reference[r].Offer(static_cast<int>(c), d);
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
  return MatchDescriptors(Descriptors(reference), Descriptors(current), options);
}

FeatureTracker::FeatureTracker(const MatchOptions& options) : options_(options) {
  LTNAV_CHECK(options.Validate().has_value()) << "invalid MatchOptions";
}

FeatureTracker::Frame FeatureTracker::Track(
    const std::vector<LandmarkObservation>& landmarks) {
  std::vector<Descriptor> current = Descriptors(landmarks);
  Frame frame;
  frame.matches = MatchDescriptors(previous_, current, options_);
  frame.track_ids.assign(current.size(), 0);
  for (const DescriptorMatch& m : frame.matches) {
    frame.track_ids[m.current_index] = previous_ids_[m.reference_index];
  }
  for (uint64_t& id : frame.track_ids) {
    if (id == 0) id = next_id_++;
  }
  previous_ = std::move(current);
  previous_ids_ = frame.track_ids;
  return frame;
}

}  // namespace ltnav::engine
