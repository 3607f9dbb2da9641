#pragma once

// `ltnav bench descriptors`: the Hamming distances of true and false BRISK
// matches after the matcher's ratio test, measured on real ring images
// (true: each image against rotated, rescaled, blurred and re-exposed
// copies of itself, where the true correspondence is known; false: images
// of one set against images of another, where no match can be true), next
// to the same measurement on the simulator's feature model driving a
// world's route (drivers/sim/descriptor_model.h). The simulator's
// descriptor model is calibrated on these numbers.

#include <string>
#include <vector>

namespace ltnav::server {

std::string DescriptorStatsUsage();

// Exit codes: 0, 1 (an unreadable folder or no usable image), 2 (usage).
int RunDescriptorStats(const std::vector<std::string>& args);

}  // namespace ltnav::server
