#pragma once

// `ltnav bench descriptors`: the Hamming distances of true and false BRISK
// matches after the matcher's ratio test, measured on real ring images
// (true: each image against rotated, rescaled, blurred and re-exposed
// copies of itself, where the true correspondence is known; false: images
// of one set against images of another, where no match can be true), next
// to the same measurement on the simulator's feature model driving a
// world's route (drivers/sim/descriptor_model.h). The simulator's
// descriptor model is calibrated on these numbers.

#include <cstdint>
#include <string>
#include <vector>

#include "drivers/sim/world.h"
#include "engine/common/result.h"

namespace ltnav::server {

std::string DescriptorStatsUsage();

// Exit codes: 0, 1 (an unreadable folder or no usable image), 2 (usage).
int RunDescriptorStats(const std::vector<std::string>& args);

// The rendered camera's match distances (`--render`): Hamming distances of
// the matches that pass the matcher's ratio test and mutual check (no
// distance threshold) between rendered frames, split by a truth from the
// world's geometry. A feature belongs to the world landmark whose drawn
// patch contains its bearing (the nearest such patch); its point lies on
// its ray at that landmark's range. A match is true when both features
// belong to one landmark and the first one's point, seen from the second
// pose, lies within 1.5° of the second one's bearing; false when that
// bearing check fails; unlabelled (left out) when a feature lies on no
// patch (its depth is unknown) or the check passes between two different
// patches (neighbours).
struct RenderedMatchDistances {
  std::vector<int> true_bits;
  std::vector<int> false_bits;
  int unlabelled = 0;
  int frame_pairs = 0;
  int frames = 0;             // rendered
  int features = 0;           // over all frames
  int labelled_features = 0;  // of them on a landmark's patch
};

// Drives `world`'s first teach path with the scripted operator (simulator
// seed `seed`) and the rendered camera with its defaults (ring images
// through unwarp and BRISK, as `ltnav experiment --camera render`), for at
// most `max_frames` frames (0: the whole path), and matches each frame
// against the one `gap` frames later, one result per entry of `gaps`.
// kInvalidArgument for a gap < 1 or a world without a teach path.
engine::Result<std::vector<RenderedMatchDistances>> MeasureRenderedMatches(
    const drivers::sim::World& world, uint64_t seed,
    const std::vector<int>& gaps, int max_frames = 0);

}  // namespace ltnav::server
