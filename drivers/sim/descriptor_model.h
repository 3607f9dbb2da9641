#pragma once

// The simulator's descriptor model, calibrated on BRISK on real ring images
// (`ltnav bench descriptors`, drivers/sim/README.md). Real descriptors are
// not independent uniform bit strings: repeated texture (a row of shelves,
// a brick wall) gives families of similar descriptors, so the best wrong
// candidate is far nearer than 256 bits; a landmark's look changes with
// the scale it is seen at and with motion blur. Three parts:
// - families (WithDescriptorFamilies, at load): the landmarks of one
//   generator fall into families of about family_size members, each member
//   its family's descriptor with a share member_flip of its bits changed;
// - scale (OmniCameraOptions::scale_flip_per_octave): a share of the bits,
//   a fixed per-landmark set for each octave of range away from the range
//   where the feature spans 4 px, changes;
// - blur (OmniCameraOptions::blur_flip_per_px): the per-frame bit noise
//   grows with the motion blur in pixels.
// Measure (MeasureSimMatches) reports the true and false match distances
// the same way the real measurement does.

#include <cstdint>
#include <vector>

#include "drivers/sim/simulator.h"
#include "drivers/sim/world.h"
#include "engine/common/result.h"
#include "engine/vision/matcher.h"

namespace ltnav::drivers::sim {

struct DescriptorFamilies {
  double family_size = 0.0;  // members per family; 0: off (independent)
  double member_flip = 0.0;  // share of bits a member differs from its family
  // Real BRISK bits are not fair coins: each bit of a family's descriptor
  // is 1 with probability bit_bias or 1 − bit_bias (a fixed choice per bit
  // position), so unrelated descriptors are nearer than 256 bits. 0.5:
  // fair.
  double bit_bias = 0.5;
};

// The calibrated figures (drivers/sim/README.md): families, per-landmark
// noise, scale and blur.
struct DescriptorModel {
  DescriptorFamilies families;
  double descriptor_noise = 0.03;  // OmniCameraOptions::descriptor_noise
  int descriptor_noise_shape = 0;
  double scale_flip_per_octave = 0.0;
  double blur_flip_per_px = 0.0;
};
DescriptorModel CalibratedDescriptorModel();

// `world` with every landmark's descriptor replaced by its family member
// (a function of the world's seed, the generator and the landmark id: the
// same world file always gives the same families). families.family_size
// 0: `world` unchanged.
World WithDescriptorFamilies(const World& world,
                             const DescriptorFamilies& families);

// `camera` with the model's scale and blur parts.
OmniCameraOptions WithDescriptorModel(const OmniCameraOptions& camera,
                                      const DescriptorModel& model);

// Hamming distances of the matches that pass the matcher's ratio test and
// mutual check (no distance threshold), split by the truth.
struct MatchDistances {
  std::vector<int> true_bits;
  std::vector<int> false_bits;
  // The false ones between detections that carry their own look (not the
  // camera's look-alike outliers): the counterpart of unrelated images.
  std::vector<int> false_distinct_bits;
  int frame_pairs = 0;
};

// The value below which a share `q` in [0, 1] of `bits` lies (nearest
// rank); -1 when empty.
int Percentile(std::vector<int> bits, double q);

// Drives `world`'s first teach path with the scripted operator and matches
// each frame's detections against those `frame_gap` frames later (a view
// change of frame_gap / rate_hz seconds of driving), by
// MatchDescriptors(`match`): true when both are the same world landmark.
engine::Result<MatchDistances> MeasureSimMatches(
    const World& world, const SimulatorOptions& options, uint64_t seed,
    int frame_gap, const engine::MatchOptions& match);

}  // namespace ltnav::drivers::sim
